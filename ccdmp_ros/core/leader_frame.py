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
How the follower hangs on the leader: the frame the follower's primitive runs in.

The paper composes the follower's local pose with the leader's full pose (Eq. 5,
``x_F = T_L x_F^L``). On a real partner that is not always what the task means: the orientation of
a handed object or of a person's hand is tracked with noise and turns for reasons of its own, and at
a lever arm of 0.5-1 m a few degrees of it swing the follower through centimetres. The *leader
frame* ``T_A`` that the follower's primitive is composed with is therefore a choice per model
(:data:`ATTACHMENTS`):

* ``"pose"`` (the paper, default): ``T_A = T_L``. The follower keeps its shape in the leader's
  full frame: wiping a surface that tilts and turns, a docking that must come in along the palm.
* ``"heading"``: the leader's position and its rotation about the world's vertical ``z`` only (the
  twist part of the swing-twist decomposition, ``q_A = normalize(0, 0, q_z, q_w)``). For a partner
  that walks or turns on a floor (a tray carried round a table) whose tilts are not part of the task.
* ``"position"``: the leader's position with the world's axes, ``q_A = 1``. For a handed object or
  a hand whose orientation does not say from where it is approached (a person reaching out holds an
  object at any angle; the receiver's hand comes from the receiver's side of the room).

The leader's orientation may also be low-passed before it becomes the follower's frame
(``orientation_cutoff_hz``): a first-order filter of cut-off ``f_c``, causal and the same offline and
online, on the unit sphere::

    q_A <- exp(a log(q q_A^-1)) q_A,    a = 1 - exp(-2 pi f_c dt)

It removes tracking noise and tremor above ``f_c`` and delays the follower's frame by about
``1 / (2 pi f_c)`` (0.16 s at 1 Hz): a leader that turns quickly drags its follower behind. Positions
are never filtered (the follower must stay with where the leader is).

The frame's twist (what the follower's velocity is composed with) is the leader's linear velocity
with the frame's angular velocity: the leader's for ``"pose"``, its vertical component for
``"heading"`` (exact for turns about the vertical), zero for ``"position"``, and the filtered
orientation's rate when filtered.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError

__all__ = ["LeaderFrame", "ATTACHMENTS", "POSE", "HEADING", "POSITION", "MAX_CUTOFF_HZ", "FOLLOWER_ENDS"]

POSE = "pose"
HEADING = "heading"
POSITION = "position"
#: The ways a follower can hang on its leader (see the module docstring).
ATTACHMENTS = (POSE, HEADING, POSITION)
#: Where a discrete follower's local motion in this frame ends (:func:`ccdmp_ros.core.learning.learn_ccdmp`):
#: where it comes to rest, where it comes closest to the leader, or the clip's end. Here, with the other
#: choices of how a follower relates to its leader, so that the nodes and the command line name them
#: without importing the learning (scipy: 1.4 s of a learner's start-up).
FOLLOWER_ENDS = ("rest", "closest", "clip")
#: Highest accepted cut-off of the orientation filter (Hz); above it the filter does nothing at
#: the rates a leader is tracked at.
MAX_CUTOFF_HZ = 1000.0


def _heading(qx: float, qy: float, qz: float, qw: float, last: tuple[float, float, float, float]
             ) -> tuple[float, float, float, float]:
    """Return the rotation about ``z`` of ``q`` (its swing-twist twist); ``last`` where it is undefined."""
    n = math.hypot(qz, qw)
    if n < 1e-9:
        return last
    return (0.0, 0.0, qz / n, qw / n)


