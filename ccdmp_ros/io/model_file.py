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
    leader_frame:                      # optional: how the follower hangs on the leader
      attachment: pose                 # pose (default, Eq. 5) | heading | position
      orientation_cutoff_hz: null      # low-pass of the leader's orientation (Hz), null: none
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
        position_only: true            # optional: learned from positions only (the orientation is held)
        amplitude_profile: {progress: [...], gain: [...]}   # optional, periodic followers
        tempo_profile: {progress: [...], gain: [...]}       # optional, periodic followers

Loading attaches the rest of the file to the model as a :class:`ModelInfo` (``model.info``).

What a model may hold, checked at load (each refusal is one line naming the field):

==============================================  ==================================================
field                                           plausible
==============================================  ==================================================
the file                                        at most 4 MiB (checked before reading), UTF-8,
                                                no YAML aliases (:mod:`ccdmp_ros.io.model_yaml`)
``version``                                     the integer 1 (a bool is not a number); a newer
                                                version: "newer than this ccdmp_ros reads"
``levels``                                      2 to :data:`MAX_LEVELS` (8)
``K``                                           :data:`K_RANGE`: 1 to 1e5 (learned: 156.25)
``duration`` (tau, period, observed leader)     :data:`DURATION_RANGE_S`: 0.01 s to 1 day
``alpha``                                       :data:`ALPHA_RANGE`: 0.1 to 20 (default ln 100)
``weights``                                     1 to :data:`MAX_BASIS` (5000) rows of 6 numbers;
                                                discrete: each ``|w|`` at most :data:`MAX_WEIGHT`
                                                (1e12, checked first: absurd), then the forcing
                                                term's reach ``max_s |f(u(s))| / K`` at most
                                                :data:`MAX_REACH` (100 m or rad), ``f`` of Eq. 2
                                                (with the phase ``u``) over the forcing table
                                                from ``u = 1`` to past the end (learned from
                                                real handovers: at most 11 with 30 kernels, 15
                                                with 60, with last weights up to 540 K);
                                                periodic (``f`` a
                                                convex combination of the weights): each
                                                ``|w| / K`` at most :data:`MAX_REACH`
``start``, ``goal``, ``anchor``                 positions within :data:`MAX_COORDINATE_M` (1e4 m),
                                                rotation vectors within :data:`MAX_ROTATION_RAD`
                                                (100 rad) per component
periodic ``start``, ``start_velocity``          ``|start - anchor|`` and ``|start_velocity| *
                                                period / 2 pi`` within :data:`MAX_REACH`
``excursions``                                  2 numbers in [0, :data:`MAX_REACH`]
``reference_orientation``                       a unit quaternion within 1e-3
profiles ``progress`` / ``gain``                1 to 10000 points, progress in [0, 1] strictly
                                                increasing, gains in [1e-3, 1e3]
``observed``, ``name``, ``scaling``, ``frames``  a bool, a string, one of the scaling modes, a
                                                mapping with a frame name (``world``)
``leader_frame``                                ``attachment`` one of pose, heading, position;
                                                ``orientation_cutoff_hz`` null or in (0, 1000] Hz
==============================================  ==================================================

Every number must be an int or a float (not a bool), finite. Kernel widths and centres, and
frequencies, are not in the file: they follow from ``n_basis`` (the rows of ``weights``) and the
duration. A temporal factor ratio or an amplitude scale is a run-time setting, not a model's.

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
from ccdmp_ros.core.leader_frame import ATTACHMENTS, LeaderFrame, MAX_CUTOFF_HZ
from ccdmp_ros.core.periodic_dmp import PeriodicDMP
from ccdmp_ros.core.pose_dmp import POSE_FLOORS, PosePrimitive, POSITION
from ccdmp_ros.io.files import atomic_write
from ccdmp_ros.io.model_yaml import MAX_FILE_BYTES, read_document, read_document_isolated

