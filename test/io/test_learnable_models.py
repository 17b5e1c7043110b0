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
Learn never saves what it cannot run: clips that start and end moving, random smooth paths, real handovers.

Tracked handovers start and end moving (about 1 m/s at 30 Hz, a few mm of noise). Of 60 real ones
``ccdmp learn`` saved 45 and the loader then refused 26 of them (a raw weight bound of 100 K where the
forcing term multiplies the weights by the phase u = 0.01): now every saved model loads.
"""
import glob
import os

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.io.jobs import learn_to_file
from ccdmp_ros.io.model_file import load_model, MAX_REACH, runnable_model
from helpers.clips import dynamic_handover_clip, DYNAMIC_HANDOVER_ENV, moving_handover


def sign_change_rate(weights):
    """Return the share of neighbouring weight differences that change sign (position rows): 2/3 for noise."""
    d = np.diff(weights[:, :3], axis=0)
    return float(np.mean(np.sign(d[1:]) != np.sign(d[:-1])))


def saved_model_loads(tmp_path, t, leader, follower, n_basis, name="m.yaml"):
    """Learn with ``learn_to_file``; return the loaded model, or None when learning refused (and wrote nothing)."""
    out = tmp_path / name
    if out.exists():
        out.unlink()  # hypothesis examples share the folder
    try:
        result = learn_to_file("discrete-discrete", (t, follower), (t, leader), n_basis=n_basis, output=str(out))
    except CCDMPError as exc:
        assert "\n" not in str(exc) and not out.exists(), str(exc)
        return None
    model = load_model(result["model"])  # never saved what the loader refuses
    y, lead, _ = model.rollout(t, leader_poses=leader)
    assert np.all(np.isfinite(y)) and np.all(np.isfinite(lead))
    return model


# --- (i) clips cut out of a motion, at 10, 30 and 60 basis functions --------------------------------

@pytest.fixture(scope="module")
def moving_models():
    """Models of four noisy moving handovers (2 mm, 30 Hz) at 10, 30, 60 basis functions, with their reports."""
    out = {}
    for n_basis in (10, 30, 60):
        for seed in range(4):
            t, leader, follower = moving_handover(seed=seed)
            model, report = learn_ccdmp("discrete-discrete", (t, follower), (t, leader), n_basis=n_basis,
                                        follower_end="clip")
            out[n_basis, seed] = runnable_model(model, report), report
    return out


def test_every_moving_clip_that_learn_saves_loads(tmp_path):
    for n_basis in (10, 30, 60):
        for seed in range(2):
            t, leader, follower = moving_handover(seed=seed)
            saved_model_loads(tmp_path, t, leader, follower, n_basis, f"m{n_basis}_{seed}.yaml")


@pytest.mark.parametrize("n_basis, follower_mm, leader_mm", [(10, 12.0, 6.0), (30, 8.0, 5.0), (60, 8.0, 5.0)])
def test_moving_clips_are_reproduced_and_push_plausibly(moving_models, n_basis, follower_mm, leader_mm):
    """
    Follower RMSE (global, with the observed leader) 8.9-10.1 mm at 10 kernels, 4.6-6.3 at 30 and 60; leader 3.1-5.0.

    Before (rest held at the ends, ridge 1e-9): 14-17 mm. The largest reach is 4.4 m (the leader's start
    blend from rest to 1 m/s), with last weights of 19-38 K.
    """
    for seed in range(4):
        model, report = moving_models[n_basis, seed]
        assert report["rmse_m"] < follower_mm * 1e-3 and report["leader_rmse_m"] < leader_mm * 1e-3, report
        for lv in model.levels:
            assert lv.primitive.primitive.forcing_reach()[0].max() < 0.1 * MAX_REACH


@pytest.mark.parametrize("n_basis", [30, 60])
def test_moving_clips_weights_do_not_alternate(moving_models, n_basis):
    """
    Neighbouring weight differences change sign at most 30 % of the time (measured 8-26 %; noise would be 67 %).

    Before (ridge 1e-9 on raw weights) the noise of the 5-sample derivatives went into the weights: 43-61 %.
    At 10 kernels a kernel spans 7 samples and the rate (21-42 %, as before) is the motion's own shape.
    """
    for seed in range(4):
        model, _ = moving_models[n_basis, seed]
        for lv in model.levels:
            assert sign_change_rate(lv.primitive.primitive.weights) <= 0.3, (n_basis, seed, lv.name)


def test_moving_clips_weights_do_not_grow_with_the_number_of_basis_functions(moving_models):
    """The RMS weight at 60 kernels is within 1.3 times that at 10 (measured 1.02-1.04) and at 30 (0.99)."""
    for seed in range(4):
        for level in (0, 1):
            rms = {n: float(np.sqrt(np.mean(moving_models[n, seed][0].levels[level].primitive.primitive.weights ** 2)))
                   for n in (10, 30, 60)}
            assert rms[60] < 1.3 * rms[10] and rms[60] < 1.3 * rms[30], (seed, level, rms)


# --- (ii) random smooth paths with noise, random start and end velocities ---------------------------

def _hermite(t, p0, p1, v0, v1):
    """Cubic Hermite path (n, 3) from p0 at velocity v0 to p1 at v1 over ``t`` (n,)."""
    T = t[-1]
    s = (t / T)[:, None]
    h00, h10, h01, h11 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s, -2 * s**3 + 3 * s**2, s**3 - s**2
    return h00 * p0 + h10 * T * v0 + h01 * p1 + h11 * T * v1


@st.composite
def random_handovers(draw):
    """Draw ``(t, leader, follower, n_basis)``: smooth random paths at 30 Hz, ends moving at up to 1.5 m/s."""
    duration = draw(st.floats(2.1, 4.0))
    t = np.arange(int(duration * 30.0) + 1) / 30.0
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    noise = draw(st.sampled_from([0.0, 0.001, 0.003]))

    def path(scale):
        p0, p1 = rng.uniform(-scale, scale, 3), rng.uniform(-scale, scale, 3)
        v0, v1 = (rng.normal(0.0, 1.0, 3) * rng.uniform(0.0, 1.5) / np.sqrt(3.0) for _ in range(2))
        bump = np.outer(np.sin(np.pi * t / t[-1]) ** 2, rng.normal(0.0, 0.2, 3))
        return _hermite(t, p0, p1, v0, v1) + bump + rng.normal(0.0, noise, (t.size, 3))

    yaw = rng.uniform(-1.0, 1.0) * t / t[-1]
    leader = np.hstack([path(0.5), np.column_stack([0 * yaw, 0 * yaw, np.sin(yaw / 2), np.cos(yaw / 2)])])
    follower = np.hstack([leader[:, :3] + path(1.0), np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))])
    return t, leader, follower, draw(st.sampled_from([10, 30, 60]))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(demo=random_handovers())
def test_every_model_learn_saves_of_a_random_moving_demonstration_loads(tmp_path, demo):
    t, leader, follower, n_basis = demo
    saved_model_loads(tmp_path, t, leader, follower, n_basis)


# --- (iii) real handovers (dynamic handover dataset; skipped without it) ----------------------------

def _real_clips(n=20, seed=0):
    folder = os.environ.get(DYNAMIC_HANDOVER_ENV)
    if not folder:
        pytest.skip(f"set {DYNAMIC_HANDOVER_ENV} to a folder of the dynamic handover dataset's pickles")
    files = sorted(glob.glob(os.path.join(folder, "motion_normal_*.pkl")))
    if not files:
        pytest.skip(f"no motion_normal_*.pkl in {folder}")
    rng = np.random.default_rng(seed)
    return [files[i] for i in sorted(rng.choice(len(files), size=min(n, len(files)), replace=False))]


def test_every_real_handover_learn_saves_loads_and_most_are_saved(tmp_path):
    """Measured on 60 clips (seed 0): 55 saved, all load; before, 45 saved of which the loader refused 26."""
    saved = 0
    paths = _real_clips()
    for k, path in enumerate(paths):
        t, leader, follower = dynamic_handover_clip(path)
        saved += saved_model_loads(tmp_path, t, leader, follower, 30, f"m{k}.yaml") is not None
    assert saved >= 0.6 * len(paths), f"{saved} of {len(paths)} real handovers learned into loadable models"
