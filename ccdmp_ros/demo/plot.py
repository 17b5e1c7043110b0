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

"""The demo's figure ``plot.png``: top and side views of the run against the demonstration."""
from pathlib import Path

import numpy as np

from ccdmp_ros.core import quaternion as quat


def plot(path: Path, t_demo, demo_partner, demo_robot, partner, goals, handover) -> None:
    """Top (x-y) and side (x-z) views: new partner path, goals, demonstration, handover pose."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), dpi=90)
    for ax, (i, j, name) in zip(axes, ((0, 1, "top view (x-y)"), (0, 2, "side view (x-z)"))):
        ax.plot(demo_partner[:, i], demo_partner[:, j], color="0.7", lw=1.2, ls="--",
                label="demonstration: partner")
        ax.plot(demo_robot[:, i], demo_robot[:, j], color="0.4", lw=1.2, ls="--",
                label="demonstration: robot")
        ax.plot(partner[:, i], partner[:, j], color="tab:orange", lw=2,
                label="new partner motion")
        ax.plot(goals[:, i], goals[:, j], color="tab:blue", lw=2, label="follower goals (ccdmp)")
        for traj, c in ((partner, "tab:orange"), (goals, "tab:blue")):
            ax.plot(traj[0, i], traj[0, j], "o", color=c, ms=7, mfc="white")
            ax.plot(traj[-1, i], traj[-1, j], "s", color=c, ms=7)
        if i == 0 and j == 1:  # palm normals of the partner (heading) every 0.5 s
            step = max(1, len(partner) // 10)
            d = quat.rotate(partner[::step, 3:], np.array([1.0, 0.0, 0.0])) * 0.05
            ax.quiver(partner[::step, 0], partner[::step, 1], d[:, 0], d[:, 1], color="tab:orange",
                      angles="xy", scale_units="xy", scale=1, width=0.004)
        ax.plot(handover[i], handover[j], "*", color="tab:red", ms=15,
                label="handover pose (final partner + offset)")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]" if j == 1 else "z [m]")
        ax.set_title(name)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].plot([], [], "ko", mfc="white", label="start")
    axes[0].plot([], [], "ks", label="end")
    axes[1].legend(*axes[0].get_legend_handles_labels(), fontsize=7, loc="lower right")
    fig.suptitle("CCDMP handover: robot goal follows a new partner motion in the partner's frame",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