__all__ = ["FORMAT", "VERSION", "UNITS", "ModelInfo", "save_model", "load_model", "model_to_dict", "model_from_dict",
           "primitive_to_dict", "primitive_from_dict", "level_to_dict", "level_from_dict", "model_info",
           "MAX_FILE_BYTES", "MAX_LEVELS", "MAX_BASIS", "MAX_PROFILE_POINTS", "K_RANGE", "DURATION_RANGE_S",
           "ALPHA_RANGE", "MAX_COORDINATE_M", "MAX_ROTATION_RAD", "MAX_REACH", "MAX_WEIGHT", "GAIN_RANGE",
           "PROGRESS_RANGE", "UNIT_QUATERNION_TOLERANCE", "check_reach", "check_loadable", "runnable_model"]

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
    if lv.position_only:
        entry["position_only"] = True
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
        "leader_frame": model.leader_frame.to_dict(),
        "levels": [level_to_dict(lv) for lv in model.levels],
    }


def save_model(model: CCDMP, path: str | os.PathLike, source: dict | None = None, fit: dict | None = None,
               world_frame: str = "world", new_name: bool = False) -> str | os.PathLike:
    """
    Write ``model`` to ``path`` atomically (temporary file + rename), with the user's file mode; return the path.

    The folder of ``path`` must exist: a missing one is refused (:func:`ccdmp_ros.io.files.atomic_write`),
    not created. ``new_name``: ``path`` is a made-up name for a new file, never written over an
    existing one (``-2``, ``-3``, ... is added if it was taken meanwhile).
    """
    doc = model_to_dict(model, source, fit, world_frame)
    text = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=120)
    check_loadable(doc, text)
    return atomic_write(path, lambda f: f.write(text), what="model", sync=True, new_name=new_name)


def check_loadable(doc: dict, text: str | None = None) -> None:
    """
    Refuse (CCDMPError) a model document that :func:`load_model` would refuse: never save what cannot run.

    Exactly the loader's checks of every field (:func:`model_from_dict` on the document, whose
    plain numbers YAML keeps exactly) and, given the file's ``text``, its size; the message is the
    loader's, naming the field (``model.levels[0].primitive.weights: ...``), after "not saved".
    """
    if text is not None and len(text.encode("utf-8")) > MAX_FILE_BYTES:
        raise CCDMPError(f"model not saved: {len(text.encode('utf-8'))} bytes is larger than a model file may be "
                         f"({MAX_FILE_BYTES} bytes): use fewer basis functions")
    try:
        model_from_dict(doc, where="model")
    except CCDMPError as exc:
        raise CCDMPError(f"model not saved, the loader would refuse it: {exc}") from exc


def runnable_model(model: CCDMP, report: dict) -> CCDMP:
    """
    Return ``model`` as the loader will build it from its file, after exactly the loader's checks.

    An observed leader's primitive is kept for offline use and the partner clock only (a rollout
    with the observed leader does not run it): when the loader would refuse a discrete one, it is
    dropped (``primitive: null`` with the leader's ``duration``, as the schema allows) and
    ``report["leader_primitive"]`` says why (``"dropped: ..."``) instead of the whole model being
    refused. Any other refusal is a
    :class:`CCDMPError` naming the level and the field and saying what to change: fewer basis
    functions (``--basis``) or a longer derivative window (``--smoothing``), and where in the clip
    the forcing term peaks.
    """
    doc = model_to_dict(model)
    try:
        return model_from_dict(doc, where="model")
    except CCDMPError as exc:
        first = model.levels[0]
        if not (first.observed and first.kind == "discrete" and str(exc).startswith("model.levels[0].primitive")):
            raise CCDMPError(f"the learned model would not load, not saved: {exc}; {_advice(model, str(exc))}") \
                from exc
        report["leader_primitive"] = (f"dropped: {exc} (the follower runs with the observed leader; the partner "
                                      "clock, which estimates its progress with the primitive, is not available)")
    doc["levels"][0]["primitive"] = None
    doc["levels"][0]["duration"] = float(first.duration)
    return model_from_dict(doc, where="model")


