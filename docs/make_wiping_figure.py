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
Regenerate docs/wiping.png: the paper's Fig. 6 with this library (run from the repo root).

One wiping demonstration (a discrete path with a periodic pattern on top) is decomposed and
learned as a discrete-periodic CCDMP, then run with a new leader goal, triple amplitude and
temporal factor ratios 0.5 and 3.
"""
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ccdmp_ros.core.learning import learn_ccdmp  # noqa: E402


def wiping_demo(T=12.0, n=1200, f=1.1):
    t = np.linspace(0.0, T, n)
    s = t / T
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    pos = np.stack([0.4 * mj + 0.03 * np.cos(2 * np.pi * f * t),
                    0.1 * np.sin(np.pi * mj) + 0.03 * np.sin(4 * np.pi * f * t),
                    0.5 + 0 * t], 1)
    return t, np.hstack([pos, np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))])


def main():
    t, demo = wiping_demo()
    model, report = learn_ccdmp("discrete-periodic", (t, demo), n_basis=30)
    cases = [("demonstration", None), ("reproduction", {}), ("new leader goal", {"goal": (0.3, 0.25, 0.5)}),
             ("amplitude x3", {"amplitude": 3.0}), ("TFR 0.5", {"tfr": 0.5}), ("TFR 3.0", {"tfr": 3.0})]
    fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), sharex=True, sharey=True)
    for ax, (title, opts) in zip(axes.ravel(), cases):
        if opts is None:
            ax.plot(demo[:, 0], demo[:, 1], color="0.2", lw=1)
            ax.plot(model.demonstration["leader"][:, 0], model.demonstration["leader"][:, 1], "--", color="tab:orange",
                    lw=1.5, label="decomposed leader")
            ax.legend(loc="lower right", fontsize=8)
        else:
            model.set_temporal_factor_ratio(opts.get("tfr", 1.0), 0.0)
            model.set_amplitude_scale(opts.get("amplitude", 1.0))
            if "goal" in opts:
                model.set_leader_goal(opts["goal"])
            follower, leader, _ = model.rollout(t)
            ax.plot(follower[:, 0], follower[:, 1], color="tab:blue", lw=1)
            ax.plot(leader[:, 0], leader[:, 1], "--", color="tab:orange", lw=1.5)
            if "goal" in opts:
                model.set_leader_goal(model.demonstration["leader"][-1, :3])
        ax.set_title(title)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    fig.suptitle(f"Discrete-periodic CCDMP learned from one wiping demonstration "
                 f"(detected {report['frequency_hz']:.3f} Hz, window {report['window']} samples)")
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    fig.tight_layout()
    out = os.path.join(os.path.dirname(os.path.abspath(__file__)), "wiping.png")
    fig.savefig(out, dpi=90)
    print(out)


if __name__ == "__main__":
    main()
