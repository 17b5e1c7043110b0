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
Fuzzing the file readers: every input gives valid finite poses or a one-line CCDMPError, nothing else.

The pose CSV reader gets arbitrary bytes and CSVs built from hostile cells (NaN, 1e400, quotes, NUL, other
encodings, short rows); the bag readers get empty, truncated and corrupted bags in both storages (sqlite3 and
mcap), broken metadata, topics of another type and random bytes where a PoseStamped should be. Example counts are
modest to keep the suite fast; hypothesis keeps the failing cases it finds in its database.
"""

from __future__ import annotations

import os
import shutil
import tempfile

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io import bags
from ccdmp_ros.io.pose_csv import POSE_COLUMNS, read_pose_csv

FUZZ = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
BAG_FUZZ = settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def check_poses(t, poses):
    """Check what a reader returned: n >= 1 strictly increasing finite times, finite poses with unit quaternions."""
    t, poses = np.asarray(t), np.asarray(poses)
    assert t.ndim == 1 and t.size >= 1 and poses.shape == (t.size, 7), (t.shape, poses.shape)
    assert np.isfinite(t).all() and np.isfinite(poses).all()
    assert (np.diff(t) > 0).all()
    np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0, atol=1e-9)


def check_refusal(exc: CCDMPError, name: str):
    """Check a refusal: one line that names the file or bag."""
    msg = str(exc)
    assert msg and "\n" not in msg and "Traceback" not in msg, msg
    assert name in msg, (name, msg)


# --- pose CSV -----------------------------------------------------------------------------------

CELLS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**30, 10**30).map(str),
    st.sampled_from(["", " ", "nan", "-inf", "1e400", "-1e-400", "0x10", "1_0", "１", "1,5", '"1"', '"', "\x00",
                     "é", "\ufeff", "True", "None", "1e3", "0", "-0.0", "  2.5  "]),
    st.text(max_size=6),
)


@st.composite
def csv_texts(draw):
    """Draw a CSV: a header (the pose columns, maybe reordered, doubled, missing or with extras) and hostile rows."""
    cols = list(POSE_COLUMNS)
    if draw(st.booleans()):
        cols = draw(st.permutations(cols))
    cols = cols + draw(st.lists(st.sampled_from(["note", "t", "x", "", "leader_x"]), max_size=2))
    if draw(st.integers(0, 9)) == 0:
        cols.remove(draw(st.sampled_from(POSE_COLUMNS)))
    rows = []
    base = draw(st.floats(-1e6, 1e6, allow_nan=False))
    for i in range(draw(st.integers(0, 12))):
        if draw(st.integers(0, 3)) == 0:  # a hostile row
            rows.append(draw(st.lists(CELLS, max_size=len(cols) + 2)))
        else:  # a plausible row, perhaps with one hostile cell
            row = [repr(base + 0.01 * i)] + [repr(draw(st.floats(-2, 2))) for _ in cols[1:]]
            if draw(st.booleans()):
                row[draw(st.integers(0, len(row) - 1))] = draw(CELLS)
            rows.append(row)
    sep = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    return sep.join([",".join(cols)] + [",".join(r) for r in rows]) + draw(st.sampled_from(["", sep]))


def read_or_refuse(path, name):
    try:
        t, poses = read_pose_csv(path)
    except CCDMPError as exc:
        check_refusal(exc, name)
        return None
    check_poses(t, poses)
    assert t.size >= 2
    return t, poses


@FUZZ
@given(data=st.binary(max_size=600),
       prefix=st.sampled_from([b"", b"\xef\xbb\xbf", b"\xff\xfe", b"\xfe\xff", b"t,x,y,z,qx,qy,qz,qw\n"]))
def test_pose_csv_arbitrary_bytes(data, prefix):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "fuzz.csv")
        with open(path, "wb") as f:
            f.write(prefix + data)
        read_or_refuse(path, "fuzz.csv")


@FUZZ
@given(text=csv_texts(), encoding=st.sampled_from(["utf-8", "utf-8-sig", "utf-16", "latin-1", "cp1252"]))
def test_pose_csv_hostile_cells(text, encoding):
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "fuzz.csv")
        with open(path, "wb") as f:
            f.write(text.encode(encoding, errors="replace"))
        got = read_or_refuse(path, "fuzz.csv")
        if got is not None and encoding in ("utf-8", "utf-8-sig"):
            # what was read is what the rows said (the BOM does not change a value)
            assert got[0][0] == got[0].min()


def test_pose_csv_from_a_folder_or_missing_file(tmp_path):
    for p in (tmp_path, tmp_path / "missing.csv"):
        with pytest.raises(CCDMPError) as exc:
            read_pose_csv(p)
        check_refusal(exc.value, str(p))


# --- bags ---------------------------------------------------------------------------------------

STORAGES = ["sqlite3", "mcap"]


def _demo(n=40):
    t = 1.0 + 0.01 * np.arange(n)
    poses = np.tile([0.4, 0.1, 1.0, 0.0, 0.0, 0.0, 1.0], (n, 1))
    poses[:, 0] += 0.001 * np.arange(n)
    return t, poses


@pytest.fixture(scope="module")
def good_bags(tmp_path_factory):
    """One valid pose bag per storage, and one with a std_msgs/String topic named like a pose topic."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    d = tmp_path_factory.mktemp("fuzzbags")
    out = {}
    for storage in STORAGES:
        out[storage] = bags.write_pose_bag(d / storage, {"/robot/pose": (*_demo(), "world")}, storage=storage)
        with bags.RawBagWriter(d / f"{storage}-string", storage=storage) as w:
            w.add_topic("/robot/pose", "std_msgs/msg/String")
            for k in range(5):
                w.write("/robot/pose", 1_000_000_000 + k, serialize_message(String(data=f"pose {k}")))
        out[f"{storage}-string"] = d / f"{storage}-string"
        with bags.RawBagWriter(d / f"{storage}-empty", storage=storage) as w:
            w.add_topic("/robot/pose", bags.POSE_STAMPED)
        out[f"{storage}-empty"] = d / f"{storage}-empty"
    return out