def _advice(model: CCDMP, message: str) -> str:
    """Return what to change when the learned ``model`` would be refused with ``message``."""
    for i, lv in enumerate(model.levels):
        if not message.startswith(f"model.levels[{i}].primitive.weights") or lv.primitive is None:
            continue
        p = lv.primitive.primitive
        where = ""
        if isinstance(p, DiscreteDMP):
            reach, at = p.forcing_reach()
            s = float(at[int(np.argmax(reach))])
            name = lv.name or f"level {i}"
            where = f"; the {name} primitive's force peaks {s * p.duration:.2f} s into the clip"
        return (f"learn with fewer basis functions (--basis, now {p.n_basis}) or a longer derivative window "
                f"(--smoothing){where}")
    return "check the demonstration (its duration, its start and goal)"


# --- loading ------------------------------------------------------------------------------------

# What a model may hold, checked at load (the module docstring and the README list them). Generous
# for any robot: a learned model has a reach of 0.5-6 (m or rad) and durations of 0.5-12 s.
#: Levels of a model (leader first).
MAX_LEVELS = 8
#: Basis functions of a primitive (rows of ``weights``).
MAX_BASIS = 5000
#: Points of an amplitude or tempo profile.
MAX_PROFILE_POINTS = 10_000
#: Stiffness ``K`` of Eq. 1 in normalised time (``D = 2 sqrt(K)``); learned models have 156.25.
K_RANGE = (1.0, 1e5)
#: A discrete primitive's tau, a periodic one's period, an observed leader's duration (s).
DURATION_RANGE_S = (0.01, 86400.0)
#: Decay ``alpha`` of the canonical clock's discrete phase (learned: ln 100 = 4.6).
ALPHA_RANGE = (0.1, 20.0)
#: Largest coordinate (m) of a start, goal or anchor position, and rotation-vector component (rad).
MAX_COORDINATE_M = 1e4
MAX_ROTATION_RAD = 100.0
#: Largest reach (m for position rows, rad for orientation rows): a discrete primitive's
#: ``max_s |f(u(s))| / K`` along its phase and a periodic one's ``|weight| / K`` (the forcing term's
#: displacement from the goal or anchor), excursions, a periodic primitive's ``|start - anchor|``
#: and ``|start_velocity| * period / (2 pi)``.
MAX_REACH = 100.0
#: Largest ``|weight|`` of a discrete primitive, checked row by row before anything is built: absurd
#: beyond any model (real handovers learn at most 8.4e4 with K = 156.25); the plausible bound is the reach.
MAX_WEIGHT = 1e12
#: Gains of the amplitude and tempo profiles, and their progress.
GAIN_RANGE = (1e-3, 1e3)
PROGRESS_RANGE = (0.0, 1.0)
#: Largest ``| |q| - 1 |`` of ``reference_orientation``.
UNIT_QUATERNION_TOLERANCE = 1e-3

#: Per component of a 6-D pose state: its bound and unit, for starts, goals and anchors.
_COORDINATE_BOUNDS = ((MAX_COORDINATE_M, "m"),) * 3 + ((MAX_ROTATION_RAD, "rad"),) * 3
_REACH_BOUNDS = ((MAX_REACH, "m"),) * 3 + ((MAX_REACH, "rad"),) * 3


def _short(v: object) -> str:
    """Return ``repr(v)``, cut to 40 characters: a message stays one short line whatever the file holds."""
    text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _is_number(x: object) -> bool:
    """Return True for an int or float (not a bool) that is finite as a float (no NaN, Inf or 400-digit integer)."""
    return type(x) in (int, float) and -1e308 < x < 1e308


def _finite_numbers(v: object) -> bool:
    return all(_is_number(x) for x in v)


