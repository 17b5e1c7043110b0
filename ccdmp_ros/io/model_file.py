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
Model files: one versioned YAML schema for every CCDMP type.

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

Loading attaches the rest of the file to the model as a :class:`ModelInfo` (``model.info``).

Saving writes a temporary file in the same folder and renames it over the target (atomic on
POSIX), so a reader never sees half a model and a failed save leaves the old file intact; the
file gets the user's mode (``0o666 & ~umask``), and a folder that does not exist is refused.
Loading uses PyYAML's safe loader (on libyaml's parser where it is built in: a 7 kB model in 4 ms
instead of 24 ms; no object construction from tags, never imports code), then checks every field;
any problem is a :class:`CCDMPError` naming the field.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
import os

import numpy as np
from numpy.typing import ArrayLike
import yaml

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.canonical_clock import DEFAULT_ALPHA
from ccdmp_ros.core.ccdmp import AmplitudeProfile, CCDMP, Level, TempoProfile
from ccdmp_ros.core.discrete_dmp import DiscreteDMP, SCALING_MODES
from ccdmp_ros.core.errors import CCDMPError, first_line
from ccdmp_ros.core.periodic_dmp import PeriodicDMP
from ccdmp_ros.core.pose_dmp import POSE_FLOORS, PosePrimitive, POSITION
from ccdmp_ros.io.files import atomic_write

__all__ = ["FORMAT", "VERSION", "UNITS", "ModelInfo", "save_model", "load_model", "model_to_dict", "model_from_dict",
           "primitive_to_dict", "primitive_from_dict", "level_to_dict", "level_from_dict", "model_info"]

FORMAT = "ccdmp_ros/model"
VERSION = 1
UNITS = {
    "time": "s",
    "position": "m",
    "orientation": "rotation vector (rad) of q * reference^-1; quaternions (x, y, z, w)",
    "frequency": "Hz",
}


@dataclass(frozen=True)
class ModelInfo:
    """
    What a model file holds besides the model, attached to a loaded one as ``model.info``.

    Attributes
    ----------
    path : str or None
        The file it was loaded from (None for a document that came from elsewhere).
    source : dict of str to str
        Where the demonstration came from (the ``source`` mapping, free-form strings).
    fit : dict of str to float or str
        The learn report measured at fit time (``rmse_m``, ``frequency_hz``, ...).
    world_frame : str
        The frame of the leader's and the follower's global poses (``frames.world``).

    """

    path: str | None = None
    source: dict = field(default_factory=dict)
    fit: dict = field(default_factory=dict)
    world_frame: str = "world"


# --- saving -------------------------------------------------------------------------------------

def _floats(v: ArrayLike) -> list[float]:
    return [float(x) for x in np.asarray(v, dtype=float).ravel()]


def _plain(v: object) -> float | str:
    """Return a fit value as YAML keeps it: a number as a float, anything else as its text."""
    return float(v) if isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool) else str(v)


def primitive_to_dict(pp: PosePrimitive) -> dict:
    """Return the ``primitive`` mapping of a pose primitive (module docstring)."""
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


def level_to_dict(lv: Level) -> dict:
    """
    Return one entry of ``levels`` for level ``lv``.

    Name, observed, primitive (or the duration of an observed leader without one) and the optional profiles.
    """
    entry = {"name": lv.name or "", "observed": bool(lv.observed),
             "primitive": None if lv.primitive is None else primitive_to_dict(lv.primitive)}
    if lv.primitive is None:
        entry["duration"] = float(lv.duration)
    for key in ("amplitude_profile", "tempo_profile"):
        prof = getattr(lv, key)
        if prof is not None:
            entry[key] = {"progress": _floats(prof.progress), "gain": _floats(prof.gain)}
    return entry


def model_to_dict(model: CCDMP, source: dict | None = None, fit: dict | None = None,
                  world_frame: str = "world") -> dict:
    """Return the YAML document (a dict of plain Python types) of a :class:`CCDMP`."""
    return {
        "format": FORMAT, "version": VERSION, "mode": model.mode, "units": dict(UNITS),
        "frames": {"world": world_frame, "levels": [lv.name or f"level{i}" for i, lv in enumerate(model.levels)]},
        "source": {str(k): str(v) for k, v in (source or {}).items()},
        "fit": {str(k): _plain(v) for k, v in (fit or {}).items()},
        "levels": [level_to_dict(lv) for lv in model.levels],
    }


