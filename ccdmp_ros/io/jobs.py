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
The jobs behind ``ccdmp learn`` / ``ccdmp rollout``, shared with the learner node.

What they refuse besides what the core refuses (each a one-line :class:`CCDMPError`):

* an output that is one of the inputs (:func:`ccdmp_ros.io.files.check_not_an_input`): the
  follower or leader CSV or bag of ``learn``, the model or leader of ``rollout``;
* a demonstration with fewer samples than basis functions, naming the file or ``BAG:TOPIC``;
* rollouts that cannot be computed in memory: more than :data:`MAX_ROLLOUT_SAMPLES` samples, or
  more than :data:`MAX_ROLLOUT_STEPS` integration steps (a fast follower, ``--tfr``, is integrated
  in sub-steps), a ratio ``--tfr`` or ``--amplitude`` above :data:`MAX_RATIO` (the ccdmp node's
  bounds of ``temporal_factor_ratio`` and ``amplitude_scale``);
* positions ``--follower-start`` and ``--leader-goal`` farther than :data:`MAX_COORDINATE_M` from
  the world origin on an axis (a workspace of people and robots spans metres; 1e3 m is far beyond it
  and far inside where float64 arithmetic of the rollout stays finite).

A rollout that yields a non-finite pose anyway is refused by
:func:`ccdmp_ros.io.pose_csv.write_pose_csv`: no CSV with NaN or Inf is written.
"""
from __future__ import annotations

import json
import math
import os

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core.ccdmp import CCDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.trajectory import resample_poses
from ccdmp_ros.io.files import check_not_an_input, check_parent_folder
from ccdmp_ros.io.model_file import load_model, save_model
from ccdmp_ros.io.pose_csv import write_pose_csv
from ccdmp_ros.io.recordings import ImportOptions
from ccdmp_ros.io.sources import parse_source, read_source, read_source_report, Source

__all__ = ["LEARN_RESULT_KEYS", "MAX_ROLLOUT_SAMPLES", "MAX_ROLLOUT_STEPS", "MAX_RATIO", "MAX_COORDINATE_M",
           "learn_to_file", "rollout_to_file", "check_rollout_options", "check_model_options", "check_position",
           "natural_duration", "rollout_grid", "follower_start_pose"]

#: Most samples a rollout writes (1e6 samples took 38 s and 1.0 GB on the CI machine).
MAX_ROLLOUT_SAMPLES = 10_000_000
#: Most integration steps of a level over a rollout (about 140 bytes each: 1.4 GB).
MAX_ROLLOUT_STEPS = 10_000_000
#: Largest ``--tfr`` and ``--amplitude``: the ccdmp node's bounds of the same ratios.
MAX_RATIO = 1000.0
#: Largest distance of a given position from the world origin along an axis (m).
MAX_COORDINATE_M = 1e3

#: Keys of the learn report copied into the JSON object of ``ccdmp learn`` when present.
LEARN_RESULT_KEYS = ("mode", "demonstrations", "samples", "rmse_m", "follower_orientation_rmse_deg",
                     "leader_rmse_m", "leader_orientation_rmse_deg", "frequency_hz", "leader_frequency_hz",
                     "frequency_drift_pct", "smoothing_s", "follower_end_s", "jitter_m", "rmse_limit_m",
                     "position_only", "spread_m", "spread_max_m", "spread_end_m", "per_demonstration",
                     "leader_primitive", "leader_frame")


def learn_to_file(mode: str, follower: Source | list, leader: Source | list | None = None, n_basis: int = 30,
                  output: str = "model.yaml", leader_scaling: str = "rotation", follower_scaling: str = "approach",
                  smoothing_s: float | None = None, new_name: bool = False,
                  import_options: ImportOptions | None = None, leader_frame: str | None = None,
                  leader_cutoff_hz: float | None = None, follower_end: str = "rest", start_s: float | None = None,
                  end_s: float | None = None, position_only: bool | None = None) -> dict:
    """
    Fit a model and write it to ``output``; returns the JSON object of ``ccdmp learn``.

    The options are those of :func:`ccdmp_ros.core.learning.learn_ccdmp_demonstrations`; ``follower``
    and ``leader`` are sources (:mod:`ccdmp_ros.io.sources`), or lists of them: the i-th of each form
    one demonstration. The file is written (atomically, with the user's file mode) only after the fit
    succeeded and the model passed the loader's checks, so a failure never replaces an existing model;
    a folder of ``output`` that does not exist is refused before anything is read. ``new_name``:
    ``output`` is a name made up for a new file (the learner's), never written over a file another
    process gave that name meanwhile; ``model`` in the result says which name it got.
    ``import_options`` (:class:`~ccdmp_ros.io.recordings.ImportOptions`) read the sources as
    recordings; their import reports are then ``follower_import`` / ``leader_import`` in the result
    (lists for several demonstrations) and, as JSON text, in the model file's ``source``. A
    position-only follower (no quaternion columns) learns no orientation; a position-only leader
    makes the leader frame ``position`` (``leader_frame`` None; another frame is refused: it needs
    the leader's orientation). ``position_only`` says so of the followers given as poses in memory
    (None: from their import reports). ``start_s`` / ``end_s`` cut every demonstration to that time
    span (s after the later of its two streams' first samples).
    """
    from ccdmp_ros.core.leader_frame import LeaderFrame
    from ccdmp_ros.core.learning import learn_ccdmp_demonstrations
    from ccdmp_ros.io.model_file import runnable_model

    followers, leaders = _demonstration_sources(follower, leader)
    check_parent_folder(output)
    check_not_an_input(output, [(w, _source_path(x)) for w, xs in (("follower", followers), ("leader", leaders))
                                for x in xs])
    demos, f_imports, l_imports = _read_demonstrations(followers, leaders, n_basis, import_options, start_s, end_s)
    follower_only, leader_only = _position_only(f_imports, "follower"), _position_only(l_imports, "leader")
    follower_only = follower_only if position_only is None else bool(position_only)
    attachment = _attachment(leader_frame, leader_only)
    try:
        model, report = learn_ccdmp_demonstrations(
            mode, demos, n_basis=n_basis, leader_scaling=leader_scaling, follower_scaling=follower_scaling,
            smoothing_s=smoothing_s, leader_frame=LeaderFrame(attachment, leader_cutoff_hz),
            follower_end=follower_end, position_only=follower_only)
    except CCDMPError as exc:
        if "fewer than the" not in str(exc) or len(demos) > 1:
            raise
        # the core does not know the sources: name them (the time both cover was too short)
        names = _source_name(followers[0]) + ("" if not leaders else f" and leader {_source_name(leaders[0])}")
        raise CCDMPError(f"follower {names}: {exc}") from exc
    imported = _imports(f_imports, l_imports)
    source = {"follower": _names(followers), "leader": _names(leaders), "n_basis": n_basis,
              "leader_scaling": leader_scaling, "follower_scaling": follower_scaling}
    source.update(_choices_record(follower_end, start_s, end_s, imported))
    # exactly the loader's checks before anything is written; an observed leader's implausible
    # primitive is dropped with a note in the report, any other refusal says what to change
    model = runnable_model(model, report)
    written = save_model(model, output, source=source, fit=report, new_name=new_name)
    out = {"model": os.path.abspath(written), "leader_frame": model.leader_frame.to_dict()}
    out.update((k, report[k]) for k in LEARN_RESULT_KEYS if k in report)
    out.update(imported)
    return out


def _read_demonstrations(followers, leaders, n_basis, import_options, start_s, end_s):
    """Return the demonstrations [(follower, leader)] read and cut, and the followers' and leaders' import reports."""
    demos, f_imports, l_imports = [], [], []
    for f_src, l_src in zip(followers, leaders if leaders else [None] * len(followers)):
        f, f_import = _read_demonstration(f_src, n_basis, import_options)
        lead, l_import = (None, None) if l_src is None else _read_demonstration(l_src, n_basis, import_options)
        demos.append(_cut_pair(f, lead, start_s, end_s, _source_name(f_src)))
        f_imports.append(f_import)
        l_imports.append(l_import)
    return demos, f_imports, l_imports


def _choices_record(follower_end, start_s, end_s, imported) -> dict:
    """Return the model file's ``source`` entries for the choices that are not the defaults, and the imports."""
    out = {}
    if follower_end != "rest":  # the fit's follower_end_s says where it ended either way
        out["follower_end"] = follower_end
    if start_s is not None or end_s is not None:
        out["cut_s"] = json.dumps([start_s, end_s])
    out.update((k, json.dumps(v)) for k, v in imported.items())
    return out


def _demonstration_sources(follower, leader) -> tuple[list, list]:
    """Return the followers and leaders as lists of sources, one of each per demonstration (no leaders: [])."""
    followers = list(follower) if isinstance(follower, list) else [follower]
    leaders = [] if leader is None else (list(leader) if isinstance(leader, list) else [leader])
    if not followers:
        raise CCDMPError("no follower demonstration: give --follower")
    if leaders and len(leaders) != len(followers):
        raise CCDMPError(f"{len(followers)} --follower but {len(leaders)} --leader: give one --leader per "
                         "--follower, in the same order (the i-th of each form one demonstration)")
    if not leaders and len(followers) > 1:
        raise CCDMPError("several demonstrations need their leaders: give one --leader per --follower")
    return followers, leaders


def _cut_pair(follower, leader, start_s, end_s, name):
    """Return ``(follower, leader)`` cut to ``[start_s, end_s]`` s after the later of their first samples."""
    from ccdmp_ros.core.learning import cut_demonstration

    if start_s is None and end_s is None:
        return follower, leader
    t0 = float(follower[0][0]) if leader is None else max(float(follower[0][0]), float(leader[0][0]))

    def cut(samples, what):
        shift = t0 - float(samples[0][0])
        lo = None if start_s is None else start_s + shift
        hi = None if end_s is None else end_s + shift
        return cut_demonstration(samples, lo, hi, what=what)

    return cut(follower, f"follower {name}"), None if leader is None else cut(leader, f"leader of {name}")


def _position_only(reports, who: str) -> bool:
    """Whether the import reports say the ``who`` streams were tracked without orientation (all or none)."""
    flags = [bool(r and r.get("position_only")) for r in reports if r is not None]
    if any(flags) and not all(flags):
        raise CCDMPError(f"some {who} demonstrations have orientations and some do not: learn them as one kind")
    return bool(flags) and all(flags)


def _attachment(leader_frame: str | None, leader_position_only: bool) -> str:
    """Return the leader frame's attachment: as asked; ``position`` for a position-only leader."""
    if not leader_position_only:
        return leader_frame or "pose"
    if leader_frame not in (None, "position"):
        raise CCDMPError(f"--leader-frame {leader_frame} needs the leader's orientation, but the leader was "
                         "tracked without one (no quaternion columns): use --leader-frame position")
    return "position"


def _imports(f_imports: list, l_imports: list) -> dict:
    """Return the import reports for the result: one per stream for one demonstration, lists for several."""
    out = {}
    for key, reports in (("follower_import", f_imports), ("leader_import", l_imports)):
        if any(r is not None for r in reports):
            out[key] = reports[0] if len(reports) == 1 else reports
    return out


def _names(sources: list) -> str:
    """Return the model file's record of the sources: a path or ``array``; JSON text for several."""
    names = [s if isinstance(s, str) else "array" for s in sources]
    if not names:
        return ""
    return names[0] if len(names) == 1 else json.dumps(names)


def _source_path(source: Source | None) -> str | None:
    """Return the file or bag a source reads (None for poses in memory or no source)."""
    if source is None or isinstance(source, tuple):
        return None
    parsed = parse_source(source)
    return parsed[1]


def _source_name(source: Source) -> str:
    return source if isinstance(source, str) else "(poses in memory)"


def _read_demonstration(source: Source, n_basis: int, options: ImportOptions | None = None) -> tuple:
    """
    Read a source for learning, refused (naming it) when it has fewer samples than basis functions.

    Returns ``((t, poses), report)``: the import report with ``options`` (read as a recording), else None.
    """
    if options is None:
        t, poses = read_source(source)
        report = None
    else:
        t, poses, report = read_source_report(source, options)
    n = len(t)
    if isinstance(n_basis, int) and n < n_basis:
        raise CCDMPError(f"{_source_name(source)}: demonstration has {n} samples, fewer than the {n_basis} "
                         "basis functions (record a longer one or use fewer basis functions)")
    return (t, poses), report


def rollout_to_file(model_path: str, output: str, leader: Source | None = None, dt: float = 0.01,
                    duration: float | None = None, follower_start: ArrayLike | None = None,
                    leader_goal: ArrayLike | None = None, tfr: float = 1.0,
                    amplitude: float | None = None, clock: str = "time") -> dict:
    """
    Roll a model out and write the follower's and the leader's poses to a pose CSV.

    ``clock`` ``"partner"`` drives the canonical clock by the observed ``leader`` (required): the
    model is stepped sample by sample with the estimator of the ccdmp node's ``clock_source``
    ``partner``, so the CSV is what the node publishes for the same poses at the same times.

    With ``leader`` (a source), the leader is that observed trajectory, held at its last sample;
    otherwise the model's leader primitive generates it. ``duration`` defaults to the observed
    leader's, else :func:`natural_duration` plus a fifth; ``follower_start`` is a position (3,)
    (the demonstrated start orientation is kept). Returns a summary dict.

    Options that would be ignored are refused (CCDMPError): ``leader_goal`` with an observed
    ``leader`` (the observed trajectory has no goal to move), ``amplitude`` on a model whose follower
    is not periodic; so is an ``output`` whose folder does not exist.
    """
    _check_rollout_request(model_path, output, leader, dt, duration, follower_start, leader_goal, tfr, amplitude,
                           clock)
    model = load_model(model_path)
    check_model_options(model, model_path, leader_goal, amplitude)
    model.set_clock_source(clock)
    model.set_temporal_factor_ratio(tfr, 0.0)
    model.set_amplitude_scale(1.0 if amplitude is None else amplitude)
    if leader_goal is not None:
        model.set_leader_goal(leader_goal)
    observed = None if leader is None else read_source(leader)
    if observed is None and model.levels[0].primitive is None:
        raise CCDMPError(f"{model_path}: the leader is an observed agent without a primitive: give --leader")
    t, leader_poses = rollout_grid(model, observed, dt, duration)
    start = None if follower_start is None else follower_start_pose(model, t[0], follower_start, leader_poses)
    follower, lead, _ = model.rollout(t, leader_poses=leader_poses, follower_start=start)
    write_pose_csv(output, t, follower, leader=lead)
    return {"output": os.path.abspath(output), "samples": int(t.size), "duration_s": float(t[-1] - t[0]),
            "final_follower": [float(v) for v in follower[-1, :3]],
            "final_leader": [float(v) for v in lead[-1, :3]]}


def _check_rollout_request(model_path, output, leader, dt, duration, follower_start, leader_goal, tfr, amplitude,
                           clock) -> None:
    """Refuse the options of :func:`rollout_to_file` that are bad or clash, before anything is read."""
    check_rollout_options(dt, tfr, amplitude, duration)
    if leader_goal is not None and leader is not None:
        raise CCDMPError("--leader-goal moves the leader primitive's goal; with --leader the leader is the observed "
                         "trajectory, which has none: give one or the other")
    if clock == "partner" and leader is None:
        raise CCDMPError("--clock partner drives the clock by the observed partner: give it with --leader")
    check_parent_folder(output)
    check_not_an_input(output, [("model", model_path), ("leader", _source_path(leader))])
    if follower_start is not None:
        check_position("--follower-start", follower_start)
    if leader_goal is not None:
        check_position("--leader-goal", leader_goal)


def check_rollout_options(dt: float, tfr: float, amplitude: float | None, duration: float | None) -> None:
    """
    Refuse a step, ratio, amplitude or duration that is not a finite positive number (None: not given).

    The ratios ``tfr`` and ``amplitude`` are at most :data:`MAX_RATIO`; ``duration / dt`` samples at
    most :data:`MAX_ROLLOUT_SAMPLES`.
    """
    for name, v in (("dt", dt), ("tfr", tfr), ("amplitude", amplitude), ("duration", duration)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise CCDMPError(f"--{name} must be a finite positive number, got {v!r}")
    for name, v in (("tfr", tfr), ("amplitude", amplitude)):
        if v is not None and v > MAX_RATIO:
            raise CCDMPError(f"--{name} must be at most {MAX_RATIO:g} (as the ccdmp node's parameter), got {v!r}")
    if duration is not None:
        _check_samples(duration, dt, "--duration")


def _check_samples(duration: float, dt: float, what: str) -> int:
    """Return the number of samples of ``duration`` every ``dt`` seconds, refused above :data:`MAX_ROLLOUT_SAMPLES`."""
    n = duration / dt + 1
    if not (math.isfinite(n) and n <= MAX_ROLLOUT_SAMPLES):
        raise CCDMPError(f"{what} {duration:g} s every --dt {dt:g} s would be {n:.3g} samples, more than the "
                         f"{MAX_ROLLOUT_SAMPLES:.0e} a rollout writes: shorten it or raise --dt")
    return int(round(duration / dt)) + 1


def check_position(name: str, position: ArrayLike) -> NDArray[np.float64]:
    """Return ``position`` (3,), refused unless 3 finite numbers within :data:`MAX_COORDINATE_M` of the origin."""
    p = np.asarray(position, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise CCDMPError(f"{name}: expected 3 finite numbers X Y Z")
    if np.max(np.abs(p)) > MAX_COORDINATE_M:
        raise CCDMPError(f"{name}: {float(np.max(np.abs(p))):g} m from the world origin on an axis is not a "
                         f"plausible position (at most {MAX_COORDINATE_M:g} m)")
    return p


def check_model_options(model: CCDMP, model_path: str, leader_goal: ArrayLike | None,
                        amplitude: float | None) -> None:
    """
    Refuse options the model would ignore.

    A leader goal where the leader has no primitive, an amplitude where the follower is not periodic.
    """
    if amplitude is not None and model.levels[-1].kind != "periodic":
        raise CCDMPError(f"--amplitude scales a periodic follower; the follower of {model_path} is "
                         f"{model.levels[-1].kind} (mode {model.mode})")
    if leader_goal is not None and model.levels[0].primitive is None:
        raise CCDMPError(f"--leader-goal moves the leader primitive's goal; the leader of {model_path} is an "
                         "observed agent without a primitive")


def natural_duration(model: CCDMP) -> float:
    """
    How long a model's motion lasts.

    Its longest discrete level's duration, or three periods of its follower when every level is periodic.
    """
    return model.natural_duration()


def rollout_grid(model: CCDMP, observed: tuple[ArrayLike, ArrayLike] | None, dt: float,
                 duration: float | None) -> tuple[NDArray[np.float64], NDArray[np.float64] | None]:
    """
    Return the rollout's times ``t`` (n,) every ``dt`` seconds, and the ``observed`` leader resampled at them.

    The leader is ``(t, poses)`` (None without one). The times run from the observed leader's first
    stamp over its duration, else from 0 over ``duration`` (default: :func:`natural_duration` plus a
    fifth).
    """
    if duration is None:
        duration = (observed[0][-1] - observed[0][0]) if observed is not None else natural_duration(model) * 1.2
    what = "--duration" if observed is None else "the observed leader's duration"
    n = _check_samples(float(duration), dt, what)
    _check_steps(model, float(duration))
    t = np.arange(n) * dt
    if observed is None:
        return t, None
    lt, lp = observed
    return t + lt[0], resample_poses(lt, lp, lt[0] + t)


def _check_steps(model: CCDMP, duration: float) -> None:
    """
    Refuse a rollout whose levels would take more than :data:`MAX_ROLLOUT_STEPS` integration steps.

    A level's primitive is integrated in steps of at most ``MAX_STEP_ROWS`` rows of its forcing
    table, however long ``dt`` is (:meth:`Primitive.steps_per_progress`: the table has more rows
    the more basis functions it has, 12 000 steps per demonstration for 1000 of them); the follower
    runs ``tfr`` times as fast, so a large ``tfr`` over a long duration means many steps. An
    observed leader's poses are given, not integrated.
    """
    for i, lv in enumerate(model.levels):
        if lv.observed or lv.primitive is None:
            continue
        rate = model.temporal_factor_ratio if i == len(model.levels) - 1 else 1.0
        steps = duration * rate / lv.duration * lv.primitive.primitive.steps_per_progress()
        if not steps <= MAX_ROLLOUT_STEPS:
            raise CCDMPError(f"a rollout of {duration:g} s with --tfr {model.temporal_factor_ratio:g} would take "
                             f"{steps:.3g} integration steps, more than {MAX_ROLLOUT_STEPS:.0e}: shorten --duration "
                             "or lower --tfr")


def follower_start_pose(model: CCDMP, t0: float, position: ArrayLike,
                        leader_poses: NDArray[np.float64] | None) -> NDArray[np.float64]:
    """
    Return the follower's global start pose for a start ``position`` (3,).

    The position with the orientation the follower has at its demonstrated start relative to the leader at ``t0``.
    """
    fs = check_position("--follower-start", position)
    model.reset(t0, leader_pose=None if leader_poses is None else leader_poses[0])
    start = model.pose.copy()
    start[:3] = fs
    return start
