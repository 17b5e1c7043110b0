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

"""Pickles of numpy arrays are read; a pickle that names anything else (os.system) is refused before it runs."""
import os
import pickle

import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io.safe_pickle import ALLOWED, load_numpy_pickle


class _Calls:
    """Pickles into a call of ``func(*args)`` when loaded by a plain unpickler."""

    def __init__(self, func, *args):
        self.func, self.args = func, args

    def __reduce__(self):
        return self.func, self.args


def test_a_dict_of_arrays_as_the_handover_dataset_has_is_read(tmp_path):
    d = {"pose_receiver": np.random.default_rng(0).normal(size=(5, 34, 3)), "pose_object": np.zeros((5, 3)),
         "quat_object": np.tile([1.0, 0.0, 0.0, 0.0], (5, 1)), "label": "normal", "n": 5}
    path = tmp_path / "motion.pkl"
    for protocol in (3, 4):  # as the dataset (2 pickles bytes with _codecs.encode, 5 arrays with _frombuffer)
        path.write_bytes(pickle.dumps(d, protocol=protocol))
        got = load_numpy_pickle(path)
        assert set(got) == set(d) and got["label"] == "normal" and got["n"] == 5
        np.testing.assert_array_equal(got["pose_receiver"], d["pose_receiver"])


def test_a_pickle_of_os_system_is_refused_without_running_it(tmp_path):
    marker = tmp_path / "ran"
    path = tmp_path / "evil.pkl"
    path.write_bytes(pickle.dumps({"pose_object": _Calls(os.system, f"touch {marker}")}))
    with pytest.raises(CCDMPError) as e:
        load_numpy_pickle(path)
    message = str(e.value)
    assert "system" in message and "refused" in message and "\n" not in message, message
    assert not marker.exists()


@pytest.mark.parametrize("payload", [
    _Calls(eval, "1 + 1"),
    _Calls(np.load, "x.npy"),  # numpy, but not an array part
    _Calls(np.frombuffer, b"\0" * 8),
])
def test_only_the_numpy_array_parts_are_admitted(tmp_path, payload):
    assert len(ALLOWED) == 4
    path = tmp_path / "p.pkl"
    path.write_bytes(pickle.dumps(payload))
    with pytest.raises(CCDMPError, match="refused"):
        load_numpy_pickle(path)


@pytest.mark.parametrize("content", [b"", b"not a pickle", pickle.dumps([1, 2, 3])[:-3]])
def test_a_broken_file_is_one_line(tmp_path, content):
    path = tmp_path / "broken.pkl"
    path.write_bytes(content)
    with pytest.raises(CCDMPError) as e:
        load_numpy_pickle(path)
    assert "not a readable pickle" in str(e.value) and "\n" not in str(e.value)
