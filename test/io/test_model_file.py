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

"""Model files that would hang, stall or break a run: YAML bombs, sizes, bools, absurd numbers; a fuzz."""
import copy
import math
import os
import resource
import subprocess
import sys
import time

from hypothesis import given, HealthCheck, settings, strategies as st
import numpy as np
import pytest
import yaml

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.io import model_file
from ccdmp_ros.io.model_file import load_model, model_to_dict
from ccdmp_ros.io.model_yaml import MAX_FILE_BYTES, read_document_isolated
from helpers.data import bomb_text, handover_demo
from helpers.nodes import REPO


@pytest.fixture(scope="module")
def docs():
    """Return the YAML documents of a discrete-discrete and a discrete-periodic model (learned once)."""
    t, leader, follower = handover_demo()
    hand, _ = learn_ccdmp("discrete-discrete", (t, follower), leader=(t, leader), n_basis=15)
    tw = np.linspace(0.0, 6.0, 601)
    pattern = np.column_stack([0.03 * np.sin(2 * np.pi * 1.5 * tw), 0.02 * np.cos(2 * np.pi * 1.5 * tw), 0 * tw])
    path = np.outer(tw / 6.0, [0.3, 0.1, 0.0]) + [0.4, 0.0, 0.9]
    wipe, _ = learn_ccdmp("discrete-periodic", (tw, np.hstack([path + pattern, np.tile([0, 0, 0, 1.0], (601, 1))])),
                          n_basis=15)
    return {"hand": model_to_dict(hand), "wipe": model_to_dict(wipe)}


def write(tmp_path, doc, name="m.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


def refusal(path):
    with pytest.raises(CCDMPError) as e:
        load_model(str(path))
    message = str(e.value)
    assert "\n" not in message and len(message) < 300, message
    return message


# --- YAML tricks and sizes ----------------------------------------------------------------------

@pytest.mark.parametrize("target", ["levels", "version", "format"])
def test_a_yaml_bomb_is_refused_at_once_with_bounded_memory(tmp_path, target):
    path = tmp_path / "bomb.yaml"
    path.write_text(bomb_text(target))
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.monotonic()
    message = refusal(path)
    assert time.monotonic() - t0 < 1.0
    assert "aliases" in message and str(path) in message, message
    grown_mb = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
    assert grown_mb < 50, f"the refusal took {grown_mb:.0f} MB"


def test_a_file_over_the_size_limit_is_refused_before_reading(tmp_path):
    path = tmp_path / "huge.yaml"
    with open(path, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)  # NUL bytes: read, they would be "not valid YAML"
    message = refusal(path)
    assert f"{MAX_FILE_BYTES + 1} bytes" in message and "larger than a model file may be" in message, message


@pytest.mark.parametrize("content, words", [
    (b"\xff\xfe\x00\x01binary", "not UTF-8"),
    (b"K: " + b"9" * 5000 + b"\n", "not a valid model document"),
    (b"a: &x [1, *x]\n", "aliases"),
    (b"[" * 5000, "not valid YAML"),
])
def test_yaml_tricks_give_one_line(tmp_path, content, words):
    path = tmp_path / "trick.yaml"
    path.write_bytes(content)
    assert words in refusal(path)


def test_the_isolated_reader_gives_the_same_document_and_refusals(docs, tmp_path):
    path = write(tmp_path, docs["hand"])
    assert read_document_isolated(path) == yaml.safe_load(path.read_text())
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(bomb_text())
    with pytest.raises(CCDMPError, match="aliases"):
        read_document_isolated(bomb)


def test_cli_rollout_refuses_a_bomb_with_exit_2_and_one_line(tmp_path):
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(bomb_text())
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "rollout", str(bomb), "-o", str(tmp_path / "out.csv")],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "aliases" in lines[0], r.stderr
    assert time.monotonic() - t0 < 20
    assert not (tmp_path / "out.csv").exists()


# --- numbers where numbers are expected, and plausible ones ---------------------------------------

