# Copyright 2026 ccdmp_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
The learner's service surface: it writes only under ``model_dir``, with the user's umask, and says why not.

The learner runs as its own process, as a user starts it, and is driven over DDS. Read-only folders are made
for real: as root (where ``chmod`` does not stop writes) a read-only tmpfs is mounted inside a mount namespace
of the learner's own (``unshare -m``; ``nsenter`` mounts one there while it runs), so nothing outside the
test changes; as another user ``chmod 0555`` does it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time

from geometry_msgs.msg import PoseStamped
import pytest

from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from helpers.data import handover_demo, write_handover_bag
from helpers.domains import ros_env
from helpers.nodes import _param_arg, log_file, process_output, RosHarness, stop_process
from msg_adapters import pose_to_pose_stamped

pytestmark = pytest.mark.dds

UMASK = 0o002  # group-writable: rosbags (folder 0755) and sqlite3 (.db3 0644) did not honour it
ROOT = os.geteuid() == 0


def _private_mounts() -> bool:
    return ROOT and shutil.which("unshare") is not None and shutil.which("nsenter") is not None and \
        subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode == 0


needs_read_only = pytest.mark.skipif(ROOT and not _private_mounts(),
                                     reason="root without mount namespaces: no way to make a folder read-only")


def start_learner(cwd, params, domain, read_only=(), umask=UMASK):
    """
    Start ``python -m ccdmp_ros.nodes.ccdmp_learner`` in ``cwd`` with ``umask``; ``read_only`` folders made so.

    As root, the learner gets a mount namespace of its own where a read-only tmpfs covers each folder
    of ``read_only`` (the process's pid stays the learner's: ``unshare`` and ``sh`` exec it).
    """
    cmd = [sys.executable, "-m", "ccdmp_ros.nodes.ccdmp_learner", "--ros-args"]
    for k, v in params.items():
        cmd += ["-p", _param_arg(k, v)]
    if ROOT and _private_mounts():
        mounts = "".join(f'mount -t tmpfs -o ro,size=64k tmpfs "{d}" || exit 97; ' for d in read_only)
        cmd = ["unshare", "-m", "--propagation", "private", "sh", "-c", mounts + 'exec "$@"', "sh"] + cmd
    else:
        for d in read_only:
            os.chmod(d, 0o555)
    log = log_file("ccdmp_learner")
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=log, stderr=subprocess.STDOUT, cwd=str(cwd),
                            preexec_fn=lambda: os.umask(umask))
    proc.log_path = log.name
    return proc


def make_read_only(proc, folder):
    """Make ``folder`` read-only for the running learner ``proc`` (a tmpfs mounted in its namespace, or chmod)."""
    if ROOT:
        subprocess.run(["nsenter", "-t", str(proc.pid), "-m", "mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs",
                        str(folder)], check=True, capture_output=True)
    else:
        os.chmod(folder, 0o555)


def refused(r, *words):
    """Check a Trigger answer is ``success: false`` with a one-line message containing ``words``."""
    assert not r.success, r.message
    assert r.message and "\n" not in r.message, r.message
    for w in words:
        assert w in r.message, (w, r.message)


def snapshot(folder):
    """Every path below ``folder`` with its content (files) or None (folders, links): what a test compares."""
    out = {}
    for base, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = os.path.join(base, name)
            out[p] = None if os.path.isdir(p) or os.path.islink(p) else open(p, "rb").read()
    return out


@pytest.fixture
def learner(tmp_path, ros_domain):
    """Start a learner in ``tmp_path/run`` (umask 002) whose ``model_dir`` is ``models`` (relative: run/models)."""
    run = tmp_path / "run"
    (run / "ro").mkdir(parents=True)
    proc = start_learner(run, {"model_dir": "models"}, ros_domain)
    h = RosHarness(domain_id=ros_domain)
    try:
        h.wait_for_service("/ccdmp_learner/learn", timeout=30)
    except AssertionError:
        h.close()
        stop_process(proc)
        raise AssertionError(process_output(proc)) from None
    yield h, proc, run
    h.close()
    rc = stop_process(proc)
    if not ROOT:
        os.chmod(run / "ro", 0o755)
    assert rc == 0, process_output(proc)
    assert "Traceback" not in process_output(proc), process_output(proc)