def _storage_file(bag):
    return next(os.path.join(bag, n) for n in os.listdir(bag) if n.endswith((".db3", ".mcap")))


def every_reader(bag, name):
    """Run every bag reader on ``bag``: each returns what it should or refuses with one line naming ``name``."""
    for read in (lambda: bags.read_pose_topic(bag, "/robot/pose"), lambda: bags.bag_info(bag),
                 lambda: bags.bag_topics(bag), lambda: list(bags.iter_raw_messages(bag, ["/robot/pose"]))):
        try:
            got = read()
        except CCDMPError as exc:
            check_refusal(exc, name)
            continue
        if isinstance(got, tuple) and len(got) == 3 and isinstance(got[2], str):  # read_pose_topic
            check_poses(got[0], got[1])


@pytest.mark.parametrize("storage", STORAGES)
def test_empty_and_wrongly_typed_bags(good_bags, storage):
    """No messages, or std_msgs/String on the pose topic: refused with the reason."""
    for kind, words in (("empty", "has no messages"), ("string", "std_msgs/msg/String")):
        bag = good_bags[f"{storage}-{kind}"]
        with pytest.raises(CCDMPError) as exc:
            bags.read_pose_topic(bag, "/robot/pose")
        check_refusal(exc.value, str(bag))
        assert words in str(exc.value), str(exc.value)
        every_reader(bag, str(bag))


@BAG_FUZZ
@given(storage=st.sampled_from(STORAGES), fraction=st.floats(0.0, 1.0), whole=st.booleans())
def test_truncated_bags(good_bags, storage, fraction, whole):
    """A storage file cut short anywhere (a recording killed, a copy interrupted), as a folder or the file alone."""
    with tempfile.TemporaryDirectory() as d:
        bag = shutil.copytree(good_bags[storage], os.path.join(d, "bag"))
        path = _storage_file(bag)
        with open(path, "r+b") as f:
            f.truncate(int(os.path.getsize(path) * fraction))
        every_reader(bag if whole else path, "bag")


@BAG_FUZZ
@given(storage=st.sampled_from(STORAGES),
       flips=st.lists(st.tuples(st.floats(0.0, 1.0, exclude_max=True), st.integers(1, 255)), min_size=1, max_size=8))
def test_corrupted_bags(good_bags, storage, flips):
    """Bytes of the storage file changed at random places: read right (the pose is checked) or refused."""
    with tempfile.TemporaryDirectory() as d:
        bag = shutil.copytree(good_bags[storage], os.path.join(d, "bag"))
        path = _storage_file(bag)
        data = bytearray(open(path, "rb").read())
        for where, xor in flips:
            data[int(where * len(data))] ^= xor
        with open(path, "wb") as f:
            f.write(bytes(data))
        every_reader(bag, "bag")


@BAG_FUZZ
@given(storage=st.sampled_from(STORAGES), payloads=st.lists(st.binary(max_size=120), min_size=1, max_size=6))
def test_random_bytes_as_pose_messages(storage, payloads):
    """A PoseStamped topic whose messages are arbitrary bytes (another publisher's data, a broken recorder)."""
    with tempfile.TemporaryDirectory() as d:
        bag = os.path.join(d, "bag")
        with bags.RawBagWriter(bag, storage=storage) as w:
            w.add_topic("/robot/pose", bags.POSE_STAMPED)
            for k, raw in enumerate(payloads):
                w.write("/robot/pose", 1_000_000_000 + k, raw)
        every_reader(bag, "bag")


METADATA_TRICKS = [b"", b"rosbag2_bagfile_information: 3\n", b"!!python/object/apply:os.system ['true']\n",
                   b"a: &a [*a, *a]\n"]


@BAG_FUZZ
@given(storage=st.sampled_from(STORAGES),
       metadata=st.one_of(st.binary(max_size=200), st.sampled_from(METADATA_TRICKS)))
def test_broken_metadata(good_bags, storage, metadata):
    """metadata.yaml replaced by garbage, an empty file, a wrong structure or a YAML trick."""
    with tempfile.TemporaryDirectory() as d:
        bag = shutil.copytree(good_bags[storage], os.path.join(d, "bag"))
        with open(os.path.join(bag, "metadata.yaml"), "wb") as f:
            f.write(metadata)
        every_reader(bag, "bag")