class _Field:
    """Reads one mapping with error messages that name the field's path."""

    def __init__(self, path: str, value: object) -> None:
        self.path = path
        if not isinstance(value, dict):
            raise CCDMPError(f"{path}: expected a mapping, got {_short(value)}")
        self.value = value

    def get(self, key: str, required: bool = True) -> object:
        if key not in self.value:
            if required:
                raise CCDMPError(f"{self.path}.{key}: missing")
            return None
        return self.value[key]

    def number(self, key: str, bounds: tuple[float, float], default: float | None = None, unit: str = "") -> float:
        """Return a number in ``bounds`` (inclusive); optional (null or missing) when ``default`` is given."""
        v = self.get(key, required=default is None)
        if v is None and default is not None:
            return default
        if not _is_number(v):
            raise CCDMPError(f"{self.path}.{key}: expected a finite number, got {_short(v)}")
        lo, hi = bounds
        if not lo <= v <= hi:
            raise CCDMPError(f"{self.path}.{key}: {v:g}{unit} is outside the plausible range [{lo:g}, {hi:g}]{unit}")
        return float(v)

    def string(self, key: str, choices: tuple[str, ...], default: str | None = None) -> str:
        """Return one of ``choices``; optional (null or missing) when ``default`` is given."""
        v = self.get(key, required=default is None)
        if v is None and default is not None:
            return default
        if not isinstance(v, str) or v not in choices:
            raise CCDMPError(f"{self.path}.{key}: expected one of {', '.join(choices)}, got {_short(v)}")
        return v

    def vector(self, key: str, n: int, bounds=None) -> np.ndarray:
        """Return a list of ``n`` finite numbers, each within its ``(bound, unit)`` of ``bounds`` when given."""
        v = self.get(key)
        if not isinstance(v, list) or len(v) != n or not _finite_numbers(v):
            raise CCDMPError(f"{self.path}.{key}: expected a list of {n} finite numbers, got {_short(v)}")
        for i, (x, (bound, unit)) in enumerate(zip(v, bounds or ())):
            if abs(x) > bound:
                raise CCDMPError(f"{self.path}.{key}[{i}]: {x:g} {unit} is beyond the plausible {bound:g} {unit}")
        return np.array(v, dtype=float)

    def numbers(self, key: str, bounds: tuple[float, float], most: int) -> list[float]:
        """Return a non-empty list of at most ``most`` numbers within ``bounds``."""
        v = self.get(key)
        if not isinstance(v, list) or not 1 <= len(v) <= most or not _finite_numbers(v):
            raise CCDMPError(f"{self.path}.{key}: expected a list of 1 to {most} finite numbers, got {_short(v)}")
        lo, hi = bounds
        bad = [x for x in v if not lo <= x <= hi]
        if bad:
            raise CCDMPError(f"{self.path}.{key}: {bad[0]:g} is outside the plausible range [{lo:g}, {hi:g}]")
        return [float(x) for x in v]

    def weights(self, K: float | None = None) -> np.ndarray:
        """
        Return the ``weights`` (n_basis, 6): 1 to MAX_BASIS rows of 6 finite numbers.

        Each within ``MAX_REACH * K`` for a periodic primitive (``K`` given: its forcing term is a
        convex combination of the weights, so that is the bound of its reach), else within
        :data:`MAX_WEIGHT` (a discrete primitive's reach is checked on its forcing term,
        :func:`check_reach`).
        """
        v = self.get("weights")
        if not isinstance(v, list) or not 1 <= len(v) <= MAX_BASIS:
            raise CCDMPError(f"{self.path}.weights: expected a list of 1 to {MAX_BASIS} rows (one per basis "
                             f"function), got {_short(v) if not isinstance(v, list) else f'{len(v)} rows'}")
        bound = MAX_WEIGHT if K is None else MAX_REACH * K
        for i, row in enumerate(v):
            if not isinstance(row, list) or len(row) != 6 or not _finite_numbers(row):
                raise CCDMPError(f"{self.path}.weights[{i}]: expected 6 finite numbers, got {_short(row)}")
            big = max(abs(x) for x in row)
            if big > bound and K is None:
                raise CCDMPError(f"{self.path}.weights[{i}]: a weight of {max(row, key=abs):g} is beyond any "
                                 f"plausible forcing term (at most {MAX_WEIGHT:g} in magnitude)")
            if big > bound:
                raise CCDMPError(f"{self.path}.weights[{i}]: a forcing term of {big:g} with K = {K:g} pushes the "
                                 f"primitive {big / K:g} m or rad from its anchor (plausible: {MAX_REACH:g})")
        return np.array(v, dtype=float)


