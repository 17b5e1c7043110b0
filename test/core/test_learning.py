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

"""Decomposition (Sec. III-E, IV-B), learning from one demonstration and model files."""
import os

import numpy as np
import pytest
import yaml

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.decomposition import decompose, dominant_frequency
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.io.jobs import learn_to_file
from ccdmp_ros.io.model_file import load_model, save_model

F_WIPE = 1.37
T_WIPE = 12.0


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def wiping(fs, seed=1, noise=0.0003, envelope=(0.7, 1.3)):
    """12 s of a discrete min-jerk path with a 1.37 Hz two-harmonic pattern whose amplitude grows."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, T_WIPE, int(T_WIPE * fs) + 1)
    s = t / T_WIPE
    path = np.array([0.3, -0.2, 0.4]) + np.outer(min_jerk(s), [0.5, 0.3, -0.1])
    w = 2 * np.pi * F_WIPE * t
    env = envelope[0] + (envelope[1] - envelope[0]) * s
    pattern = env[:, None] * np.column_stack([0.04 * np.sin(w), 0.02 * np.sin(2 * w + 0.5), 0.005 * np.cos(w)])
    y = path + pattern + rng.normal(0.0, noise, (t.size, 3))
    return t, y, path, env


def as_poses(p, rotvec=None):
    r = np.zeros_like(p) if rotvec is None else rotvec
    return np.hstack([p, quat.exp(r)])


# --- decomposition ------------------------------------------------------------------------------

def test_dominant_frequency_far_finer_than_one_bin():
    t, y, _, _ = wiping(100)
    f = dominant_frequency(t, y)
    assert 1.0 / T_WIPE > 0.08  # one FFT bin is 0.083 Hz
    assert abs(f - F_WIPE) / F_WIPE < 0.002, f"{f} Hz vs {F_WIPE} Hz"


def test_decomposition_recovers_path_and_amplitude_envelope():
    t, y, path, env = wiping(500)
    dec = decompose(t, y)
    assert abs(dec.frequency - F_WIPE) / F_WIPE < 0.002
    err = np.linalg.norm(dec.discrete - path, axis=1)
    assert err.max() < 2e-3, f"discrete part off the true path by {err.max()} m"
    one_period = int(500 / F_WIPE)
    assert err[one_period:-one_period].max() < 1e-3
    assert np.allclose(dec.discrete + dec.periodic, y)
    expected = np.interp(dec.amplitude_progress, t / T_WIPE, env)
    expected /= expected.mean()
    assert np.max(np.abs(dec.amplitude_gain - expected)) < 0.03, (dec.amplitude_gain, expected)
    assert np.all(np.diff(dec.amplitude_gain) > 0), "the envelope grows: so must the profile"


def test_decomposition_at_100hz_sampling():
    """
    A 100 Hz recording (the ROS default rate) of a 1.37 Hz wiping pattern must decompose.

    Only ~73 samples per period, so the periods must be averaged at any sampling rate.
    """
    t, y, path, _ = wiping(100)
    try:
        dec = decompose(t, y)
    except CCDMPError as e:
        pytest.fail(f"decomposition.decompose refuses a 100 Hz, 1.37 Hz wiping demo: {e}")
    assert abs(dec.frequency - F_WIPE) / F_WIPE < 0.002
    assert np.linalg.norm(dec.discrete - path, axis=1).max() < 2e-3


def test_learn_discrete_periodic_from_100hz_wiping():
    """The same through learn_ccdmp (and so through `ccdmp learn` and the learner node)."""
    t, y, _, _ = wiping(100)
    try:
        _, report = learn_ccdmp("discrete-periodic", (t, as_poses(y)), n_basis=30)
    except CCDMPError as e:
        pytest.fail(f"learn_ccdmp('discrete-periodic') fails on a 100 Hz wiping demo: {e}")
    assert abs(report["frequency_hz"] - F_WIPE) / F_WIPE < 0.002
    assert report["rmse_m"] < 3e-3


@pytest.mark.parametrize("kind", ["noise", "reach", "reach+noise"])
def test_no_dominant_frequency_is_refused(kind):
    rng = np.random.default_rng(4)
    t = np.linspace(0.0, 12.0, 1201)
    reach = np.outer(min_jerk(t / 12.0), [0.5, 0.3, -0.1])
    y = {"noise": rng.normal(0, 0.01, (t.size, 3)), "reach": reach,
         "reach+noise": reach + rng.normal(0, 0.001, (t.size, 3))}[kind]
    with pytest.raises(CCDMPError, match="no dominant frequency"):
        dominant_frequency(t, y)
    with pytest.raises(CCDMPError, match="no dominant frequency"):
        learn_ccdmp("discrete-periodic", (t, as_poses(y)), n_basis=30)


def test_wiping_decomposition_learns_the_model():
    t, y, path, _ = wiping(500)
    model, report = learn_ccdmp("discrete-periodic", (t, as_poses(y)), n_basis=30)
    assert abs(report["frequency_hz"] - F_WIPE) / F_WIPE < 0.002
    assert report["rmse_m"] < 3e-3, report
    _, leader, _ = model.rollout(t)
    assert np.linalg.norm(leader[:, :3] - path, axis=1).max() < 3e-3


# --- learning from uneven, noisy timestamps -----------------------------------------------------------

def handover_demo(t, T=4.0):
    s = np.clip(t / T, 0, 1)
    lead = as_poses(np.array([0.6, 0.0, 0.3]) + np.outer(min_jerk(s), [0.1, 0.2, 0.05]),
                    np.outer(min_jerk(s), [0.0, 0.2, 0.5]))
    loc_p = np.array([-0.4, 0.1, -0.1]) + np.outer(min_jerk(s), [0.35, -0.1, 0.1])
    loc = as_poses(loc_p, np.outer(1 - min_jerk(s), [0.3, 0.0, 0.1]))
    fol = np.hstack([lead[:, :3] + quat.rotate(lead[:, 3:], loc[:, :3]), quat.multiply(lead[:, 3:], loc[:, 3:])])
    return lead, fol


def uneven_times(t_even, fs, rng, jitter=0.3):
    t = t_even + rng.uniform(-jitter, jitter, t_even.size) / fs
    t[0], t[-1] = t_even[0], t_even[-1]
    t = np.sort(t)
    keep = np.ones(t.size, bool)
    keep[150:155] = False  # a 60 ms gap (dropped samples)
    return t[keep]


def test_uneven_noisy_timestamps_give_nearly_the_same_model():
    T, fs = 4.0, 100
    t_even = np.linspace(0.0, T, int(T * fs) + 1)
    lead, fol = handover_demo(t_even)
    m_even, r_even = learn_ccdmp("discrete-discrete", (t_even, fol), leader=(t_even, lead), n_basis=30)
    t_un = uneven_times(t_even, fs, np.random.default_rng(7))
    lead_u, fol_u = handover_demo(t_un)
    m_un, r_un = learn_ccdmp("discrete-discrete", (t_un, fol_u), leader=(t_un, lead_u), n_basis=30)
    assert r_un["rmse_m"] < 2e-3
    grid = np.linspace(0.0, 1.2 * T, 481)
    a, la, _ = m_even.rollout(grid)
    b, lb, _ = m_un.rollout(grid)
    assert np.linalg.norm(a[:, :3] - b[:, :3], axis=1).max() < 1e-3
    assert np.linalg.norm(la[:, :3] - lb[:, :3], axis=1).max() < 1e-3
    assert abs(m_even.levels[0].duration - m_un.levels[0].duration) < 1e-9


def test_sub_millimetre_position_noise_does_not_throw_the_follower_off_after_the_demo():
    """
    0.2 mm of position noise (a good motion-capture system) changes the motion by a few mm at most.

    In particular not after the demonstration's end, where a noisy last forcing target would
    otherwise blow up the last kernel's weight.
    """
    T, fs = 4.0, 100
    t = np.linspace(0.0, T, int(T * fs) + 1)
    lead, fol = handover_demo(t)
    clean, _ = learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=30)
    noisy_fol = fol.copy()
    noisy_fol[:, :3] += np.random.default_rng(7).normal(0, 2e-4, (t.size, 3))
    noisy, report = learn_ccdmp("discrete-discrete", (t, noisy_fol), leader=(t, lead), n_basis=30)
    grid = np.linspace(0.0, 1.5 * T, 601)
    a, _, _ = clean.rollout(grid)
    b, _, _ = noisy.rollout(grid)
    dev = np.linalg.norm(a[:, :3] - b[:, :3], axis=1)
    after = grid >= T
    assert dev[after].max() < 5e-3, (
        f"0.2 mm demo noise moves the follower by {dev[after].max() * 1000:.0f} mm after the demo's end "
        f"(at t = {grid[after][dev[after].argmax()]:.2f} s)")
    assert dev.max() < 5e-3


# --- model files ------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def models():
    t, y, _, _ = wiping(500)
    wipe, wrep = learn_ccdmp("discrete-periodic", (t, as_poses(y)), n_basis=30)
    th = np.linspace(0, 4.0, 401)
    lead, fol = handover_demo(th)
    hand, hrep = learn_ccdmp("discrete-discrete", (th, fol), leader=(th, lead), n_basis=30)
    return {"wipe": (wipe, wrep), "hand": (hand, hrep)}


@pytest.mark.parametrize("name", ["wipe", "hand"])
def test_save_load_round_trip_gives_identical_rollouts(models, name, tmp_path):
    model, report = models[name]
    path = tmp_path / "m.yaml"
    save_model(model, str(path), fit=report)
    loaded = load_model(str(path))
    assert loaded.mode == model.mode
    g = np.linspace(0.0, 5.0, 501)
    a, la, _ = model.rollout(g)
    b, lb, _ = loaded.rollout(g)
    assert np.array_equal(a, b) and np.array_equal(la, lb)
    model.set_temporal_factor_ratio(2.0, 0.0)
    loaded.set_temporal_factor_ratio(2.0, 0.0)
    try:
        assert np.array_equal(model.rollout(g)[0], loaded.rollout(g)[0])
    finally:
        model.set_temporal_factor_ratio(1.0, 0.0)
    assert sorted(os.listdir(tmp_path)) == ["m.yaml"], "no temporary leftovers"


def test_loaded_model_carries_the_file_record(models, tmp_path):
    """load_model attaches the file's source, fit report and world frame as a typed ModelInfo."""
    import dataclasses

    from ccdmp_ros.io.model_file import ModelInfo

    model, report = models["hand"]
    path = tmp_path / "m.yaml"
    save_model(model, str(path), source={"follower": "demo.csv", "n_basis": 30}, fit=report, world_frame="map")
    info = load_model(str(path)).info
    assert isinstance(info, ModelInfo) and dataclasses.is_dataclass(info)
    assert info.path == str(path) and info.world_frame == "map"
    assert info.source == {"follower": "demo.csv", "n_basis": "30"}
    assert info.fit["rmse_m"] == pytest.approx(report["rmse_m"]) and info.fit["mode"] == "discrete-discrete"
    with pytest.raises(dataclasses.FrozenInstanceError):
        info.world_frame = "world"
    loaded = load_model(str(path))
    for loose in ("source", "fit", "world_frame"):  # no loose attributes beside the record
        assert not hasattr(loaded, loose), loose
    assert model.info is None, "a learned model has no file record"


