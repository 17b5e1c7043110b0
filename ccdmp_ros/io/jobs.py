"""The jobs behind ``ccdmp learn`` / ``ccdmp rollout``, shared with the learner node."""
import math
import os

import numpy as np

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.io.model_file import load_model, save_model
from ccdmp_ros.io.pose_csv import read_pose_csv, write_pose_csv
from ccdmp_ros.core.trajectory import resample_poses


def read_source(source):
    """Poses from a source: a ``(t, poses)`` tuple, a pose CSV path or ``BAG:TOPIC``."""
    if isinstance(source, tuple):
        return source
    from ccdmp_ros.io.bags import parse_source, read_pose_topic

    parsed = parse_source(source)
    if parsed[0] == "csv":
        return read_pose_csv(parsed[1])
    t, poses, _frame = read_pose_topic(parsed[1], parsed[2])
    return t, poses


#: Keys of the learn report copied into the JSON object of ``ccdmp learn`` when present.
LEARN_RESULT_KEYS = ("mode", "samples", "rmse_m", "follower_orientation_rmse_deg", "leader_rmse_m",
                     "leader_orientation_rmse_deg", "frequency_hz", "leader_frequency_hz",
                     "frequency_drift_pct", "smoothing_s")


def learn_to_file(mode, follower, leader=None, n_basis=30, output="model.yaml", leader_scaling="rotation",
                  follower_scaling="approach", smoothing_s=None):
    """Fit a model and write it to ``output``; returns the JSON object of ``ccdmp learn``.

    The options are those of :func:`ccdmp_ros.core.learning.learn_ccdmp`. The file is written
    (atomically) only after the fit succeeded, so a failure never replaces an existing model.
    """
    f = read_source(follower)
    lead = None if leader is None else read_source(leader)
    model, report = learn_ccdmp(mode, f, lead, n_basis=n_basis, leader_scaling=leader_scaling,
                                follower_scaling=follower_scaling, smoothing_s=smoothing_s)
    source = {"follower": follower if isinstance(follower, str) else "array",
              "leader": "" if leader is None else (leader if isinstance(leader, str) else "array"),
              "n_basis": n_basis, "leader_scaling": leader_scaling, "follower_scaling": follower_scaling}
    save_model(model, output, source=source, fit=report)
    out = {"model": os.path.abspath(output)}
    out.update((k, report[k]) for k in LEARN_RESULT_KEYS if k in report)
    return out


def rollout_to_file(model_path, output, leader=None, dt=0.01, duration=None, follower_start=None,
                    leader_goal=None, tfr=1.0, amplitude=1.0):
    """Roll a model out and write the follower's and the leader's poses to a pose CSV.

    With ``leader`` (a source), the leader is that observed trajectory, held at its last sample;
    otherwise the model's leader primitive generates it. Returns a summary dict.
    """
    for name, v in (("dt", dt), ("tfr", tfr), ("amplitude", amplitude)):
        if not (math.isfinite(v) and v > 0):
            raise CCDMPError(f"--{name} must be a finite positive number, got {v!r}")
    if duration is not None and not (math.isfinite(duration) and duration > 0):
        raise CCDMPError(f"--duration must be a finite positive number, got {duration!r}")
    model = load_model(model_path)
    model.set_temporal_factor_ratio(tfr, 0.0)
    model.set_amplitude_scale(amplitude)
    if leader_goal is not None:
        model.set_leader_goal(leader_goal)
    lt = lp = None
    if leader is not None:
        lt, lp = read_source(leader)
    elif model.levels[0].primitive is None:
        raise CCDMPError(f"{model_path}: the leader is an observed agent without a primitive: give --leader")
    if duration is None:
        base = max(lv.duration for lv in model.levels if lv.kind == "discrete") if any(
            lv.kind == "discrete" for lv in model.levels) else model.levels[-1].duration * 3
        duration = (lt[-1] - lt[0]) if lt is not None else base * 1.2
    n = int(round(duration / dt)) + 1
    t = np.arange(n) * dt
    leader_poses = None
    if lt is not None:
        leader_poses = resample_poses(lt, lp, lt[0] + t)
        t = t + lt[0]
    start = None
    if follower_start is not None:
        fs = np.asarray(follower_start, dtype=float)
        if fs.shape != (3,) or not np.all(np.isfinite(fs)):
            raise CCDMPError("--follower-start: expected 3 finite numbers X Y Z")
        lead0 = leader_poses[0] if leader_poses is not None else None
        # keep the demonstrated start orientation; move only the position
        model.reset(t[0], leader_pose=lead0)
        start = model.pose.copy()
        start[:3] = fs
    follower, lead, _ = model.rollout(t, leader_poses=leader_poses, follower_start=start)
    write_pose_csv(output, t, follower, leader=lead)
    return {"output": os.path.abspath(output), "samples": int(n), "duration_s": float(t[-1] - t[0]),
            "final_follower": [float(v) for v in follower[-1, :3]],
            "final_leader": [float(v) for v in lead[-1, :3]]}