def _discrete_from(f: _Field, W: np.ndarray, K: float, duration: float) -> DiscreteDMP:
    scaling = f.string("scaling", SCALING_MODES, default="rotation")
    other = f.string("orientation_scaling", SCALING_MODES, default="uniform")
    excursions = None
    if f.get("excursions", required=False) is not None:
        excursions = f.vector("excursions", 2, ((MAX_REACH, "m"), (MAX_REACH, "rad")))
        if np.any(excursions < 0):
            raise CCDMPError(f"{f.path}.excursions: must not be negative, got {excursions.tolist()}")
    prim = DiscreteDMP(W, f.vector("start", 6, _COORDINATE_BOUNDS), f.vector("goal", 6, _COORDINATE_BOUNDS),
                       duration, K=K, alpha=f.number("alpha", ALPHA_RANGE, default=DEFAULT_ALPHA),
                       scaling=scaling, scaled_rows=POSITION, other_scaling=other, floors=POSE_FLOORS,
                       excursions=excursions)
    check_reach(f.path, prim)
    return prim


def check_reach(path: str, prim: DiscreteDMP) -> None:
    """
    Refuse a discrete primitive whose forcing term pushes it more than :data:`MAX_REACH` from its goal.

    The reach is ``max_s |f(u(s))| / K`` over the phase (:meth:`DiscreteDMP.forcing_reach`), not a
    raw ``|w| / K``: the forcing term multiplies the weights by the phase ``u``, which is
    ``exp(-alpha) = 0.01`` at the end, so a learned model's last weights are about 100 times the
    force they exert (30-kernel fits of real handover clips have weights of up to 5e4 with
    K = 156.25 and a reach of at most 11 m). The refusal names ``path.weights`` and the dimension.
    """
    reach, at = prim.forcing_reach()
    k = int(np.argmax(reach))
    if reach[k] > MAX_REACH:
        unit = "m" if k < 3 else "rad"
        raise CCDMPError(f"{path}.weights: the forcing term reaches {reach[k]:.4g} {unit} from the goal "
                         f"(max over the phase of |f(u)| / K, {'xyz'[k % 3]} {'position' if k < 3 else 'rotation'} "
                         f"at progress {at[k]:.2f}, K = {prim.K:g}; plausible: {MAX_REACH:g})")


def _periodic_from(f: _Field, W: np.ndarray, K: float, period: float) -> PeriodicDMP:
    anchor = f.vector("anchor", 6, _COORDINATE_BOUNDS)
    start = f.vector("start", 6, _COORDINATE_BOUNDS)
    reach = np.abs(start - anchor)
    if np.any(reach > MAX_REACH):
        raise CCDMPError(f"{f.path}.start: {float(reach.max()):g} m or rad from the anchor (plausible: {MAX_REACH:g})")
    velocity = f.vector("start_velocity", 6)
    swing = np.abs(velocity) * period / (2.0 * math.pi)
    if np.any(swing > MAX_REACH):
        raise CCDMPError(f"{f.path}.start_velocity: {float(np.abs(velocity).max()):g} per s swings "
                         f"{float(swing.max()):g} m or rad in a period of {period:g} s (plausible: {MAX_REACH:g})")
    return PeriodicDMP(W, anchor, period, start, velocity, K=K, amplitude_rows=POSITION)