def test_learner_writes_only_under_model_dir(learner, tmp_path):
    """
    ``output_path`` outside ``model_dir`` (absolute, ``..``, a symlink out, the bag itself) is refused, nothing written.

    Before the fix every one of these was written (the learner wrote wherever output_path pointed).
    """
    h, proc, run = learner
    models = run / "models"
    models.mkdir()
    bag = write_handover_bag(str(tmp_path / "demo"))  # a bag to learn from may be anywhere
    inside_bag = write_handover_bag(str(models / "demo-inside"))
    outside = tmp_path / "outside"
    outside.mkdir()
    victim = outside / "victim.yaml"
    victim.write_text("the user's file\n")
    os.symlink(outside, models / "out")          # a folder link that climbs out
    os.symlink(victim, models / "link.yaml")     # a file link that points out
    before = snapshot(tmp_path)
    h.set_params("ccdmp_learner", {"bag_path": bag}, check=True)
    for output, words in [
        (str(tmp_path / "elsewhere.yaml"), ["output_path", "outside"]),
        ("../x.yaml", ["outside"]),                          # relative to the working directory (run)
        ("models/../x.yaml", ["outside"]),
        (str(models / ".." / ".." / "x.yaml"), ["outside"]),
        ("models/out/x.yaml", ["outside", str(outside)]),    # through the folder symlink
        ("models/link.yaml", ["outside", str(victim)]),      # the file symlink
        ("models", ["folder", "itself"]),                    # the folder itself
        (str(tmp_path / "escape.yaml"), ["outside"]),      # an absolute path beside model_dir
    ]:
        (res,) = h.set_params("ccdmp_learner", {"output_path": output})
        assert res.successful, res.reason
        refused(h.trigger("/ccdmp_learner/learn"), *words)
    # the bag learnt from, when it is inside model_dir: refused as an input, the bag left whole
    h.set_params("ccdmp_learner", {"bag_path": inside_bag, "output_path": f"{inside_bag}/metadata.yaml"},
                 check=True)
    refused(h.trigger("/ccdmp_learner/learn"), "inside the follower input")
    assert snapshot(tmp_path) == before
    assert not (tmp_path / "escape.yaml").exists()
    assert victim.read_text() == "the user's file\n"

    # inside model_dir: written, with the mode of the learner's umask (002: rw-rw-r--)
    h.set_params("ccdmp_learner", {"bag_path": bag, "output_path": "models/handover.yaml"}, check=True)
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message + process_output(proc)
    assert json.loads(r.message)["model"] == str(models / "handover.yaml")
    assert os.stat(models / "handover.yaml").st_mode & 0o777 == 0o666 & ~UMASK
    h.set_params("ccdmp_learner", {"output_path": ""}, check=True)
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message
    new = json.loads(r.message)["model"]
    assert os.path.dirname(new) == str(models) and os.stat(new).st_mode & 0o777 == 0o664


def test_recorded_bags_get_the_users_umask(learner):
    """A recording lands under ``model_dir`` as the user's files: folder 0775 and files 0664 under umask 002."""
    h, proc, run = learner
    assert h.trigger("/ccdmp_learner/record_start").success
    pa = h.node.create_publisher(PoseStamped, "/partner/pose", STREAM_PUB_QOS)
    pr = h.node.create_publisher(PoseStamped, "/robot/pose", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pa.get_subscription_count() >= 1 and pr.get_subscription_count() >= 1, 20)
    t, leader, follower = handover_demo(duration=0.3)
    base = time.time()
    for k in range(len(t)):
        pa.publish(pose_to_pose_stamped(leader[k], base + t[k], "world"))
        pr.publish(pose_to_pose_stamped(follower[k], base + t[k], "world"))
        time.sleep(0.005)
    time.sleep(0.3)
    r = h.trigger("/ccdmp_learner/record_stop")
    assert r.success, r.message + process_output(proc)
    bag = os.path.join(run, json.loads(r.message)["bag"])  # relative to the learner's working directory
    assert os.path.dirname(bag) == str(run / "models")
    assert os.stat(bag).st_mode & 0o777 == 0o777 & ~UMASK
    files = os.listdir(bag)
    assert "metadata.yaml" in files and len(files) >= 2, files
    for name in files:
        assert os.stat(os.path.join(bag, name)).st_mode & 0o777 == 0o666 & ~UMASK, name