class LeaderFrame:
    """
    The frame a follower's primitive runs in, made from its leader's pose (see the module docstring).

    Parameters
    ----------
    attachment : {"pose", "heading", "position"}
        How the follower hangs on the leader.
    orientation_cutoff_hz : float, optional
        Cut-off of the first-order low-pass of the leader's orientation (Hz); None: not filtered.

    """

    def __init__(self, attachment: str = POSE, orientation_cutoff_hz: float | None = None) -> None:
        if attachment not in ATTACHMENTS:
            raise CCDMPError(f"leader attachment {attachment!r} is not one of {', '.join(ATTACHMENTS)}")
        if orientation_cutoff_hz is not None:
            fc = orientation_cutoff_hz
            if (isinstance(fc, bool) or not isinstance(fc, (int, float)) or not math.isfinite(fc)
                    or not 0 < fc <= MAX_CUTOFF_HZ):
                raise CCDMPError(f"leader orientation cut-off must be a number of Hz in (0, {MAX_CUTOFF_HZ:g}], "
                                 f"got {fc!r}")
            fc = float(fc)
        else:
            fc = None
        self.attachment = attachment
        self.orientation_cutoff_hz = fc
        #: True when the frame is the leader's own pose (nothing to compute).
        self.is_identity = attachment == POSE and fc is None
        self._omega_c = None if fc is None else 2.0 * math.pi * fc
        self._q = (0.0, 0.0, 0.0, 1.0)  # the frame's orientation so far (the filter's state)
        self._t = None

    def to_dict(self) -> dict:
        """Return the model file's ``leader_frame`` mapping."""
        return {"attachment": self.attachment, "orientation_cutoff_hz": self.orientation_cutoff_hz}

    def __repr__(self) -> str:
        return f"LeaderFrame({self.attachment!r}, orientation_cutoff_hz={self.orientation_cutoff_hz!r})"

    # ------------------------------------------------------------------ online
    def reset(self, t: float, pose) -> None:
        """Start the filter at time ``t`` (s) on the leader's pose (7,): the frame starts unfiltered there."""
        self._t = float(t)
        self._q = self._raw_orientation(pose[3], pose[4], pose[5], pose[6], (0.0, 0.0, 0.0, 1.0))

    def _raw_orientation(self, qx, qy, qz, qw, last):
        if self.attachment == POSE:
            return (qx, qy, qz, qw)
        if self.attachment == HEADING:
            return _heading(qx, qy, qz, qw, last)
        return (0.0, 0.0, 0.0, 1.0)

    def update(self, t: float, pose, twist) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """
        Return the frame's pose (7-tuple) and twist (6-tuple) at ``t`` from the leader's pose and twist there.

        Times must not go back; the first call after :meth:`reset` may be at the reset's time.
        """
        x, y, z, qx, qy, qz, qw = pose
        vx, vy, vz, wx, wy, wz = twist
        target = self._raw_orientation(qx, qy, qz, qw, self._q)
        if self._omega_c is None:
            self._q = target
            if self.attachment == POSE:
                return (x, y, z, qx, qy, qz, qw), (vx, vy, vz, wx, wy, wz)
            w = (0.0, 0.0, wz) if self.attachment == HEADING else (0.0, 0.0, 0.0)
            return (x, y, z) + target, (vx, vy, vz) + w
        dt = 0.0 if self._t is None else t - self._t
        self._t = t
        a = 1.0 - math.exp(-self._omega_c * dt) if dt > 0 else 0.0
        px, py, pz, pw = self._q
        # q <- exp(a r) q with r = log(target q^-1), the world-frame rotation from q to the target
        rx, ry, rz = quat.log_relative_scalar(*target, px, py, pz, pw)
        if a > 0.0:
            self._q = quat.exp_mul_scalar(a * rx, a * ry, a * rz, px, py, pz, pw)
        # the first-order system's rate, d q / dt = omega_c r (world frame)
        k = self._omega_c
        return (x, y, z) + self._q, (vx, vy, vz, k * rx, k * ry, k * rz)

    # ------------------------------------------------------------------ offline
    def frames(self, t: ArrayLike, poses: ArrayLike) -> NDArray[np.float64]:
        """
        Return the frame's poses (n, 7) along the leader's poses (n, 7) at times ``t`` (n,), as :meth:`update`.

        The filter starts on the first pose (as after :meth:`reset`).
        """
        t = np.asarray(t, dtype=float)
        p = np.asarray(poses, dtype=float)
        if self.is_identity:
            return p.copy()
        out = p.copy()
        q = p[:, 3:]
        if self.attachment == POSITION:
            out[:, 3:] = (0.0, 0.0, 0.0, 1.0)
        elif self.attachment == HEADING:
            twist = np.zeros_like(q)
            twist[:, 2:] = q[:, 2:]
            n = np.hypot(q[:, 2], q[:, 3])
            bad = n < 1e-9
            twist[~bad] /= n[~bad, None]
            # where the heading is undefined (upside down), the last defined one holds
            last = np.array([0.0, 0.0, 0.0, 1.0])
            for i in np.flatnonzero(bad):
                twist[i] = twist[i - 1] if i > 0 else last
            out[:, 3:] = twist
        if self._omega_c is not None and self.attachment != POSITION:
            target = quat.make_continuous(out[:, 3:])
            filtered = np.empty_like(target)
            filtered[0] = target[0]
            a = 1.0 - np.exp(-self._omega_c * np.diff(t))
            for i in range(1, len(t)):
                prev = filtered[i - 1]
                r = quat.log(quat.multiply(target[i], quat.conjugate(prev)))
                filtered[i] = quat.multiply(quat.exp(a[i - 1] * r), prev)
            out[:, 3:] = quat.make_continuous(filtered)
        return out
