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
Generated demonstrations for the experiments: nothing here was recorded from a person.

Every demonstration is built from closed-form motions (minimum-jerk profiles, circles,
figure-eights, arcs on a sphere), then sampled the way a tracker delivers data: at uneven
timestamps (each period jittered by up to :data:`STAMP_JITTER` of itself) with Gaussian
position noise of :data:`NOISE_M` and orientation noise of :data:`NOISE_RAD`, from a seeded
generator so that every run of ``make experiments`` sees the same samples. :func:`describe`
states exactly what was generated, for the results page.
"""
import numpy as np

from ccdmp_ros.core import quaternion as quat

#: Position noise (standard deviation, m) added to every generated sample.
NOISE_M = 3e-4
#: Orientation noise (standard deviation of a random rotation vector, rad): 0.03 degrees.
NOISE_RAD = 5e-4
#: Largest jitter of a sampling period, as a fraction of the nominal period.
STAMP_JITTER = 0.3
#: Nominal sampling rate of the generated demonstrations (Hz).
RATE_HZ = 100.0
SEED = 6


def describe():
    """One sentence stating how the demonstrations were generated (for the results page)."""
    return (f"All demonstrations are generated, not recorded: closed-form motions (minimum-jerk "
            f"profiles, circles, figure-eights, arcs on a sphere) sampled at {RATE_HZ:g} Hz nominal "
            f"with each period jittered by up to {100 * STAMP_JITTER:g} % (uneven stamps), plus "
            f"Gaussian noise of {1e3 * NOISE_M:g} mm on positions and "
            f"{np.degrees(NOISE_RAD):.2f} deg on orientations (seeded: seed {SEED}).")


def rng(offset=0):
    """Return the experiments' random generator (seed :data:`SEED` + ``offset``)."""
    return np.random.default_rng(SEED + offset)


def min_jerk(s):
    """Minimum-jerk profile ``10 s^3 - 15 s^4 + 6 s^5`` of progress ``s`` (clipped to [0, 1])."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def min_jerk_path(t, start, goal, duration, t_start=0.0):
    """Positions (n, 3) of a straight minimum-jerk motion from ``start`` to ``goal``."""
    s = min_jerk((np.asarray(t, dtype=float) - t_start) / duration)
    start = np.asarray(start, dtype=float)
    return start + s[:, None] * (np.asarray(goal, dtype=float) - start)


def uneven_times(duration, generator, rate_hz=RATE_HZ, jitter=STAMP_JITTER):
    """Strictly increasing stamps from 0 to ``duration`` (s), periods jittered by ``jitter``."""
    n = int(round(duration * rate_hz))
    periods = (1.0 + jitter * generator.uniform(-1.0, 1.0, n)) / rate_hz
    t = np.concatenate([[0.0], np.cumsum(periods)])
    return t * (duration / t[-1])


def noisy(poses, generator, noise_m=NOISE_M, noise_rad=NOISE_RAD):
    """Poses (n, 7) with Gaussian position noise and small random rotations added."""
    out = np.array(poses, dtype=float)
    out[:, :3] += generator.normal(0.0, noise_m, (len(out), 3))
    out[:, 3:] = quat.multiply(quat.exp(generator.normal(0.0, noise_rad, (len(out), 3))), out[:, 3:])
    return out


def yaw_quat(yaw):
    """Quaternions (..., 4) of rotations by ``yaw`` (rad) about the world z axis."""
    yaw = np.asarray(yaw, dtype=float)
    z = np.zeros_like(yaw)
    return np.stack([z, z, np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1)


def poses(positions, orientation=(0.0, 0.0, 0.0, 1.0)):
    """Poses (n, 7) from positions (n, 3) and one orientation (4,) or one per sample (n, 4)."""
    positions = np.asarray(positions, dtype=float)
    q = np.broadcast_to(np.asarray(orientation, dtype=float), (len(positions), 4))
    return np.hstack([positions, q])


def sampled(duration, make, offset):
    """``(t, poses)`` of ``make(t)`` at uneven stamps with noise; ``offset`` picks the seed."""
    g = rng(offset)
    t = uneven_times(duration, g)
    return t, noisy(make(t), g)