@needs_read_only
def test_model_dir_that_became_unusable_is_reported(learner, tmp_path):
    """
    A ``model_dir`` refused when set (a file, below a file) and at learn/record when it became a file or read-only.

    Before the fix a model_dir that was a file gave a traceback in the log and ``FileExistsError`` as the reason.
    """
    h, proc, run = learner
    bag = write_handover_bag(str(tmp_path / "demo"))
    (run / "afile").write_text("x")
    for value, words in [("afile", "afile is not a folder"), ("afile/sub", "afile is not a folder"),
                         (str(run / "afile" / "sub"), "cannot be created")]:
        (res,) = h.set_params("ccdmp_learner", {"model_dir": value})
        assert not res.successful and "model_dir" in res.reason and words in res.reason, res.reason
    # accepted while it could be created; a file appears there before the learn
    h.set_params("ccdmp_learner", {"model_dir": "later", "bag_path": bag, "output_path": ""}, check=True)
    (run / "later").write_text("not a folder")
    refused(h.trigger("/ccdmp_learner/learn"), "model_dir", "later is not a folder")
    refused(h.trigger("/ccdmp_learner/record_start"), "model_dir", "later is not a folder")
    # an existing folder made read-only after it was accepted
    h.set_params("ccdmp_learner", {"model_dir": "ro", "output_path": "ro/m.yaml"}, check=True)
    make_read_only(proc, run / "ro")
    refused(h.trigger("/ccdmp_learner/learn"), "model_dir", "read-only")
    refused(h.trigger("/ccdmp_learner/record_start"), "model_dir", "read-only")
    (res,) = h.set_params("ccdmp_learner", {"model_dir": "ro"})  # unchanged value, checked again
    assert not res.successful and "read-only" in res.reason, res.reason
    # the node kept serving: a good folder works again
    h.set_params("ccdmp_learner", {"model_dir": "models", "output_path": ""}, check=True)
    assert h.trigger("/ccdmp_learner/learn").success
    out = process_output(proc)
    assert "Traceback" not in out and "FileExistsError" not in out, out


@needs_read_only
@pytest.mark.parametrize("case", ["file", "below a file", "read-only", "below a read-only folder"])
def test_unusable_model_dir_at_start_exits_2(tmp_path, case, ros_domain):
    """A ``model_dir`` given at start that cannot be written: exit 2 and one line naming it, no traceback."""
    (tmp_path / "afile").write_text("x")
    (tmp_path / "ro").mkdir()
    value, words, ro = {"file": ("afile", "not a folder", ()),
                        "below a file": ("afile/models", "cannot be created", ()),
                        "read-only": ("ro", "is read-only", (tmp_path / "ro",)),
                        "below a read-only folder": ("ro/models", "cannot be created", (tmp_path / "ro",))}[case]
    proc = start_learner(tmp_path, {"model_dir": value}, ros_domain, read_only=ro)
    try:
        code = proc.wait(timeout=30)
    finally:
        stop_process(proc)
        if not ROOT:
            os.chmod(tmp_path / "ro", 0o755)
    out = process_output(proc)
    lines = [ln for ln in out.splitlines() if "cannot start" in ln]
    assert code == 2 and len(lines) == 1, out
    assert "model_dir" in lines[0] and words in lines[0] and "Traceback" not in out, out
    if ro:
        assert "read-only" in lines[0], out
