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

"""Bad input to the core gives one-line CCDMPErrors: demonstrations, modes, fits, run-time poses."""


import numpy as np
import pytest

from ccdmp_ros.core.ccdmp import CCDMP, Level
from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.periodic_dmp import PeriodicDMP
from ccdmp_ros.core.pose_dmp import PosePrimitive
from ccdmp_ros.core.trajectory import derivatives
from helpers.cli import one_line_error
from helpers.data import handover, min_jerk


@pytest.fixture(scope="module")
def demo():
    return handover()


@pytest.mark.parametrize("problem, words", [
    ("nan_position", ["NaN"]), ("inf_quaternion", ["Inf"]), ("zero_quaternion", ["zero"]),
    ("wrong_columns", ["7 columns"]), ("repeated_time", ["increasing", "sample 41"]),
    ("decreasing_time", ["increasing"]), ("nan_time", ["NaN"]), ("too_few", ["fewer", "basis"]),
    ("time_length", ["samples"]),
])
def test_learn_ccdmp_refuses_bad_demonstrations(demo, problem, words):
    t, lead, fol, _ = demo
    t = t.copy()
    fol = fol.copy()
    if problem == "nan_position":
        fol[17, 1] = np.nan
    elif problem == "inf_quaternion":
        fol[5, 4] = np.inf
    elif problem == "zero_quaternion":
        fol[9, 3:] = 0.0
    elif problem == "wrong_columns":
        fol = fol[:, :6]
    elif problem == "repeated_time":
        t[41] = t[40]
    elif problem == "decreasing_time":
        t = t[::-1].copy()
    elif problem == "nan_time":
        t[3] = np.nan
    elif problem == "too_few":
        t, fol, lead = t[:20], fol[:20], lead[:20]
    elif problem == "time_length":
        t = t[:-3]
    with pytest.raises(CCDMPError) as e:
        lead_t = t[: len(lead)] if problem != "time_length" else np.linspace(0, 3, len(lead))
        learn_ccdmp("discrete-discrete", (t, fol), leader=(lead_t, lead), n_basis=30)
    one_line_error(e.value, *words)


def test_learn_ccdmp_refuses_bad_mode_and_basis(demo):
    t, lead, fol, _ = demo
    with pytest.raises(CCDMPError) as e:
        learn_ccdmp("discrete-spiral", (t, fol), leader=(t, lead))
    one_line_error(e.value, "mode")
    with pytest.raises(CCDMPError) as e:
        learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=1)
    one_line_error(e.value, "basis")
    with pytest.raises(CCDMPError) as e:
        learn_ccdmp("discrete-discrete", (t, fol), leader=None)
    one_line_error(e.value, "leader")


def test_non_periodic_periodic_demo_is_refused(demo):
    t, lead, fol, _ = demo
    for mode in ("discrete-periodic", "periodic-discrete"):
        with pytest.raises(CCDMPError) as e:
            learn_ccdmp(mode, (t, fol), leader=(t, lead), n_basis=30)
        one_line_error(e.value, "no dominant frequency")


def test_dmp_fit_refuses_bad_arrays():
    t = np.linspace(0, 2, 201)
    y = np.outer(min_jerk(t / 2), [0.3, 0.1, -0.2])
    dy, ddy = derivatives(y, t[1] - t[0])
    with pytest.raises(CCDMPError) as e:
        DiscreteDMP.fit(t[:20], y[:20], dy[:20], ddy[:20], n_basis=30)
    one_line_error(e.value, "fewer", "basis")
    yn = y.copy()
    yn[50, 0] = np.nan
    with pytest.raises(CCDMPError) as e:
        DiscreteDMP.fit(t, yn, dy, ddy, n_basis=30)
    one_line_error(e.value, "NaN")
    with pytest.raises(CCDMPError) as e:
        PeriodicDMP.fit(t, y, dy, ddy, frequency=0.0, n_basis=30)
    one_line_error(e.value, "frequency")
    with pytest.raises(CCDMPError) as e:
        PosePrimitive.fit("spline", t, np.hstack([y, np.tile([0, 0, 0, 1.0], (t.size, 1))]), 30)
    one_line_error(e.value, "kind")


def test_dmp_fit_refuses_non_increasing_time():
    """A repeated time stamp would silently learn the model on a wrong phase: refused."""
    t = np.linspace(0, 2, 201)
    y = np.outer(min_jerk(t / 2), [0.3, 0.1, -0.2])
    dy, ddy = derivatives(y, t[1] - t[0])
    tb = t.copy()
    tb[100] = tb[99]
    try:
        DiscreteDMP.fit(tb, y, dy, ddy, n_basis=30)
    except CCDMPError as e:
        one_line_error(e, "increasing")
    else:
        raise AssertionError("DiscreteDMP.fit accepted non-increasing times without a CCDMPError")


def test_dmp_fit_refuses_mismatched_shapes():
    """Fitting y and dy of different lengths raises a CCDMPError naming the shapes, not numpy's ValueError."""
    t = np.linspace(0, 2, 201)
    y = np.outer(min_jerk(t / 2), [0.3, 0.1, -0.2])
    dy, ddy = derivatives(y, t[1] - t[0])
    try:
        DiscreteDMP.fit(t, y[:-1], dy, ddy, n_basis=30)
    except CCDMPError as e:
        one_line_error(e, "shape")
    except Exception as e:  # noqa: B902 - any other type is the failure under test
        raise AssertionError(f"DiscreteDMP.fit with mismatched shapes raised {type(e).__name__}: {e}")
    else:
        raise AssertionError("DiscreteDMP.fit accepted mismatched shapes")


def test_runtime_bad_input_is_refused(demo):
    t, lead, fol, _ = demo
    model, _ = learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=30)
    model.reset(0.0, leader_pose=lead[0])
    model.step(0.5, lead[50])
    cases = [
        (lambda: model.step(0.4, lead[40]), ["before"]),
        (lambda: model.step(float("nan"), lead[40]), ["number"]),
        (lambda: model.step(0.6, [0, 0, 0, 0, 0, 0, 0]), ["zero quaternion"]),
        (lambda: model.step(0.6, [np.nan, 0, 0, 0, 0, 0, 1]), ["NaN"]),
        (lambda: model.step(0.6, [0, 0, 0]), ["7 numbers"]),
        (lambda: model.set_temporal_factor_ratio(0.0), ["ratio"]),
        (lambda: model.set_temporal_factor_ratio(float("inf")), ["ratio"]),
        (lambda: model.set_amplitude_scale(-1.0), ["amplitude"]),
        (lambda: model.set_leader_goal([1.0, np.nan, 0.0]), ["leader goal"]),
        (lambda: model.set_leader_goal([1.0, 2.0]), ["leader goal"]),
        (lambda: model.reset(float("inf")), ["finite"]),
        (lambda: model.rollout(np.array([0.0, 0.1, 0.3])), ["evenly"]),
        (lambda: model.rollout(np.linspace(0, 1, 11), leader_poses=np.zeros((11, 7))), ["zero"]),
        (lambda: CCDMP([Level(None, observed=True, demo_duration=3.0)]), ["leader"]),
        (lambda: Level(None), ["observed"]),
    ]
    for f, words in cases:
        with pytest.raises(CCDMPError) as e:
            f()
        one_line_error(e.value, *words)
    obs = CCDMP([Level(None, observed=True, demo_duration=3.0), model.levels[1]])
    with pytest.raises(CCDMPError) as e:
        obs.reset(0.0)
    one_line_error(e.value, "leader_pose")
