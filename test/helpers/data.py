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
Demonstrations and files the tests write: handovers, a wiping motion, pose CSVs, a YAML bomb.

The handover of the node tests (:func:`handover_demo`: a partner hand that moves and turns, a robot
hand that meets it at :data:`HANDOVER_OFFSET`), the turning handover and the wiping motion of the
command-line tests (:func:`handover`, :func:`wiping`), and the writers and readers of their files.
"""

from __future__ import annotations

import csv

import numpy as np

from ccdmp_ros.core import quaternion as quat

#: The robot hand's handover pose in the partner hand's frame: 12 cm in front of the hand,
#: 2 cm above, facing it (turned by 180 degrees about z).
HANDOVER_OFFSET = np.array([0.12, 0.0, 0.02, 0.0, 0.0, 1.0, 0.0])


def yaw_quat(a: float) -> np.ndarray:
    """Quaternion (x, y, z, w) of a rotation by ``a`` rad about z."""
    return np.array([0.0, 0.0, np.sin(a / 2), np.cos(a / 2)])


def compose(frame: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Global pose of ``local`` (7,) given in the frame with global pose ``frame`` (7,)."""
    return np.concatenate([frame[:3] + quat.rotate(frame[3:], local[:3]),
                           quat.multiply(frame[3:], local[3:])])


def min_jerk(s):
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on [0, 1] (clipped)."""
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def partner_motion(t, duration, p0, p1, yaw0, yaw1):
    """Partner hand poses (n, 7) along a minimum-jerk move from (p0, yaw0) to (p1, yaw1)."""
    s = min_jerk(np.asarray(t) / duration)[:, None]
    pos = np.asarray(p0) + s * (np.asarray(p1) - np.asarray(p0))
    yaw = yaw0 + s[:, 0] * (yaw1 - yaw0)
    return np.hstack([pos, np.array([yaw_quat(a) for a in yaw])])


def handover_demo(duration: float = 2.0, rate_hz: float = 100.0):
    """
    Return a handover demonstration: partner hand moving and turning, robot hand meeting it.

    Returns
    -------
    t : ndarray (n,)
    leader : ndarray (n, 7)
        Partner hand from (0.9, 0.4, 1.0), yaw 0 to (0.6, 0.0, 1.1), yaw 30 degrees.
    follower : ndarray (n, 7)
        Robot hand from (0.1, -0.1, 0.9), yaw 0, along a minimum-jerk path to the handover pose
        (the partner hand's end pose composed with :data:`HANDOVER_OFFSET`).

    """
    n = int(round(duration * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    leader = partner_motion(t, duration, (0.9, 0.4, 1.0), (0.6, 0.0, 1.1), 0.0, np.radians(30))
    end = compose(leader[-1], HANDOVER_OFFSET)
    end_yaw = 2 * np.arctan2(end[5], end[6])
    s = min_jerk(t / duration)[:, None]
    start = np.array([0.1, -0.1, 0.9])
    pos = start + s * (end[:3] - start)
    yaw = s[:, 0] * end_yaw
    follower = np.hstack([pos, np.array([yaw_quat(a) for a in yaw])])
    return t, leader, follower


def learn_handover_model_file(path, n_basis: int = 30) -> str:
    """Learn a discrete-discrete model from :func:`handover_demo` into the model file ``path``; return its path."""
    from ccdmp_ros.io import jobs

    t, leader, follower = handover_demo()
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), n_basis=n_basis,
                       output=str(path))
    return str(path)


def write_handover_bag(path, duration: float = 2.0, rate_hz: float = 100.0):
    """Write :func:`handover_demo` as /partner/pose and /robot/pose into a new bag ``path``."""
    from ccdmp_ros.io.bags import write_pose_bag

    t, leader, follower = handover_demo(duration, rate_hz)
    write_pose_bag(path, {"/partner/pose": (t, leader, "world"),
                          "/robot/pose": (t, follower, "world")})
    return path


def angle_between(q1, q2) -> float:
    """Rotation angle (rad) between two unit quaternions."""
    d = abs(float(np.dot(q1, q2)))
    return 2.0 * np.arccos(min(1.0, d))


BOMB_LEVELS = 9  # 9 ** 9 = 387 million strings from 570 bytes


def bomb_text(target: str = "levels") -> str:
    """Return a billion-laughs model file: ``target`` is an alias that expands to 9 ** 9 strings."""
    lines = ["format: ccdmp_ros/model", "a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, BOMB_LEVELS):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    lines.append("version: 1" if target != "version" else f"version: *a{BOMB_LEVELS - 1}")
    if target != "version":
        lines.append(f"{target}: *a{BOMB_LEVELS - 1}")
    return "\n".join(lines) + "\n"


def handover(T=3.0, fs=100):
    """
    Return a handover whose leader moves and turns and whose follower's local pose changes with it.

    Returns
    -------
    t : ndarray (n,)
    leader, follower : ndarray (n, 7)
        Global poses.
    local : ndarray (n, 7)
        The follower in the leader's frame.

    """
    t = np.linspace(0.0, T, int(T * fs) + 1)
    s = t / T
    lead = np.hstack([np.array([0.6, 0.0, 0.3]) + np.outer(min_jerk(s), [0.1, 0.2, 0.05]),
                      quat.exp(np.outer(min_jerk(s), [0.0, 0.2, 0.5]))])
    loc = np.hstack([np.array([-0.4, 0.1, -0.1]) + np.outer(min_jerk(s), [0.35, -0.1, 0.1]),
                     quat.exp(np.outer(1 - min_jerk(s), [0.3, 0.0, 0.1]))])
    fol = np.hstack([lead[:, :3] + quat.rotate(lead[:, 3:], loc[:, :3]), quat.multiply(lead[:, 3:], loc[:, 3:])])
    return t, lead, fol, loc


def wiping(T=12.0, fs=500, f=1.2):
    """Return ``(t, poses)``: a wiping motion at ``f`` Hz on a minimum-jerk drift, orientation fixed."""
    t = np.linspace(0.0, T, int(T * fs) + 1)
    s = t / T
    w = 2 * np.pi * f * t
    p = (np.array([0.3, -0.2, 0.4]) + np.outer(min_jerk(s), [0.5, 0.3, 0.0])
         + np.column_stack([0.04 * np.sin(w), 0.02 * np.sin(2 * w), 0 * w]))
    return t, np.hstack([p, np.tile([0, 0, 0, 1.0], (t.size, 1))])


def write_csv(path, t, poses, header=("t", "x", "y", "z", "qx", "qy", "qz", "qw")):
    """Write a pose CSV (``t`` and the poses' columns, full precision); return its path as a string."""
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for tt, p in zip(t, poses):
            w.writerow([repr(float(tt))] + [repr(float(v)) for v in p])
    return str(path)


def read_out(path):
    """Read a ``ccdmp rollout`` CSV: ``(t, follower, leader)``."""
    data = np.genfromtxt(path, delimiter=",", names=True)
    t = data["t"]
    fol = np.column_stack([data[c] for c in ("x", "y", "z", "qx", "qy", "qz", "qw")])
    lead = np.column_stack([data["leader_" + c] for c in ("x", "y", "z", "qx", "qy", "qz", "qw")])
    return t, fol, lead


def random_poses(n, seed=0):
    """Return ``n`` random poses (n, 7): normal positions, uniformly random unit quaternions (seeded)."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return np.hstack([rng.normal(size=(n, 3)), q])
