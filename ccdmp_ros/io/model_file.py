"""Model files: one versioned YAML schema for every CCDMP type.

Schema ``ccdmp_ros/model`` version 1::

    format: ccdmp_ros/model
    version: 1
    mode: discrete-periodic            # kinds of the levels, leader first
    units: {...}                       # documentation of the numbers below
    frames: {world: world, levels: [leader, follower]}
    source: {...}                      # where the demonstration came from (free-form strings)
    fit: {rmse_m: ..., frequency_hz: ...}
    levels:
      - name: leader
        observed: false                # true: at run time the leader is an observed agent
        primitive:                     # may be null for an observed leader without a primitive
          kind: discrete | periodic
          K: 156.25
          duration: 12.0               # discrete: tau (s); periodic: period (s)
          alpha: 4.605                 # discrete only
          scaling: rotation            # discrete only: of the position (uniform, rotation, ...)
          orientation_scaling: uniform # discrete only: of the orientation (default uniform)
          excursions: [m, rad]         # discrete only, optional: largest distance from the goal
          start: [6 numbers]           # position (m) and rotation vector (rad) rel. to reference
          goal: [6 numbers]            # discrete only
          anchor: [6 numbers]          # periodic only
          start_velocity: [6 numbers]  # periodic only
          reference_orientation: [qx, qy, qz, qw]
          weights: [[6 numbers] * n_basis]
        amplitude_profile: {progress: [...], gain: [...]}   # optional, periodic followers
        tempo_profile: {progress: [...], gain: [...]}       # optional, periodic followers

Saving writes a temporary file in the same folder and renames it over the target (atomic on
POSIX), so a reader never sees half a model and a failed save leaves the old file intact.
Loading uses ``yaml.safe_load`` (no object construction from tags, never imports code), then
checks every field; any problem is a :class:`CCDMPError` naming the field.
"""
import math
import os
import tempfile

import numpy as np
import yaml

from ccdmp_ros.core.canonical_clock import DEFAULT_ALPHA
from ccdmp_ros.core.ccdmp import CCDMP, AmplitudeProfile, Level, TempoProfile
from ccdmp_ros.core.discrete_dmp import SCALING_MODES, DiscreteDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.periodic_dmp import PeriodicDMP
from ccdmp_ros.core.pose_dmp import POSE_FLOORS, POSITION, PosePrimitive

FORMAT = "ccdmp_ros/model"
VERSION = 1
UNITS = {
    "time": "s",
    "position": "m",
    "orientation": "rotation vector (rad) of q * reference^-1; quaternions (x, y, z, w)",
    "frequency": "Hz",
}


def _floats(v):
    return [float(x) for x in np.asarray(v, dtype=float).ravel()]


def primitive_to_dict(pp):
    p = pp.primitive
    d = {"kind": p.kind, "K": float(p.K), "duration": float(p.duration),
         "reference_orientation": _floats(pp.reference)}
    if isinstance(p, DiscreteDMP):
        d.update(alpha=float(p.alpha), scaling=p.scaling_mode, orientation_scaling=p.other_scaling,
                 excursions=_floats(p.excursions()), start=_floats(p.demo_start),
                 goal=_floats(p.demo_goal))
    else:
        d.update(anchor=_floats(p.attractor), start=_floats(p.demo_start),
                 start_velocity=_floats(p.demo_start_velocity))
    d["weights"] = [_floats(row) for row in p.weights]
    return d


def model_to_dict(model, source=None, fit=None, world_frame="world"):
    """The YAML document (a dict of plain Python types) of a :class:`CCDMP`."""
    levels = []
    for lv in model.levels:
        entry = {"name": lv.name or "", "observed": bool(lv.observed),
                 "primitive": None if lv.primitive is None else primitive_to_dict(lv.primitive)}
        if lv.primitive is None:
            entry["duration"] = float(lv.duration)
        for key in ("amplitude_profile", "tempo_profile"):
            prof = getattr(lv, key)
            if prof is not None:
                entry[key] = {"progress": _floats(prof.progress), "gain": _floats(prof.gain)}
        levels.append(entry)
    return {
        "format": FORMAT, "version": VERSION, "mode": model.mode, "units": dict(UNITS),
        "frames": {"world": world_frame, "levels": [lv.name or f"level{i}" for i, lv in enumerate(model.levels)]},
        "source": {str(k): str(v) for k, v in (source or {}).items()},
        "fit": {str(k): (float(v) if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) else str(v))
                for k, v in (fit or {}).items()},
        "levels": levels,
    }


def save_model(model, path, source=None, fit=None, world_frame="world"):
    """Write ``model`` to ``path`` atomically (temporary file + rename)."""
    doc = model_to_dict(model, source, fit, world_frame)
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120)
    folder = os.path.dirname(os.path.abspath(path))
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".ccdmp-", suffix=".yaml.tmp", dir=folder)
    except OSError as e:
        raise CCDMPError(f"{path}: cannot write the model ({e.strerror})") from None
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except OSError as e:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise CCDMPError(f"{path}: cannot write the model ({e.strerror})") from None
    return path


# --- loading ------------------------------------------------------------------------------------