def test_zero_reference_orientation_is_refused_with_the_field_named(models, tmp_path):
    path, doc = saved_doc(models, tmp_path)
    doc["levels"][0]["primitive"]["reference_orientation"] = [0.0, 0.0, 5e-7, 0.0]
    write_doc(path, doc)
    with pytest.raises(CCDMPError) as e:
        load_model(str(path))
    assert str(e.value) == (f"{path}.levels[0].primitive.reference_orientation has a zero quaternion "
                            "(norm 5e-07, below 1e-06)")


def saved_doc(models, tmp_path, name="hand"):
    path = tmp_path / "m.yaml"
    save_model(models[name][0], str(path))
    return path, yaml.safe_load(path.read_text())


def test_saved_file_is_yaml_with_format_and_version(models, tmp_path):
    path, doc = saved_doc(models, tmp_path, "wipe")
    assert doc["format"] == "ccdmp_ros/model" and doc["version"] == 1
    assert doc["mode"] == "discrete-periodic"
    assert "!!python" not in path.read_text()
    assert len(doc["levels"]) == 2 and doc["levels"][1]["amplitude_profile"]["gain"]


def write_doc(path, doc):
    path.write_text(yaml.safe_dump(doc, sort_keys=False))


def test_python_object_tag_is_refused_and_never_executed(models, tmp_path):
    path, _ = saved_doc(models, tmp_path)
    marker = tmp_path / "pwned"
    text = path.read_text().replace("format: ccdmp_ros/model",
                                    f"format: !!python/object/apply:os.system ['touch {marker}']")
    path.write_text(text)
    with pytest.raises(CCDMPError) as e:
        load_model(str(path))
    assert str(path) in str(e.value) and "line 1" in str(e.value)
    assert "\n" not in str(e.value)
    assert not marker.exists(), "a YAML tag must never run code"


