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

"""The command-line tests' demonstrations as files, and the models learned from them once per module."""


import pytest

from ccdmp_ros.cli import main
from helpers.data import handover, wiping, write_csv


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    t, lead, fol, loc = handover()
    tw, wipe = wiping()
    return {
        "dir": d, "t": t, "lead": lead, "fol": fol, "loc": loc,
        "leader_csv": write_csv(d / "leader.csv", t, lead),
        "follower_csv": write_csv(d / "follower.csv", t, fol),
        "wipe_csv": write_csv(d / "wipe.csv", tw, wipe),
    }


@pytest.fixture(scope="module")
def hand_model(files):
    out = str(files["dir"] / "hand.yaml")
    assert main(["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"],
                 "--follower", files["follower_csv"], "--basis", "30", "-o", out]) == 0
    return out


@pytest.fixture(scope="module")
def wipe_model(files):
    out = str(files["dir"] / "wipe.yaml")
    assert main(["learn", "--mode", "discrete-periodic", "--follower", files["wipe_csv"], "-o", out]) == 0
    return out