def _prim(doc, level=1):
    return doc["levels"][level]["primitive"]


CASES = [
    ("version true", lambda d: d.update(version=True), "version: expected an integer"),
    ("version 1.0", lambda d: d.update(version=1.0), "version: expected an integer"),
    ("newer version", lambda d: d.update(version=7), "version 7 is newer than this ccdmp_ros reads"),
    ("K tiny", lambda d: _prim(d).update(K=1e-300), "levels[1].primitive.K: 1e-300 is outside"),
    ("K bool", lambda d: _prim(d).update(K=True), "levels[1].primitive.K: expected a finite number"),
    ("weights huge", lambda d: _prim(d)["weights"][2].__setitem__(1, 1e300), "levels[1].primitive.weights[2]"),
    ("weights bool", lambda d: _prim(d)["weights"][2].__setitem__(1, False), "levels[1].primitive.weights[2]"),
    ("too many basis", lambda d: _prim(d).update(weights=[list(r) for r in _prim(d)["weights"] * 400]),
     "levels[1].primitive.weights: expected a list of 1 to 5000 rows"),
    ("goal huge", lambda d: _prim(d)["goal"].__setitem__(0, 1e300), "levels[1].primitive.goal[0]"),
    ("start rotation", lambda d: _prim(d)["start"].__setitem__(4, 1e6), "levels[1].primitive.start[4]"),
    ("duration tiny", lambda d: _prim(d).update(duration=1e-300), "levels[1].primitive.duration"),
    ("duration huge", lambda d: _prim(d, 0).update(duration=1e300), "levels[0].primitive.duration"),
    ("alpha huge", lambda d: _prim(d).update(alpha=1e6), "levels[1].primitive.alpha"),
    ("excursion", lambda d: _prim(d).update(excursions=[1e9, 0.1]), "levels[1].primitive.excursions[0]"),
    ("quaternion", lambda d: _prim(d).update(reference_orientation=[0, 0, 0, 1.5]),
     "levels[1].primitive.reference_orientation: not a unit quaternion"),
    ("observed 1", lambda d: d["levels"][0].update(observed=1), "levels[0].observed: expected true or false"),
    ("scaling false", lambda d: _prim(d).update(scaling=False), "levels[1].primitive.scaling"),
    ("name number", lambda d: d["levels"][1].update(name=3), "levels[1].name: expected a string"),
    ("too many levels", lambda d: d.update(levels=[copy.deepcopy(lv) for lv in d["levels"] * 5]),
     "levels: expected a list of 2 to 8"),
    ("world frame", lambda d: d.update(frames={"world": ["x"]}), "frames.world"),
]
PERIODIC_CASES = [
    ("anchor", lambda d: _prim(d)["anchor"].__setitem__(1, -1e300), "levels[1].primitive.anchor[1]"),
    ("start far from anchor", lambda d: _prim(d)["start"].__setitem__(0, _prim(d)["anchor"][0] + 500.0),
     "levels[1].primitive.start: 500"),
    ("start velocity", lambda d: _prim(d)["start_velocity"].__setitem__(0, 1e12),
     "levels[1].primitive.start_velocity"),
    ("amplitude gain", lambda d: d["levels"][1]["amplitude_profile"]["gain"].__setitem__(0, 1e300),
     "levels[1].amplitude_profile.gain"),
    ("tempo gain bool", lambda d: d["levels"][1]["tempo_profile"]["gain"].__setitem__(0, True),
     "levels[1].tempo_profile.gain"),
    ("progress", lambda d: d["levels"][1]["tempo_profile"]["progress"].__setitem__(-1, 1e9),
     "levels[1].tempo_profile.progress"),
]


@pytest.mark.parametrize("name, edit, words", [(c[0], c[1], c[2]) for c in CASES], ids=[c[0] for c in CASES])
def test_an_implausible_value_is_refused_naming_the_field(docs, tmp_path, name, edit, words):
    doc = copy.deepcopy(docs["hand"])
    edit(doc)
    assert words in refusal(write(tmp_path, doc)), name