def test_wrong_version_is_refused(models, tmp_path):
    path, doc = saved_doc(models, tmp_path)
    doc["version"] = 2
    write_doc(path, doc)
    with pytest.raises(CCDMPError, match="version"):
        load_model(str(path))


def test_missing_weights_are_refused(models, tmp_path):
    path, doc = saved_doc(models, tmp_path)
    del doc["levels"][1]["primitive"]["weights"]
    write_doc(path, doc)
    with pytest.raises(CCDMPError, match=r"levels\[1\]\.primitive\.weights"):
        load_model(str(path))


@pytest.mark.parametrize("field", ["weights", "start", "goal", "duration"])
def test_nan_is_refused_with_field_named(models, tmp_path, field):
    path, doc = saved_doc(models, tmp_path)
    prim = doc["levels"][0]["primitive"]
    if field == "weights":
        prim["weights"][3][2] = float("nan")
    elif field == "duration":
        prim["duration"] = float("nan")
    else:
        prim[field][1] = float("nan")
    write_doc(path, doc)
    assert ".nan" in path.read_text()
    with pytest.raises(CCDMPError, match=rf"levels\[0\]\.primitive\.{field}") as e:
        load_model(str(path))
    assert "\n" not in str(e.value)


def test_failed_learn_leaves_existing_model_untouched(tmp_path):
    out = tmp_path / "model.yaml"
    t, y, _, _ = wiping(500)
    learn_to_file("discrete-periodic", (t, as_poses(y)), output=str(out))
    before = out.read_bytes()
    mtime = out.stat().st_mtime_ns
    rng = np.random.default_rng(0)
    tn = np.linspace(0, 12, 1201)
    noise = as_poses(rng.normal(0, 0.01, (tn.size, 3)))
    with pytest.raises(CCDMPError, match="no dominant frequency"):
        learn_to_file("discrete-periodic", (tn, noise), output=str(out))
    assert out.read_bytes() == before and out.stat().st_mtime_ns == mtime
    assert sorted(os.listdir(tmp_path)) == ["model.yaml"], "no temporary leftovers"
    load_model(str(out))


@pytest.mark.parametrize("n, window, periodic", [(6000, 301, False), (6000, 1001, True), (20000, 4001, False)])
def test_long_smoothing_windows_match_scipys_filter(n, window, periodic):
    """Windows over DIRECT_WINDOW are convolved by FFT (n log n): the same derivatives as scipy's direct filter."""
    from scipy.signal import savgol_filter

    from ccdmp_ros.core.trajectory import derivatives, DIRECT_WINDOW

    assert window > DIRECT_WINDOW
    t = np.linspace(0.0, 10.0, n)
    y = np.column_stack([np.sin(t) + 0.8, 0.1 * np.cos(3 * t) + 1.2, 0.05 * t])
    y += np.random.default_rng(0).normal(0.0, 3e-4, y.shape)
    dy, ddy = derivatives(y, t[1], window, periodic=periodic)
    mode = "wrap" if periodic else "interp"
    for got, d in ((dy, 1), (ddy, 2)):
        ref = savgol_filter(y, window, 3, deriv=d, delta=t[1], axis=0, mode=mode)
        # savgol_coeffs' own rounding at these windows is ~1e-7 of the signal
        assert np.abs(got - ref).max() < 1e-6 * np.abs(ref).max()
