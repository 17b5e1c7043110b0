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
Clips like tracked handovers: cut out of a motion, so that they start and end moving, with tracking noise.

A tracker's recording of a handover starts while the receiver's hand already moves and ends while
it still does (the dynamic handover dataset: about 1 m/s at both ends, 30 Hz, a few mm of noise).
:func:`moving_reach` is the middle of a minimum-jerk reach, :func:`moving_handover` a leader (the
handed object, from rest to moving) and a follower (the hand, moving at both ends) of such clips.
"""

from __future__ import annotations

import numpy as np


#: Share of the reach's progress cut off at each end: its velocity there is 30 a^2 (1 - a)^2 = 1.05
#: times the reach's mean velocity.
CUT = 0.25


def _min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def moving_reach(duration: float = 2.0, rate_hz: float = 30.0, speed: float = 1.0,
                 start=(1.2, -0.9, 0.9), direction=(-1.0, 0.6, 0.2), bend_m: float = 0.2,
                 noise_m: float = 0.0, rng: np.random.Generator | None = None, cut: tuple = (CUT, CUT)):
    """
    Return ``(t, positions)`` (n,), (n, 3): the middle of a minimum-jerk reach, moving at ``speed`` (m/s) at both ends.

    The reach runs along ``direction`` with a sideways bend of ``bend_m`` (a half sine over the
    clip); ``cut`` is the share of its progress cut off at the start and the end (0: that end is
    at rest). ``noise_m``: Gaussian noise per axis (m), like a tracker's.
    """
    a, b = cut
    n = int(round(duration * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    full = duration / (1.0 - a - b)  # the whole reach's duration
    mid = a if a > 0 else b
    length = speed * full / (30.0 * mid * mid * (1.0 - mid) ** 2)  # its velocity at the cut is `speed`
    e = np.asarray(direction, dtype=float)
    e /= np.linalg.norm(e)
    side = np.cross(e, [0.0, 0.0, 1.0])
    side = side / np.linalg.norm(side) if np.linalg.norm(side) > 1e-9 else np.array([0.0, 1.0, 0.0])
    s = a + (1.0 - a - b) * t / duration
    p = (np.asarray(start, dtype=float) + length * np.outer(_min_jerk(s) - _min_jerk(a), e)
         + bend_m * np.outer(np.sin(np.pi * t / duration), side))
    if noise_m > 0:
        rng = rng or np.random.default_rng(0)
        p = p + rng.normal(0.0, noise_m, p.shape)
    return t, p


def moving_handover(duration: float = 2.0, rate_hz: float = 30.0, noise_m: float = 0.002, seed: int = 0):
    """
    Return ``(t, leader, follower)``: poses (n, 7) of a handover clip as a tracker records it.

    The leader (the handed object) starts at rest and ends moving at 1 m/s while it turns by 40
    degrees about z; the follower (the receiver's hand, identity orientation as a hand keypoint
    has none) moves at 1 m/s at both ends, from 1.6 m away to 0.1 m of the object.
    """
    rng = np.random.default_rng(seed)
    _, lead = moving_reach(duration, rate_hz, 1.0, start=(0.4, 0.3, 1.0), direction=(0.8, -0.5, 0.1),
                           bend_m=0.05, cut=(0.0, CUT))
    t, hand = moving_reach(duration, rate_hz, 1.0, direction=(-1.0, 0.3, 0.15), bend_m=0.15)
    hand += lead[-1] + [0.1, 0.0, 0.0] - hand[-1]  # it ends 10 cm from the object
    if noise_m > 0:
        lead = lead + rng.normal(0.0, noise_m, lead.shape)
        hand = hand + rng.normal(0.0, noise_m, hand.shape)
    yaw = np.radians(40.0) * _min_jerk(t / duration)
    leader = np.hstack([lead, np.column_stack([0 * yaw, 0 * yaw, np.sin(yaw / 2), np.cos(yaw / 2)])])
    follower = np.hstack([hand, np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))])
    return t, leader, follower


#: The environment variable naming a folder of the dynamic handover dataset's ``motion_normal_*.pkl``
#: (no licence: never copied into the repository; the tests that read it skip without it).
DYNAMIC_HANDOVER_ENV = "CCDMP_DYNAMIC_HANDOVER_DIR"
#: ZED body-34 keypoint of the right hand.
RIGHT_HAND = 15


def dynamic_handover_clip(path, rate_hz: float = 30.0):
    """
    Return ``(t, leader, follower)`` of one dynamic handover pickle: the handed object and the receiver's right hand.

    The pickle is read with :func:`ccdmp_ros.io.safe_pickle.load_numpy_pickle`. The leader is the object
    (``pose_object`` and ``quat_object``, w first in the file), the follower the right hand (position only,
    identity orientation), median-filtered over 5 samples against the tracker's one-frame jumps.
    """
    from scipy.signal import medfilt

    from ccdmp_ros.io.safe_pickle import load_numpy_pickle

    d = load_numpy_pickle(path)
    hand = np.asarray(d["pose_receiver"], dtype=float)[:, RIGHT_HAND, :]
    hand = np.column_stack([medfilt(hand[:, k], 5) for k in range(3)])[2:-2]
    obj = np.asarray(d["pose_object"], dtype=float)[2:-2]
    q = np.asarray(d["quat_object"], dtype=float)[2:-2][:, [1, 2, 3, 0]]
    t = np.arange(hand.shape[0]) / rate_hz
    return t, np.hstack([obj, q]), np.hstack([hand, np.tile([0.0, 0.0, 0.0, 1.0], (hand.shape[0], 1))])