class _Field:
    """Reads one mapping with error messages that name the field's path."""

    def __init__(self, path, value):
        self.path = path
        if not isinstance(value, dict):
            raise CCDMPError(f"{path}: expected a mapping")
        self.value = value

    def get(self, key, required=True):
        if key not in self.value:
            if required:
                raise CCDMPError(f"{self.path}.{key}: missing")
            return None
        return self.value[key]

    def number(self, key, positive=True, default=None):
        v = self.get(key, required=default is None)
        if v is None:
            return default
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise CCDMPError(f"{self.path}.{key}: expected a finite number, got {v!r}")
        if positive and v <= 0:
            raise CCDMPError(f"{self.path}.{key}: must be positive, got {v!r}")
        return float(v)

    def vector(self, key, n):
        v = self.get(key)
        if not isinstance(v, list) or len(v) != n or not all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v):
            raise CCDMPError(f"{self.path}.{key}: expected a list of {n} finite numbers")
        return np.array(v, dtype=float)

    def matrix(self, key, cols):
        v = self.get(key)
        if not isinstance(v, list) or len(v) < 1:
            raise CCDMPError(f"{self.path}.{key}: expected a non-empty list of rows")
        for i, row in enumerate(v):
            if not isinstance(row, list) or len(row) != cols or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in row):
                raise CCDMPError(f"{self.path}.{key}[{i}]: expected {cols} finite numbers")
        return np.array(v, dtype=float)


def primitive_from_dict(path, d):
    f = _Field(path, d)
    kind = f.get("kind")
    ref = f.vector("reference_orientation", 4)
    if np.linalg.norm(ref) < 1e-9:
        raise CCDMPError(f"{path}.reference_orientation: zero quaternion")
    W = f.matrix("weights", 6)
    K = f.number("K")
    duration = f.number("duration")
    if kind == "discrete":
        scalings = {}
        for key, default in (("scaling", "rotation"), ("orientation_scaling", "uniform")):
            scalings[key] = f.get(key, required=False) or default
            if scalings[key] not in SCALING_MODES:
                raise CCDMPError(f"{path}.{key}: expected one of {', '.join(SCALING_MODES)}, got {scalings[key]!r}")
        excursions = f.vector("excursions", 2) if f.get("excursions", required=False) is not None else None
        prim = DiscreteDMP(W, f.vector("start", 6), f.vector("goal", 6), duration, K=K,
                           alpha=f.number("alpha", default=DEFAULT_ALPHA), scaling=scalings["scaling"],
                           scaled_rows=POSITION, other_scaling=scalings["orientation_scaling"],
                           floors=POSE_FLOORS, excursions=excursions)
    elif kind == "periodic":
        prim = PeriodicDMP(W, f.vector("anchor", 6), duration, f.vector("start", 6),
                           f.vector("start_velocity", 6), K=K, amplitude_rows=POSITION)
    else:
        raise CCDMPError(f"{path}.kind: expected 'discrete' or 'periodic', got {kind!r}")
    return PosePrimitive(prim, ref)


def _profile(level_field, key, cls):
    """An optional ``{progress: [...], gain: [...]}`` profile of a level, or None."""
    prof = level_field.get(key, required=False)
    if prof is None:
        return None
    pf = _Field(f"{level_field.path}.{key}", prof)
    prog, gain = pf.get("progress"), pf.get("gain")
    if not isinstance(prog, list) or not isinstance(gain, list):
        raise CCDMPError(f"{pf.path}: progress and gain must be lists")
    return cls(prog, gain)


def model_from_dict(doc, where="model"):
    """Build a :class:`CCDMP` from a YAML document, validating every field."""
    top = _Field(where, doc)
    if top.get("format") != FORMAT:
        raise CCDMPError(f"{where}: not a ccdmp_ros model (format is {top.get('format')!r}, expected {FORMAT!r})")
    version = top.get("version")
    if version != VERSION:
        raise CCDMPError(f"{where}: model version {version!r} is not supported (this ccdmp_ros reads version {VERSION})")
    raw_levels = top.get("levels")
    if not isinstance(raw_levels, list) or len(raw_levels) < 2:
        raise CCDMPError(f"{where}.levels: expected a list of at least 2 levels")
    levels = []
    for i, entry in enumerate(raw_levels):
        lf = _Field(f"{where}.levels[{i}]", entry)
        observed = lf.get("observed", required=False) or False
        if not isinstance(observed, bool):
            raise CCDMPError(f"{lf.path}.observed: expected true or false")
        pd = lf.get("primitive", required=False)
        prim = None if pd is None else primitive_from_dict(f"{lf.path}.primitive", pd)
        duration = lf.number("duration") if prim is None else None
        profiles = {key: _profile(lf, key, cls) for key, cls in
                    (("amplitude_profile", AmplitudeProfile), ("tempo_profile", TempoProfile))}
        name = lf.get("name", required=False)
        levels.append(Level(prim, observed=observed, demo_duration=duration, name=str(name) if name else None,
                            **profiles))
    model = CCDMP(levels)
    mode = top.get("mode")
    if mode != model.mode:
        raise CCDMPError(f"{where}.mode: says {mode!r} but the levels are {model.mode!r}")
    model.source = doc.get("source") or {}
    model.fit = doc.get("fit") or {}
    frames = doc.get("frames") or {}
    model.world_frame = frames.get("world", "world") if isinstance(frames, dict) else "world"
    return model


def load_model(path):
    """Read and validate a model file; every problem is a one-line :class:`CCDMPError`."""
    try:
        with open(path) as f:
            text = f.read()
    except OSError as e:
        raise CCDMPError(f"{path}: cannot read the model ({e.strerror})") from None
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise CCDMPError(f"{path}: not valid YAML{where}") from None
    try:
        return model_from_dict(doc, where=str(path))
    except CCDMPError:
        raise
    except (TypeError, ValueError) as e:
        raise CCDMPError(f"{path}: invalid model ({str(e).splitlines()[0]})") from None
