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
What the experiments measure, each defined once (positions in m, times in s, angles in deg).

Definitions
-----------
RMSE to a desired path
    ``sqrt(mean_k |y_k - d_k|^2)`` over the run's samples, time-aligned.
Desired handover path (Fig. 4)
    The demonstration's shape for the new situation: a minimum-jerk motion over the
    demonstrated duration from the follower's start to where the goal is at that time, then
    staying with the (possibly still moving) goal.
Time to within 1 cm
    The first time from which the follower stays within 1 cm of the goal until the end of the
    run (a pass through the goal that does not stay does not count); ``None`` if it never does.
Approach direction (Fig. 5)
    In the leader's (hand's) frame: the unit vector of the displacement from the first sample
    of the local path that comes within :data:`APPROACH_FRACTION` (30 %) of the *demonstrated*
    start-goal distance of the local goal, to the local goal. The approach angle is the angle
    between this direction for a run and for the demonstration.
Cycle count (Fig. 6)
    Duration times the mean frequency of the upward zero crossings (interpolated) of one
    pattern coordinate about its mean: fractional, so a ratio of counts is resolved far below
    one cycle.
Amplitude
    The RMS distance of the pattern's samples from their mean (m).
Shape error (Fig. 2)
    Both paths in chord coordinates (progress along the start-end chord and distance from it,
    over the chord's length; invariant to rotation, translation and uniform scale), the RMS of
    their difference, time-aligned: 0 for the demonstration moved, turned and scaled.
Distance to a sphere's surface, normal error (Fig. 9)
    ``| |p - c| - R |``, and the angle between a frame's axis and the sphere's outward normal
    ``(p - c) / |p - c|`` at the frame's origin.

"""
import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.experiments.demos import min_jerk

APPROACH_FRACTION = 0.3
WITHIN_M = 0.01


def rmse(a, b):
    """Root-mean-square distance (m) between two position sequences (n, 3)."""
    d = np.asarray(a, dtype=float)[:, :3] - np.asarray(b, dtype=float)[:, :3]
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))


def distances(a, b):
    """Distances (n,) between two position sequences (n, >=3)."""
    return np.linalg.norm(np.asarray(a)[:, :3] - np.asarray(b)[:, :3], axis=1)


def desired_handover_path(t, start, goals, duration):
    """Return the desired path (n, 3) of the definitions above: min-jerk to ``goals`` at ``duration``."""
    t = np.asarray(t, dtype=float)
    k = min(int(np.searchsorted(t, t[0] + duration)), t.size - 1)
    s = min_jerk((t - t[0]) / duration)[:, None]
    d = np.asarray(start, dtype=float) + s * (goals[k] - np.asarray(start, dtype=float))
    late = t - t[0] >= duration
    d[late] = goals[late]
    return d


def time_within(t, dist, tol=WITHIN_M):
    """First time (s from ``t[0]``) from which ``dist`` stays below ``tol``; None if never."""
    outside = np.flatnonzero(np.asarray(dist) >= tol)
    if outside.size == 0:
        return 0.0
    k = outside[-1] + 1
    return None if k >= len(t) else float(t[k] - t[0])


def approach_direction(local_path, local_goal, demo_distance, fraction=APPROACH_FRACTION):
    """Return the unit approach direction (3,) of a local path (n, 3), or None if it never comes close."""
    p = np.asarray(local_path, dtype=float)[:, :3]
    g = np.asarray(local_goal, dtype=float)[:3]
    near = np.flatnonzero(np.linalg.norm(p - g, axis=1) <= fraction * demo_distance)
    if near.size == 0:
        return None
    d = g - p[near[0]]
    n = np.linalg.norm(d)
    return None if n < 1e-9 else d / n


def angle_deg(u, v):
    """Angle (deg) between two vectors; None if either is None."""
    if u is None or v is None:
        return None
    c = float(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v)))
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def quat_angle_deg(qa, qb):
    """Rotation angle (deg) between unit quaternions (..., 4)."""
    d = np.abs(np.sum(np.asarray(qa) * np.asarray(qb), axis=-1))
    return np.degrees(2.0 * np.arccos(np.clip(d, 0.0, 1.0)))


def cycle_count(t, x):
    """Fractional number of cycles of ``x(t)`` (n,) over ``t``'s span (see the definitions)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float) - np.mean(x)
    k = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    if k.size < 2:
        return float(k.size)
    crossings = t[k] - x[k] * (t[k + 1] - t[k]) / (x[k + 1] - x[k])
    frequency = (k.size - 1) / (crossings[-1] - crossings[0])
    return float(frequency * (t[-1] - t[0]))


def amplitude(points):
    """RMS distance (m) of points (n, d) from their mean."""
    p = np.asarray(points, dtype=float)
    return float(np.sqrt(np.mean(np.sum((p - p.mean(axis=0)) ** 2, axis=1))))


def sphere_distance(points, center, radius):
    """Distances (n,) of points (n, 3) from the surface of a sphere."""
    return np.abs(np.linalg.norm(np.asarray(points)[:, :3] - center, axis=1) - radius)


def normal_error_deg(poses, center, axis=(0.0, 0.0, 1.0)):
    """Angles (n,) between each pose's local ``axis`` and the sphere's normal at its position."""
    poses = np.asarray(poses, dtype=float)
    a = quat.rotate(poses[:, 3:], np.broadcast_to(np.asarray(axis, dtype=float), (len(poses), 3)))
    n = poses[:, :3] - center
    c = np.sum(a * n, axis=1) / (np.linalg.norm(a, axis=1) * np.linalg.norm(n, axis=1))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def chord_profile(path):
    """
    Each point of a path (n, 3) in chord coordinates (n, 2).

    Progress along its start-end chord and distance from it, both over the chord's length.

    Invariant to rotating, translating and uniformly scaling the path: the shape of a
    point-to-point motion as the paper's Fig. 2 compares it.
    """
    p = np.asarray(path, dtype=float)[:, :3]
    a, b = p[0], p[-1]
    L = np.linalg.norm(b - a)
    u = (b - a) / L
    rel = p - a
    along = rel @ u
    lateral = np.linalg.norm(rel - np.outer(along, u), axis=1)
    return np.stack([along, lateral], axis=1) / L


def shape_error(path, reference):
    """RMS difference of the chord profiles of two time-aligned paths (fraction of the chord)."""
    d = chord_profile(path) - chord_profile(reference)
    return float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