def _reference(f: _Field) -> np.ndarray:
    """Return ``reference_orientation``: a unit quaternion within :data:`UNIT_QUATERNION_TOLERANCE`."""
    v = f.vector("reference_orientation", 4)
    ref = quat.normalize(v, f"{f.path}.reference_orientation")
    norm = float(np.linalg.norm(v))
    if abs(norm - 1.0) > UNIT_QUATERNION_TOLERANCE:
        raise CCDMPError(f"{f.path}.reference_orientation: not a unit quaternion (norm {norm:g}; "
                         f"within {UNIT_QUATERNION_TOLERANCE:g} of 1 expected)")
    return ref


def primitive_from_dict(path: str, d: object) -> PosePrimitive:
    """Return a pose primitive from its ``primitive`` mapping, every field checked (``path`` names it)."""
    f = _Field(path, d)
    kind = f.string("kind", ("discrete", "periodic"))
    ref = _reference(f)
    K = f.number("K", K_RANGE)
    W = f.weights(None if kind == "discrete" else K)
    duration = f.number("duration", DURATION_RANGE_S, unit=" s")
    prim = (_discrete_from if kind == "discrete" else _periodic_from)(f, W, K, duration)
    return PosePrimitive(prim, ref)


def _profile(level_field: _Field, key: str, cls: type) -> AmplitudeProfile | TempoProfile | None:
    """Return an optional ``{progress: [...], gain: [...]}`` profile of a level, or None."""
    prof = level_field.get(key, required=False)
    if prof is None:
        return None
    pf = _Field(f"{level_field.path}.{key}", prof)
    prog = pf.numbers("progress", PROGRESS_RANGE, MAX_PROFILE_POINTS)
    gain = pf.numbers("gain", GAIN_RANGE, MAX_PROFILE_POINTS)
    try:
        return cls(prog, gain)
    except CCDMPError as exc:
        raise CCDMPError(f"{pf.path}: {exc}") from exc


def level_from_dict(path: str, entry: object) -> Level:
    """One level from its entry of ``levels``, every field checked (``path`` names it)."""
    lf = _Field(path, entry)
    observed = lf.get("observed", required=False)
    if observed is not None and not isinstance(observed, bool):
        raise CCDMPError(f"{path}.observed: expected true or false, got {_short(observed)}")
    name = lf.get("name", required=False)
    if name is not None and not isinstance(name, str):
        raise CCDMPError(f"{path}.name: expected a string, got {_short(name)}")
    pd = lf.get("primitive", required=False)
    prim = None if pd is None else primitive_from_dict(f"{path}.primitive", pd)
    duration = lf.number("duration", DURATION_RANGE_S, unit=" s") if prim is None else None
    position_only = lf.get("position_only", required=False)
    if position_only is not None and not isinstance(position_only, bool):
        raise CCDMPError(f"{path}.position_only: expected true or false, got {_short(position_only)}")
    return Level(prim, observed=bool(observed), demo_duration=duration, name=name or None,
                 amplitude_profile=_profile(lf, "amplitude_profile", AmplitudeProfile),
                 tempo_profile=_profile(lf, "tempo_profile", TempoProfile), position_only=bool(position_only))


def _check_format(top: _Field) -> None:
    fmt = top.get("format")
    if fmt != FORMAT:
        raise CCDMPError(f"{top.path}: not a ccdmp_ros model (format is {_short(fmt)}, expected {FORMAT!r})")
    version = top.get("version")
    if type(version) is not int:
        raise CCDMPError(f"{top.path}.version: expected an integer schema version, got {_short(version)}")
    if version > VERSION:
        raise CCDMPError(f"{top.path}: model schema version {version} is newer than this ccdmp_ros reads "
                         f"(version {VERSION}): update ccdmp_ros to load it")
    if version != VERSION:
        raise CCDMPError(f"{top.path}: model schema version {version} is not supported "
                         f"(this ccdmp_ros reads version {VERSION})")


