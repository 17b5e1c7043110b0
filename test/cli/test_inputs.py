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
The command line's files: no verb destroys its input or writes into a missing folder.

Also the user's file mode, CSV encodings, rollout sizes and implausible positions.
"""

import os

import numpy as np
import pytest

from ccdmp_ros.cli import main
from ccdmp_ros.core.errors import CCDMPError
from helpers.cli import ccdmp, ccdmp_in_process, ccdmp_main, content, refused, refused_in_process
from helpers.data import handover, read_out, write_csv


@pytest.fixture(scope="module")
def edges(tmp_path_factory):
    d = tmp_path_factory.mktemp("edges")
    t, lead, fol, _ = handover()
    leader, follower = write_csv(d / "leader.csv", t, lead), write_csv(d / "follower.csv", t, fol)
    model = str(d / "hand.yaml")
    assert ccdmp_main(["learn", "--mode", "discrete-discrete", "--leader", leader, "--follower", follower,
                       "-o", model]) == 0
    from ccdmp_ros.io.bags import write_pose_bag

    bag = write_pose_bag(d / "bag", {"/partner/pose": (t, lead, "world"), "/robot/pose": (t, fol, "world")})
    return {"dir": d, "leader": leader, "follower": follower, "model": model, "bag": str(bag)}


def test_learn_and_rollout_refuse_to_overwrite_their_input(edges, tmp_path):
    """
    The real command: ``learn -o FOLLOWER.csv`` and ``rollout MODEL -o MODEL`` exit 2; the input is untouched.

    Before the fix both exited 0: the demonstration became a model, the model a CSV.
    """
    before = content(edges["follower"], edges["model"])
    refused(ccdmp_in_process("learn", "--mode", "discrete-discrete", "--leader", edges["leader"], "--follower",
                             edges["follower"], "-o", edges["follower"]), "learn", "follower input", edges["follower"])
    refused(ccdmp_in_process("rollout", edges["model"], "-o", edges["model"]), "rollout", "model input", edges["model"])
    assert content(edges["follower"], edges["model"]) == before


def test_every_alias_of_an_input_is_refused(edges, tmp_path, capsys):
    """The leader, a bag file or folder, a symlink, a hard link, ``./`` and ``..`` spellings: all refused."""
    d = edges["dir"]
    link, hard = tmp_path / "link.csv", tmp_path / "hard.csv"
    os.symlink(edges["follower"], link)
    os.link(edges["follower"], hard)
    model_link = tmp_path / "model-link.yaml"
    os.symlink(edges["model"], model_link)
    db3 = next(str(p) for p in (d / "bag").iterdir() if p.suffix == ".db3")
    learn = ["learn", "--mode", "discrete-discrete", "--leader", edges["leader"], "--follower", edges["follower"]]
    bag_learn = ["learn", "--mode", "discrete-discrete", "--leader", f"{edges['bag']}:/partner/pose",
                 "--follower", f"{edges['bag']}:/robot/pose"]
    before = content(edges["follower"], edges["leader"], edges["model"], edges["bag"])
    for argv, words in [
        (learn + ["-o", link], ["follower input"]),
        (learn + ["-o", hard], ["follower input"]),
        (learn + ["-o", edges["leader"]], ["leader input"]),
        (learn + ["-o", str(d / "sub" / ".." / "leader.csv")], ["leader input"]),
        (bag_learn + ["-o", f"{edges['bag']}/metadata.yaml"], ["inside the follower input"]),
        (["learn", "--mode", "discrete-discrete", "--leader", f"{db3}:/partner/pose", "--follower",
          f"{db3}:/robot/pose", "-o", db3], ["follower input", db3]),
        (["rollout", edges["model"], "-o", model_link], ["model input"]),
        (["rollout", model_link, "-o", edges["model"]], ["model input"]),
        (["rollout", edges["model"], "--leader", edges["leader"], "-o", edges["leader"]], ["leader input"]),
    ]:
        (d / "sub").mkdir(exist_ok=True)
        refused_in_process(capsys, argv, argv[0], *words)
    assert content(edges["follower"], edges["leader"], edges["model"], edges["bag"]) == before
    # another file beside them is written as before
    assert main(learn + ["-o", str(tmp_path / "new.yaml")]) == 0 and (tmp_path / "new.yaml").is_file()


def test_no_other_verb_writes_over_an_input(edges, tmp_path):
    """``record -o`` must name a new bag (an existing one, e.g. an input of play, is refused): exit 2, bag intact."""
    before = content(edges["bag"])
    refused(ccdmp("record", "-o", edges["bag"], "/a", "--duration", "0.1"), "record", "exists already")
    assert content(edges["bag"]) == before


def _csv_bytes(edges):
    with open(edges["follower"], "rb") as f:
        return f.read()


def test_csv_encodings(edges, tmp_path, capsys):
    """
    UTF-8 with a byte order mark is read; UTF-16, a Latin-1 byte, binary: one line with the line and byte offset.

    Before the fix each refused file gave ``UnicodeDecodeError`` (no file, no line; a traceback from the library).
    """
    raw = _csv_bytes(edges)
    lines = raw.split(b"\n")
    rows = [ln + (b",caf\xe9" if i == 4 else b",ok") if ln else ln for i, ln in enumerate(lines[1:], start=1)]
    latin = b"\n".join([lines[0] + b",note"] + rows)
    bad_at = latin.index(b"\xe9")
    cases = {
        "utf16.csv": (raw.decode().encode("utf-16"), ["UTF-16", "byte order mark", "save it as UTF-8"]),
        "utf16be.csv": (b"\xfe\xff" + raw.decode().encode("utf-16-be"), ["UTF-16"]),
        "latin1.csv": (latin, ["line 5", f"byte {bad_at}", "0xe9", "not UTF-8"]),
        "binary.csv": (bytes(range(256)) * 4, ["line 2", "byte 128", "0x80", "not UTF-8"]),
    }
    for name, (data, words) in cases.items():
        (tmp_path / name).write_bytes(data)
    r = ccdmp_in_process("learn", "--mode", "discrete-discrete", "--leader", edges["leader"], "--follower",
                         tmp_path / "latin1.csv", "-o", tmp_path / "m.yaml")
    refused(r, "learn", "latin1.csv", *cases["latin1.csv"][1])
    for name, (_data, words) in cases.items():
        refused_in_process(capsys, ["learn", "--mode", "discrete-discrete", "--leader", edges["leader"],
                                    "--follower", tmp_path / name, "-o", tmp_path / "m.yaml"],
                           "learn", name, *words)
    assert not (tmp_path / "m.yaml").exists()
    # a byte order mark (as spreadsheets save UTF-8) is accepted: the same model as without it
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + raw)
    from ccdmp_ros.io.pose_csv import read_pose_csv

    t0, p0 = read_pose_csv(edges["follower"])
    t1, p1 = read_pose_csv(tmp_path / "bom.csv")
    np.testing.assert_array_equal(t0, t1)
    np.testing.assert_array_equal(p0, p1)
    assert ccdmp_main(["learn", "--mode", "discrete-discrete", "--leader", edges["leader"], "--follower",
                       tmp_path / "bom.csv", "-o", tmp_path / "bom.yaml"]) == 0


def test_rollout_sizes_that_cannot_be_computed_are_refused(edges, tmp_path, capsys):
    """
    Over 1e7 samples or integration steps, or a ratio over 1000: refused with the reason, nothing written.

    Before the fix: MemoryError (7.11 PiB) for ``--duration 1e300``, ValueError for the others, each as a
    Python exception's text (and ``--tfr 1000 --duration 100`` took 14 s and 3.5 GB).
    """
    out = tmp_path / "o.csv"
    refused(ccdmp_in_process("rollout", edges["model"], "-o", out, "--duration", "1e300"), "rollout",
            "--duration", "samples", "1e+07")
    for extra, words in [
        (["--dt", "1e-9", "--duration", "1e6"], ["1e+15 samples"]),
        (["--dt", "1e-300"], ["samples"]),
        (["--duration", "1e5", "--dt", "0.001"], ["1e+08 samples"]),
        (["--tfr", "1e300"], ["--tfr", "at most 1000"]),
        (["--tfr", "1000", "--duration", "1000"], ["integration steps", "--tfr"]),
        (["--amplitude", "1e300"], ["--amplitude", "at most 1000"]),
    ]:
        refused_in_process(capsys, ["rollout", edges["model"], "-o", out] + extra, "rollout", *words)
    assert not out.exists()
    # the bounds leave real use alone: a fast follower over a short time, a fine step
    assert ccdmp_main(["rollout", edges["model"], "-o", out, "--tfr", "1000", "--duration", "0.5"]) == 0
    assert ccdmp_main(["rollout", edges["model"], "-o", out, "--dt", "1e-4", "--duration", "1"]) == 0
    assert read_out(out)[0].size == 10001


def test_the_step_bound_counts_the_steps_of_many_basis_functions(tmp_path, capsys):
    """
    A 1000-basis model takes 12 000 integration steps per demonstration: ``--duration 5000`` is refused.

    The bound counted 512 steps per demonstration whatever the model: 1.3e6 steps, accepted, for a
    rollout that integrates 3e7 of them (a 1.4 GB forcing array).
    """
    from ccdmp_ros.io import jobs
    from helpers.data import handover_demo

    model = str(tmp_path / "big.yaml")
    t, leader, follower = handover_demo(rate_hz=500.0)
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), n_basis=1000, output=model)
    out = tmp_path / "o.csv"
    refused_in_process(capsys, ["rollout", model, "-o", out, "--duration", "5000", "--dt", "0.01"], "rollout",
                       "integration steps")
    assert not out.exists()
    assert ccdmp_main(["rollout", model, "-o", out, "--duration", "3"]) == 0  # its own motion: taken
    assert read_out(out)[0].size > 100


def test_an_observed_leader_too_long_for_the_step_is_refused(edges, tmp_path, capsys):
    """The duration of an observed ``--leader`` (1e9 s between its first and last stamp) is bounded the same way."""
    t, lead = np.array([0.0, 1e9]), np.tile([0.6, 0.0, 0.3, 0, 0, 0, 1.0], (2, 1))
    far = write_csv(tmp_path / "long.csv", t, lead)
    refused_in_process(capsys, ["rollout", edges["model"], "-o", tmp_path / "o.csv", "--leader", far],
                       "rollout", "observed leader", "samples")


def test_implausible_positions_are_refused_and_nothing_non_finite_is_written(edges, tmp_path, capsys):
    """
    ``--follower-start`` / ``--leader-goal`` beyond 1e3 m: refused; a rollout that goes non-finite: not written.

    Before the fix ``--follower-start 1e308 0 0`` and ``--leader-goal 1e308 0 0`` exited 0 with NaN in the CSV.
    """
    out = tmp_path / "o.csv"
    refused(ccdmp_in_process("rollout", edges["model"], "-o", out, "--follower-start", "1e308", "0", "0"), "rollout",
            "--follower-start", "plausible", "1000 m")
    for extra, words in [(["--leader-goal", "1e308", "0", "0"], ["--leader-goal", "plausible"]),
                         (["--leader-goal", "0", "-1001", "0"], ["--leader-goal", "1001 m"]),
                         (["--follower-start", "0", "0", "inf"], ["--follower-start", "finite"])]:
        refused_in_process(capsys, ["rollout", edges["model"], "-o", out] + extra, "rollout", *words)
    assert not out.exists()
    assert ccdmp_main(["rollout", edges["model"], "-o", out, "--leader-goal", "999", "0", "0"]) == 0
    _t, fol, lead = read_out(out)
    assert np.isfinite(fol).all() and np.isfinite(lead).all()


def test_the_pose_csv_writer_never_writes_a_non_finite_value(tmp_path):
    """``write_pose_csv`` refuses NaN/Inf (naming the row and the column) and leaves an existing file as it was."""
    from ccdmp_ros.io.pose_csv import write_pose_csv

    path = tmp_path / "o.csv"
    path.write_text("old\n")
    poses = np.tile([0.0, 0, 0, 0, 0, 0, 1], (3, 1))
    for bad in (np.nan, np.inf, -np.inf):
        p = poses.copy()
        p[2, 1] = bad
        with pytest.raises(CCDMPError) as exc:
            write_pose_csv(path, [0.0, 0.1, 0.2], p, leader=poses)
        msg = str(exc.value)
        assert "\n" not in msg and "row 4" in msg and "y at t = 0.2" in msg and "not written" in msg, msg
        assert path.read_text() == "old\n"


def test_a_too_short_demonstration_names_its_file_or_topic(edges, tmp_path, capsys):
    """Before the fix the message was only "demonstration has 3 samples, fewer than the 30 basis functions"."""
    t, lead, fol, _ = handover()
    short = write_csv(tmp_path / "short.csv", t[:3], fol[:3])
    short_leader = write_csv(tmp_path / "short_leader.csv", t[:3], lead[:3])
    refused(ccdmp_in_process("learn", "--mode", "discrete-discrete", "--leader", edges["leader"], "--follower", short,
                             "-o", tmp_path / "m.yaml"), "learn", "short.csv", "3 samples", "30 basis functions")
    refused_in_process(capsys, ["learn", "--mode", "discrete-discrete", "--leader", short_leader, "--follower",
                                edges["follower"], "-o", tmp_path / "m.yaml"], "learn", "short_leader.csv", "3 samples")
    from ccdmp_ros.io.bags import write_pose_bag

    bag = write_pose_bag(tmp_path / "short_bag", {"/robot/pose": (t[:5], fol[:5], "world"),
                                                  "/partner/pose": (t, lead, "world")})
    refused_in_process(capsys, ["learn", "--mode", "discrete-discrete", "--leader", f"{bag}:/partner/pose",
                                "--follower", f"{bag}:/robot/pose", "-o", tmp_path / "m.yaml"],
                       "learn", f"{bag}:/robot/pose", "5 samples")
    # long enough each, but overlapping for only a moment: both named
    late = write_csv(tmp_path / "late.csv", t + t[-1] - 0.02, lead)
    refused_in_process(capsys, ["learn", "--mode", "discrete-discrete", "--leader", late, "--follower",
                                edges["follower"], "-o", tmp_path / "m.yaml"], "learn", "follower.csv",
                       "late.csv", "fewer than the 30")
    assert not (tmp_path / "m.yaml").exists()


def test_loading_a_model_never_runs_code(edges, tmp_path, capsys):
    """A model file with Python tags is refused by ``ccdmp rollout`` (safe YAML loading); the code does not run."""
    marker = tmp_path / "ran"
    for k, (tag, arg) in enumerate([("!!python/object/apply:os.system", f' ["touch {marker}"]'),
                                    ("!!python/object/new:os.system", f' ["touch {marker}"]'),
                                    ("!!python/name:os.system", "")]):
        evil = tmp_path / f"evil{k}.yaml"
        evil.write_text(f"format: ccdmp_ros/model\nversion: 1\nmode: discrete-discrete\nlevels: {tag}{arg}\n")
        if k == 0:
            refused(ccdmp_in_process("rollout", evil, "-o", tmp_path / "o.csv"), "rollout", evil.name)
        else:
            refused_in_process(capsys, ["rollout", evil, "-o", tmp_path / "o.csv"], "rollout", evil.name)
    assert not marker.exists() and not (tmp_path / "o.csv").exists()


def test_writers_refuse_a_missing_folder_instead_of_creating_it(files, hand_model, tmp_path):
    """Refuse ``learn -o``, ``rollout -o``, ``demo --out``, ``record -o`` into a missing folder: exit 2, none made."""
    missing = tmp_path / "no" / "such"
    refused(ccdmp_in_process("learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"], "--follower",
                             files["follower_csv"], "-o", missing / "x.yaml"), "learn", str(missing), "does not exist")
    refused(ccdmp_in_process("rollout", hand_model, "-o", missing / "x.csv"), "rollout", str(missing), "does not exist")
    refused(ccdmp("demo", "--out", missing / "demo"), "demo", str(missing), "does not exist")
    refused(ccdmp("record", "-o", missing / "bag", "/a"), "record", str(missing), "does not exist")
    assert not (tmp_path / "no").exists()
    r = ccdmp_in_process("learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"], "--follower",
                         files["follower_csv"], "-o", "/nonexistent/x.yaml")
    refused(r, "learn", "/nonexistent", "does not exist")
    assert not os.path.exists("/nonexistent")


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o002])
def test_models_and_csvs_get_the_users_file_mode(files, tmp_path, umask):
    """Files are written as any new file of the user (``0o666 & ~umask``, not 0600), atomically, no temporary left."""
    model = tmp_path / "m.yaml"
    r = ccdmp_in_process("learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"], "--follower",
                         files["follower_csv"], "-o", model, umask=umask)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out.csv"
    r = ccdmp_in_process("rollout", model, "-o", out, umask=umask)
    assert r.returncode == 0, r.stderr
    for path in (model, out):
        assert (os.stat(path).st_mode & 0o777) == 0o666 & ~umask, (path, oct(os.stat(path).st_mode))
    # rewriting replaces the file (rename), with the mode of the current umask
    first = os.stat(out).st_ino
    r = ccdmp_in_process("rollout", model, "-o", out, "--duration", "1", umask=0o077)
    assert r.returncode == 0, r.stderr
    assert os.stat(out).st_ino != first and (os.stat(out).st_mode & 0o777) == 0o600
    assert read_out(out)[0][-1] == pytest.approx(1.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.yaml", "out.csv"]
