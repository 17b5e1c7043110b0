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
The real-handovers experiment (:mod:`ccdmp_ros.experiments.real_handovers`) on public recordings.

The KTH handover is installed with the package and always measured. The dynamic handover dataset
has no licence and is never installed: its tests take the folder of its ``motion_normal_*.pkl`` from
``CCDMP_DYNAMIC_HANDOVER_DIR`` and are skipped without it.
"""

import json
import os

import numpy as np
import pytest

from ccdmp_ros.experiments import real_handovers

pytestmark = pytest.mark.slow

DYNAMIC = os.environ.get("CCDMP_DYNAMIC_HANDOVER_DIR")


@pytest.fixture(scope="module")
def kth():
    return {"kth": real_handovers.kth_results(), "dynamic": None}


def test_the_kth_recording_as_exported_learns_into_a_runnable_model_and_meets_moved_partners(kth):
    """Read as OptiTrack writes it (no time column, 76 repeated frames): every KTH claim holds."""
    k = kth["kth"]
    assert k["reports"]["baton"]["repeated"] == 76 and k["reports"]["taker_hand"]["samples"] == 801
    failed = [c for c in real_handovers.claims(kth) if not c["holds"]]
    assert not failed, failed


def test_the_moved_and_turned_scene_at_its_own_pace_is_reproduced_along_the_path(kth):
    """The demonstration itself, 0.4 m away and turned 40 degrees: the taker's hand path within 3 cm RMSE."""
    rows = {x["method"]: x for x in kth["kth"]["rows"] if x["pace"] == 1.0}
    assert rows["CCDMP defaults"]["path_rmse_m"] < 0.03, rows["CCDMP defaults"]
    assert rows["CCDMP defaults"]["error_m"] < 0.01
    # a replay from the new start ignores the turn: decimetres off along the way
    assert rows["replay"]["path_rmse_m"] > 3 * rows["CCDMP defaults"]["path_rmse_m"]


def test_the_partner_clock_meets_faster_and_slower_kth_partners_at_the_handover(kth):
    """At 0.7x-1.6x the pace the partner clock's error at the handover moment stays under 3 cm, the time clock's not."""
    partner = [x for x in kth["kth"]["rows"] if x["method"] == "CCDMP defaults, partner clock"]
    timed = [x for x in kth["kth"]["rows"] if x["method"] == "CCDMP defaults"]
    assert max(x["error_m"] for x in partner) < 0.03, partner
    assert max(x["error_m"] for x in timed) > 0.1, timed


@pytest.mark.skipif(not DYNAMIC, reason="CCDMP_DYNAMIC_HANDOVER_DIR not set (the dynamic handover dataset is not "
                    "installed: no licence is stated)")
def test_the_dynamic_handover_claims_hold_on_held_out_partners():
    r = {"kth": real_handovers.kth_results(), "dynamic": real_handovers.dynamic_results(DYNAMIC)}
    failed = [c for c in real_handovers.claims(r) if not c["holds"]]
    assert not failed, failed
    assert np.isfinite(r["dynamic"]["hand_p99_speed_m_s"])


def test_the_cli_runs_it_and_refuses_a_data_folder_that_is_not_one(tmp_path, capsys):
    from ccdmp_ros import cli

    out = tmp_path / "exp"
    assert cli.main(["experiments", "--out", str(out), "--only", "real_handovers"]) == 0
    doc = json.loads((out / "results.json").read_text())
    (r,) = doc["experiments"]
    assert r["name"] == "real_handovers" and "dynamic set not given" in r["headline"]
    assert 10_000 < (out / "real_handovers.png").stat().st_size < 300_000
    capsys.readouterr()
    assert cli.main(["experiments", "--out", str(out), "--only", "real_handovers", "--data",
                     str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--data" in err[0]