@pytest.mark.parametrize("name, edit, words", [(c[0], c[1], c[2]) for c in PERIODIC_CASES],
                         ids=[c[0] for c in PERIODIC_CASES])
def test_an_implausible_periodic_value_is_refused_naming_the_field(docs, tmp_path, name, edit, words):
    doc = copy.deepcopy(docs["wipe"])
    edit(doc)
    assert words in refusal(write(tmp_path, doc)), name


def test_the_learned_models_are_within_the_bounds(docs, tmp_path):
    for key, doc in docs.items():
        model = load_model(str(write(tmp_path, doc, f"{key}.yaml")))
        assert model.mode == doc["mode"]


# --- fuzz: a mutated model loads into a finite rollout, or is refused in one line -----------------

def _paths(doc, prefix=()):
    """Every (path, value) of a document, containers included."""
    yield prefix, doc
    if isinstance(doc, dict):
        for k, v in doc.items():
            yield from _paths(v, prefix + (k,))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            yield from _paths(v, prefix + (i,))


ODD_VALUES = st.sampled_from([True, False, None, 0, -1, 1, 2, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf,
                              10 ** 400, "", "x", [], {}, [1.0] * 7, [[0.0] * 6] * 3, 2 ** 63, 0.5, 1e5, 100.0])


@st.composite
def mutations(draw):
    """Draw a list of (kind, index, value, size) edits: set a value, drop a key, or cut or grow a list."""
    n = draw(st.integers(1, 3))
    return [(draw(st.sampled_from(["set", "drop", "resize"])), draw(st.integers(0, 10 ** 6)), draw(ODD_VALUES),
             draw(st.integers(0, 9))) for _ in range(n)]


def _mutate(doc, edits):
    for kind, index, value, size in edits:
        paths = list(_paths(doc))[1:]
        path, current = paths[index % len(paths)]
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        if kind == "drop" and isinstance(parent, dict):
            del parent[key]
        elif kind == "resize" and isinstance(current, list):
            parent[key] = [copy.deepcopy(x) for x in (current * (1 + size))[:size]]  # no shared rows: no aliases
        else:
            parent[key] = copy.deepcopy(value)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(which=st.sampled_from(["hand", "wipe"]), edits=mutations())
def test_fuzz_a_mutated_model_loads_into_a_finite_rollout_or_is_refused_in_one_line(docs, tmp_path, which, edits):
    doc = copy.deepcopy(docs[which])
    _mutate(doc, edits)
    path = tmp_path / "fuzz.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    try:
        model = load_model(str(path))
    except CCDMPError as exc:
        assert "\n" not in str(exc) and str(exc), repr(exc)
        return
    t = np.linspace(0.0, 2.0, 201)
    leader = np.tile([0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0], (t.size, 1)) if model.leader_is_observed else None
    follower, lead, _ = model.rollout(t, leader_poses=leader)
    assert np.all(np.isfinite(follower)) and np.all(np.isfinite(lead)), edits
    assert np.all(np.abs(follower[:, :3]) < 1e5), edits


def test_the_limits_are_documented():
    """Every bound in the module docstring (the format's description) and the README."""
    text = model_file.__doc__
    for name in ("MAX_LEVELS", "MAX_BASIS", "K_RANGE", "DURATION_RANGE_S", "ALPHA_RANGE", "MAX_REACH",
                 "MAX_COORDINATE_M", "MAX_ROTATION_RAD"):
        assert name in text, name
    readme = open(os.path.join(REPO, "README.md"), encoding="utf-8").read()
    assert "4 MiB" in readme and "aliases" in readme


# --- the reach of a discrete forcing term, and saving only what loads -------------------------------

