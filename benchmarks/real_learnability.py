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
Share of real handovers that ``ccdmp learn`` turns into models the loader runs.

Run: ``.venv/bin/python benchmarks/real_learnability.py [DIR] [--n 60] [--seed 0] [--basis 30]``
with ``DIR`` (default ``$CCDMP_DYNAMIC_HANDOVER_DIR``) a folder of the dynamic handover dataset's
``motion_normal_*.pkl`` (30 Hz; nothing of it is copied or written anywhere but a temporary
folder). Each clip is learned discrete-discrete with :func:`ccdmp_ros.io.jobs.learn_to_file`:
the leader is the handed object (position and quaternion, w first in the file), the follower
the receiver's right hand (ZED body-34 keypoint 15, position only, identity orientation),
median-filtered over 5 samples against the tracker's one-frame jumps. Every saved file is loaded
back with :func:`ccdmp_ros.io.model_file.load_model`. Prints the counts (refused at learn, saved
but refused at load, runnable), the refusals' reasons, the runnable models' reproduction RMSE
and the largest reach of a forcing term (``max |f(u)| / K`` along the phase). Nothing is asserted.
"""
from __future__ import annotations

import argparse
import collections
import glob
import os
import re
import sys
import tempfile

import numpy as np
from scipy.signal import medfilt

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io.jobs import learn_to_file
from ccdmp_ros.io.model_file import load_model
from ccdmp_ros.io.safe_pickle import load_numpy_pickle

RATE_HZ = 30.0
RIGHT_HAND = 15


def handover_clip(path: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return ``t`` (n,), the leader's (object) and the follower's (right hand) poses (n, 7) of one pickle."""
    d = load_numpy_pickle(path)
    obj = np.asarray(d["pose_object"], dtype=float)
    q = np.asarray(d["quat_object"], dtype=float)[:, [1, 2, 3, 0]]  # w first in the file -> x, y, z, w
    hand = np.asarray(d["pose_receiver"], dtype=float)[:, RIGHT_HAND, :]
    hand = np.column_stack([medfilt(hand[:, k], 5) for k in range(3)])[2:-2]
    obj, q = obj[2:-2], q[2:-2]
    t = np.arange(hand.shape[0]) / RATE_HZ
    leader = np.hstack([obj, q])
    follower = np.hstack([hand, np.tile([0.0, 0.0, 0.0, 1.0], (hand.shape[0], 1))])
    return t, leader, follower


def largest_reach(model) -> float:
    """Return the largest ``|f(u)| / K`` (m or rad) of a model's primitives along their phase."""
    out = 0.0
    for lv in model.levels:
        if lv.primitive is None:
            continue
        p = lv.primitive.primitive
        s = np.linspace(0.0, 1.2, 2401)
        out = max(out, float(np.max(np.abs(p._table_values(s)))) / p.K)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("dir", nargs="?", default=os.environ.get("CCDMP_DYNAMIC_HANDOVER_DIR"))
    ap.add_argument("--n", type=int, default=60, help="clips drawn (seeded) from motion_normal_*.pkl")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--basis", type=int, default=30)
    ap.add_argument("--verbose", action="store_true", help="one line per clip")
    args = ap.parse_args(argv)
    if not args.dir:
        ap.error("give the dataset folder or set CCDMP_DYNAMIC_HANDOVER_DIR")
    files = sorted(glob.glob(os.path.join(args.dir, "motion_normal_*.pkl")))
    if not files:
        ap.error(f"no motion_normal_*.pkl in {args.dir}")
    rng = np.random.default_rng(args.seed)
    chosen = [files[i] for i in sorted(rng.choice(len(files), size=min(args.n, len(files)), replace=False))]
    counts = collections.Counter()
    reasons = collections.Counter()
    rmse, reach, notes = [], [], collections.Counter()
    with tempfile.TemporaryDirectory() as tmp:
        for k, path in enumerate(chosen):
            t, leader, follower = handover_clip(path)
            out = os.path.join(tmp, f"m{k}.yaml")
            try:
                result = learn_to_file("discrete-discrete", (t, follower), (t, leader), n_basis=args.basis,
                                       output=out)
            except CCDMPError as exc:
                counts["refused at learn"] += 1
                reasons["learn: " + re.sub(r"[-\d.]+", "#", str(exc))[:90]] += 1
                if args.verbose:
                    print(f"{os.path.basename(path)}: learn: {exc}")
                continue
            for key in ("leader_primitive",):
                if key in result:
                    notes[f"{key}: {str(result[key]).split(':')[0]}"] += 1
            try:
                model = load_model(out)
            except CCDMPError as exc:
                counts["saved, refused at load"] += 1
                reasons["load: " + re.sub(r"[-\d.]+", "#", str(exc).split(": ", 1)[1])[:90]] += 1
                if args.verbose:
                    print(f"{os.path.basename(path)}: load: {exc}")
                continue
            counts["runnable"] += 1
            rmse.append(result["rmse_m"])
            reach.append(largest_reach(model))
            if args.verbose:
                print(f"{os.path.basename(path)}: ok, rmse {result['rmse_m'] * 1000:.1f} mm, reach {reach[-1]:.2f}")
    n = len(chosen)
    print(f"{n} clips of {args.dir} (seed {args.seed}), {args.basis} basis functions, discrete-discrete")
    for key in ("runnable", "saved, refused at load", "refused at learn"):
        print(f"  {key}: {counts[key]} ({100.0 * counts[key] / n:.0f} %)")
    for key, c in notes.most_common():
        print(f"  note {key}: {c}")
    for key, c in reasons.most_common():
        print(f"  {c:3d} x {key}")
    if rmse:
        print(f"  runnable: follower RMSE median {np.median(rmse) * 1000:.1f} mm, max {max(rmse) * 1000:.1f} mm; "
              f"largest reach median {np.median(reach):.2f}, max {max(reach):.2f} m or rad")
    return 0


if __name__ == "__main__":
    sys.exit(main())