def _optional_mapping(top: _Field, key: str) -> dict:
    v = top.get(key, required=False)
    if v is None:
        return {}
    if not isinstance(v, dict):
        raise CCDMPError(f"{top.path}.{key}: expected a mapping, got {_short(v)}")
    return v


def _file_record(top: _Field, path: str | None) -> ModelInfo:
    """Return the checked :class:`ModelInfo` of a model document's ``frames``, ``source`` and ``fit``."""
    frames = _optional_mapping(top, "frames")
    world = frames.get("world", "world")
    if not isinstance(world, str) or not world:
        raise CCDMPError(f"{top.path}.frames.world: expected a frame name, got {_short(world)}")
    return ModelInfo(path=path, source=_optional_mapping(top, "source"), fit=_optional_mapping(top, "fit"),
                     world_frame=world)


def model_info(doc: dict, path: str | None = None) -> ModelInfo:
    """Return the :class:`ModelInfo` of a model document (missing or malformed parts: their defaults)."""
    frames = doc.get("frames") or {}
    return ModelInfo(path=path, source=doc.get("source") or {}, fit=doc.get("fit") or {},
                     world_frame=frames.get("world", "world") if isinstance(frames, dict) else "world")


def _leader_frame(top: _Field) -> LeaderFrame:
    """Return the optional ``leader_frame``: how the follower hangs on the leader (default: its full pose)."""
    raw = top.get("leader_frame", required=False)
    if raw is None:
        return LeaderFrame()
    f = _Field(f"{top.path}.leader_frame", raw)
    attachment = f.string("attachment", ATTACHMENTS, default="pose")
    cutoff = f.get("orientation_cutoff_hz", required=False)
    if cutoff is not None:
        cutoff = f.number("orientation_cutoff_hz", (1e-6, MAX_CUTOFF_HZ), unit=" Hz")
    return LeaderFrame(attachment, cutoff)


def model_from_dict(doc: object, where: str = "model", path: str | None = None) -> CCDMP:
    """
    Build a :class:`CCDMP` from a YAML document, validating every field.

    ``where`` names the document in messages, ``path`` is the file recorded in ``model.info``.
    """
    top = _Field(where, doc)
    _check_format(top)
    info = _file_record(top, path)
    raw_levels = top.get("levels")
    if not isinstance(raw_levels, list) or not 2 <= len(raw_levels) <= MAX_LEVELS:
        raise CCDMPError(f"{where}.levels: expected a list of 2 to {MAX_LEVELS} levels, got "
                         f"{len(raw_levels) if isinstance(raw_levels, list) else _short(raw_levels)}")
    model = CCDMP([level_from_dict(f"{where}.levels[{i}]", entry) for i, entry in enumerate(raw_levels)],
                  leader_frame=_leader_frame(top))
    mode = top.get("mode")
    if mode != model.mode:
        raise CCDMPError(f"{where}.mode: says {_short(mode)} but the levels are {model.mode!r}")
    model.info = info
    return model


def load_model(path: str | os.PathLike, isolated: bool = False) -> CCDMP:
    """
    Read and validate a model file; every problem is a one-line :class:`CCDMPError`.

    The size is checked before reading and aliases are refused (:mod:`ccdmp_ros.io.model_yaml`);
    with ``isolated`` the YAML is parsed in a child process, so that this process's other threads
    (a control loop) never wait for the parser. The model's ``info`` is the file's :class:`ModelInfo`.
    """
    doc = read_document_isolated(path) if isolated else read_document(path)
    try:
        return model_from_dict(doc, where=str(path), path=str(path))
    except CCDMPError:
        raise
    except (TypeError, ValueError, OverflowError) as exc:
        raise CCDMPError(f"{path}: invalid model ({first_line(exc)})") from exc