def save_model(model: CCDMP, path: str | os.PathLike, source: dict | None = None, fit: dict | None = None,
               world_frame: str = "world") -> str | os.PathLike:
    """
    Write ``model`` to ``path`` atomically (temporary file + rename), with the user's file mode.

    The folder of ``path`` must exist: a missing one is refused (:func:`ccdmp_ros.io.files.atomic_write`),
    not created.
    """
    doc = model_to_dict(model, source, fit, world_frame)
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120)
    return atomic_write(path, lambda f: f.write(text), what="model", sync=True)


# --- loading ------------------------------------------------------------------------------------

def _finite_numbers(v: object) -> bool:
    return all(isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v)


class _Field:
    """Reads one mapping with error messages that name the field's path."""

    def __init__(self, path: str, value: object) -> None:
        self.path = path
        if not isinstance(value, dict):
            raise CCDMPError(f"{path}: expected a mapping")
        self.value = value

    def get(self, key: str, required: bool = True) -> object:
        if key not in self.value:
            if required:
                raise CCDMPError(f"{self.path}.{key}: missing")
            return None
        return self.value[key]

    def number(self, key: str, positive: bool = True, default: float | None = None) -> float:
        v = self.get(key, required=default is None)
        if v is None:
            return default
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise CCDMPError(f"{self.path}.{key}: expected a finite number, got {v!r}")
        if positive and v <= 0:
            raise CCDMPError(f"{self.path}.{key}: must be positive, got {v!r}")
        return float(v)

    def vector(self, key: str, n: int) -> np.ndarray:
        v = self.get(key)
        if not isinstance(v, list) or len(v) != n or not _finite_numbers(v):
            raise CCDMPError(f"{self.path}.{key}: expected a list of {n} finite numbers")
        return np.array(v, dtype=float)

    def matrix(self, key: str, cols: int) -> np.ndarray:
        v = self.get(key)
        if not isinstance(v, list) or len(v) < 1:
            raise CCDMPError(f"{self.path}.{key}: expected a non-empty list of rows")
        for i, row in enumerate(v):
            if not isinstance(row, list) or len(row) != cols or not _finite_numbers(row):
                raise CCDMPError(f"{self.path}.{key}[{i}]: expected {cols} finite numbers")
        return np.array(v, dtype=float)


def _discrete_from(f: _Field, W: np.ndarray, K: float, duration: float) -> DiscreteDMP:
    scalings = {}
    for key, default in (("scaling", "rotation"), ("orientation_scaling", "uniform")):
        scalings[key] = f.get(key, required=False) or default
        if scalings[key] not in SCALING_MODES:
            raise CCDMPError(f"{f.path}.{key}: expected one of {', '.join(SCALING_MODES)}, got {scalings[key]!r}")
    excursions = f.vector("excursions", 2) if f.get("excursions", required=False) is not None else None
    return DiscreteDMP(W, f.vector("start", 6), f.vector("goal", 6), duration, K=K,
                       alpha=f.number("alpha", default=DEFAULT_ALPHA), scaling=scalings["scaling"],
                       scaled_rows=POSITION, other_scaling=scalings["orientation_scaling"],
                       floors=POSE_FLOORS, excursions=excursions)


def primitive_from_dict(path: str, d: object) -> PosePrimitive:
    """Return a pose primitive from its ``primitive`` mapping, every field checked (``path`` names it)."""
    f = _Field(path, d)
    kind = f.get("kind")
    ref = quat.normalize(f.vector("reference_orientation", 4), f"{path}.reference_orientation")
    W = f.matrix("weights", 6)
    K = f.number("K")
    duration = f.number("duration")
    if kind == "discrete":
        prim = _discrete_from(f, W, K, duration)
    elif kind == "periodic":
        prim = PeriodicDMP(W, f.vector("anchor", 6), duration, f.vector("start", 6),
                           f.vector("start_velocity", 6), K=K, amplitude_rows=POSITION)
    else:
        raise CCDMPError(f"{path}.kind: expected 'discrete' or 'periodic', got {kind!r}")
    return PosePrimitive(prim, ref)