def test_last_weights_of_a_hundred_K_that_push_a_metre_load(docs, tmp_path):
    """
    The forcing term multiplies the weights by the phase u, 0.01 at the end: its reach is what is bounded, not |w| / K.

    Real handover clips learn last weights of 2e4 with K = 156.25 (|w| / K = 128, refused by a raw bound) that
    push the primitive at most 4-6 m.
    """
    doc = copy.deepcopy(docs["hand"])
    _prim(doc)["weights"][-1][:3] = [3e4, -3e4, 2e4]
    model = load_model(str(write(tmp_path, doc)))
    reach, _ = model.levels[1].primitive.primitive.forcing_reach()
    assert 3e4 / 156.25 > model_file.MAX_REACH > reach.max() > 1.0


def test_a_forcing_term_that_reaches_too_far_is_refused_naming_the_field_and_the_reach(docs, tmp_path):
    doc = copy.deepcopy(docs["hand"])
    _prim(doc)["weights"][0][1] = 5e4  # u = 1 at the first kernel: 5e4 / K = 320 m
    message = refusal(write(tmp_path, doc))
    assert "levels[1].primitive.weights: the forcing term reaches" in message, message
    assert " m from the goal" in message and "y position" in message and "plausible: 100" in message, message
    doc = copy.deepcopy(docs["hand"])
    _prim(doc)["weights"][3][4] = -1e13  # absurd: refused row by row before anything is built
    assert "levels[1].primitive.weights[3]: a weight of -1e+13 is beyond any plausible" in refusal(write(tmp_path, doc))


def _spoiled(model, level, row=0, factor=1e5):
    """Return the model with one weight row of ``level`` multiplied by ``factor`` (its forcing term then reaches km)."""
    p = model.levels[level].primitive.primitive
    p.weights[row] *= factor
    p._rebuild_table()
    return model


def test_save_model_refuses_what_the_loader_would_refuse_and_writes_nothing(docs, tmp_path):
    model = _spoiled(model_file.model_from_dict(copy.deepcopy(docs["hand"])), 1)
    path = tmp_path / "spoiled.yaml"
    with pytest.raises(CCDMPError) as e:
        model_file.save_model(model, str(path))
    assert "model not saved" in str(e.value) and "levels[1].primitive.weights" in str(e.value), str(e.value)
    assert not path.exists() and not list(tmp_path.iterdir())


def test_an_observed_leaders_implausible_primitive_is_dropped_with_a_note_not_the_model(tmp_path):
    """The follower runs with the observed leader; its leader primitive (offline use, the partner clock) is dropped."""
    t, leader, follower = handover_demo()
    model, report = learn_ccdmp("discrete-discrete", (t, follower), leader=(t, leader), n_basis=15)
    y_before, _, _ = model.rollout(t, leader_poses=leader)
    kept = model_file.runnable_model(model, report)
    assert kept.levels[0].primitive is not None and "leader_primitive" not in report
    dropped = model_file.runnable_model(_spoiled(model, 0), report)
    assert dropped.levels[0].primitive is None and dropped.levels[0].observed
    assert dropped.levels[0].duration == pytest.approx(model.levels[0].duration)
    note = report["leader_primitive"]
    assert note.startswith("dropped: model.levels[0].primitive.weights: the forcing term reaches"), note
    path = tmp_path / "m.yaml"
    model_file.save_model(dropped, str(path), fit=report)
    loaded = load_model(str(path))
    assert loaded.info.fit["leader_primitive"] == note
    y_after, _, _ = loaded.rollout(t, leader_poses=leader)
    np.testing.assert_allclose(y_after, y_before, atol=1e-9)


def test_a_follower_that_would_not_load_is_refused_saying_what_to_change(tmp_path):
    t, leader, follower = handover_demo()
    model, report = learn_ccdmp("discrete-discrete", (t, follower), leader=(t, leader), n_basis=15)
    with pytest.raises(CCDMPError) as e:
        model_file.runnable_model(_spoiled(model, 1, row=14), report)
    message = str(e.value)
    assert "\n" not in message and "not saved" in message and "levels[1].primitive.weights" in message, message
    assert "--basis, now 15" in message and "--smoothing" in message and "s into the clip" in message, message
