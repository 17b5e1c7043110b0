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
The demo's scenario: the handover demonstration, the new partner motion, names and timings.

Everything here is generated in closed form (minimum-jerk profiles, constant drifts); nothing was
recorded from a person.
"""
import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.poses import compose

#: Rate of the demonstration's samples, of the partner stream and of the nodes (Hz).
RATE_HZ = 100.0
#: Length of the demonstration (s).
DEMO_DURATION_S = 3.0
#: The new partner motion: main move, total streaming time (the drift goes on to the end).
RUN_MOVE_S = 3.5
RUN_DURATION_S = 5.0
#: Partner stream held at its start pose before the run starts (tracker output flowing).
HOLD_S = 0.5
#: After the partner stops, goals keep following its last pose; collected for this long.
TAIL_S = 0.3

#: Robot hand's handover pose in the partner hand's frame (x: palm normal): 8 cm in front of the
#: palm, turned by 180 deg about z so that the two hands face each other.
HANDOVER_OFFSET = np.array([0.08, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0])

PARTNER_TOPIC = "/partner/pose"
ROBOT_TOPIC = "/robot/pose"
LEADER_TOPIC = "/ccdmp/leader_pose"
GOAL_TOPIC = "/ccdmp/follower_goal"
FRAME = "world"


def _yaw_quat(yaw) -> np.ndarray:
    yaw = np.asarray(yaw, dtype=float)
    z = np.zeros_like(yaw)
    return np.stack([z, z, np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1)


def _min_jerk(s):
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def demonstration(duration: float = DEMO_DURATION_S, rate_hz: float = RATE_HZ):
    """
    Return the handover demonstration.

    Returns
    -------
    t : ndarray (n,)
        Seconds from 0.
    partner : ndarray (n, 7)
        Partner hand: from (1.05, 0.35, 0.95), yaw 195 deg, along a minimum-jerk path to the
        meeting point (0.65, 0.05, 1.05), yaw 170 deg (a 25 deg turn); its x axis is the palm's
        normal, pointing at the robot.
    robot : ndarray (n, 7)
        Robot hand: from (0.25, -0.15, 0.85), yaw 0 (in front of the partner's palm), along a
        minimum-jerk path (orientation by slerp) to the handover pose
        ``compose(partner[-1], HANDOVER_OFFSET)``.

    """
    n = int(round(duration * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    s = _min_jerk(t / duration)
    p0, p1 = np.array([1.05, 0.35, 0.95]), np.array([0.65, 0.05, 1.05])
    yaw0, yaw1 = np.radians(195.0), np.radians(170.0)
    partner = np.hstack([p0 + s[:, None] * (p1 - p0), _yaw_quat(yaw0 + s * (yaw1 - yaw0))])
    end = compose(partner[-1], HANDOVER_OFFSET)
    r0 = np.array([0.25, -0.15, 0.85, 0.0, 0.0, 0.0, 1.0])
    pos = r0[:3] + s[:, None] * (end[:3] - r0[:3])
    ori = quat.slerp(s, np.array([0.0, 1.0]), np.vstack([r0[3:], end[3:]]))
    robot = np.hstack([pos, ori])
    return t, partner, robot


def partner_motion(t) -> np.ndarray:
    """
    Return the new partner motion (not in the demonstration) at times ``t`` (s from its start).

    From (1.0, -0.30, 1.0), yaw 150 deg, a minimum-jerk move over :data:`RUN_MOVE_S` to
    (0.70, 0.20, 1.15), yaw 185 deg, plus a slow drift (2 cm/s sideways, 1 cm/s up,
    3 deg/s yaw) that never stops: the hand is still moving slowly when the run ends.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    s = _min_jerk(t / RUN_MOVE_S)[:, None]
    p0, p1 = np.array([1.0, -0.30, 1.0]), np.array([0.70, 0.20, 1.15])
    drift = np.array([0.0, 0.02, 0.01])
    pos = p0 + s * (p1 - p0) + t[:, None] * drift
    yaw = np.radians(150.0) + s[:, 0] * np.radians(35.0) + t * np.radians(3.0)
    return np.hstack([pos, _yaw_quat(yaw)])


def run_times(rate_hz: float = RATE_HZ) -> np.ndarray:
    """Return the times (s from the run's start) of the partner stream's samples over :data:`RUN_DURATION_S`."""
    return np.arange(int(round(RUN_DURATION_S * rate_hz)) + 1) * (1.0 / rate_hz)