def _profile(level_field: _Field, key: str, cls: type) -> AmplitudeProfile | TempoProfile | None:
    """Return an optional ``{progress: [...], gain: [...]}`` profile of a level, or None."""
    prof = level_field.get(key, required=False)
    if prof is None:
        return None
    pf = _Field(f"{level_field.path}.{key}", prof)
    prog, gain = pf.get("progress"), pf.get("gain")
    if not isinstance(prog, list) or not isinstance(gain, list):
        raise CCDMPError(f"{pf.path}: progress and gain must be lists")
    return cls(prog, gain)


def level_from_dict(path: str, entry: object) -> Level:
    """One level from its entry of ``levels``, every field checked (``path`` names it)."""
    lf = _Field(path, entry)
    observed = lf.get("observed", required=False) or False
    if not isinstance(observed, bool):
        raise CCDMPError(f"{path}.observed: expected true or false")
    pd = lf.get("primitive", required=False)
    prim = None if pd is None else primitive_from_dict(f"{path}.primitive", pd)
    duration = lf.number("duration") if prim is None else None
    name = lf.get("name", required=False)
    return Level(prim, observed=observed, demo_duration=duration, name=str(name) if name else None,
                 amplitude_profile=_profile(lf, "amplitude_profile", AmplitudeProfile),
                 tempo_profile=_profile(lf, "tempo_profile", TempoProfile))


def _check_format(top: _Field) -> None:
    if top.get("format") != FORMAT:
        raise CCDMPError(f"{top.path}: not a ccdmp_ros model (format is {top.get('format')!r}, expected {FORMAT!r})")
    version = top.get("version")
    if version != VERSION:
        raise CCDMPError(f"{top.path}: model version {version!r} is not supported "
                         f"(this ccdmp_ros reads version {VERSION})")


def model_info(doc: dict, path: str | None = None) -> ModelInfo:
    """Return the :class:`ModelInfo` of a model document (missing or malformed parts: their defaults)."""
    frames = doc.get("frames") or {}
    return ModelInfo(path=path, source=doc.get("source") or {}, fit=doc.get("fit") or {},
                     world_frame=frames.get("world", "world") if isinstance(frames, dict) else "world")


def model_from_dict(doc: object, where: str = "model", path: str | None = None) -> CCDMP:
    """
    Build a :class:`CCDMP` from a YAML document, validating every field.

    ``where`` names the document in messages, ``path`` is the file recorded in ``model.info``.
    """
    top = _Field(where, doc)
    _check_format(top)
    raw_levels = top.get("levels")
    if not isinstance(raw_levels, list) or len(raw_levels) < 2:
        raise CCDMPError(f"{where}.levels: expected a list of at least 2 levels")
    model = CCDMP([level_from_dict(f"{where}.levels[{i}]", entry) for i, entry in enumerate(raw_levels)])
    mode = top.get("mode")
    if mode != model.mode:
        raise CCDMPError(f"{where}.mode: says {mode!r} but the levels are {model.mode!r}")
    model.info = model_info(doc, path)
    return model


#: ``yaml.CSafeLoader`` where PyYAML has libyaml, else ``yaml.SafeLoader`` (constructs plain data only).
_SAFE_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def load_model(path: str | os.PathLike) -> CCDMP:
    """
    Read and validate a model file; every problem is a one-line :class:`CCDMPError`.

    The model's ``info`` is the file's :class:`ModelInfo`.
    """
    try:
        with open(path) as f:
            text = f.read()
    except OSError as exc:
        raise CCDMPError(f"{path}: cannot read the model ({exc.strerror})") from exc
    try:
        # the safe loader on libyaml's parser where it is built in: the same objects, ten times faster
        doc = yaml.load(text, Loader=_SAFE_LOADER)  # noqa: S506 - a safe loader: no tags run code
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        raise CCDMPError(f"{path}: not valid YAML{where}") from exc
    try:
        return model_from_dict(doc, where=str(path), path=str(path))
    except CCDMPError:
        raise
    except (TypeError, ValueError) as exc:
        raise CCDMPError(f"{path}: invalid model ({first_line(exc)})") from exc
