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
Experiment 6, the paper's Figs. 3 and 8: splitting a wiping demonstration in two.

Generated demonstrations of 10 s at 100 Hz nominal (1000 samples, as the paper's Fig. 3): a
discrete part (a 30 cm minimum-jerk path with an arc) plus a periodic part (a 3 cm ellipse with
an amplitude that swells and fades by 20 %, as a person's does, Fig. 8), uneven stamps and
noise; once at a constant 1.0 Hz and once with the frequency drifting from 0.85 to 1.15 Hz.
Because the parts are known, the decomposition (:func:`ccdmp_ros.core.decomposition.decompose`) is
measured against them: the detected frequency against the true (mean) one, the RMSE of each
part, the window; and the learned model's reproduction error (``learn_ccdmp`` report).
"""
from pathlib import Path
import sys

import numpy as np

from ccdmp_ros.core.decomposition import decompose
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.trajectory import resample_poses
from ccdmp_ros.experiments import demos, metrics
from ccdmp_ros.experiments.report import claim, figure, mm, num, row, save

NAME = "decomposition"
TITLE = "Decomposition into a discrete and a periodic part"
PAPER = "Figs. 3, 8"
FIGURE = "decomposition.png"

DEMO_S = 10.0
CASES = {"constant 1.0 Hz": (1.0, 1.0), "drifting 0.85-1.15 Hz": (0.85, 1.15)}


def parts(t, f0, f1, duration=DEMO_S):
    """Return the true discrete and periodic parts, each (n, 3), with the frequency going from f0 to f1 Hz."""
    t = np.asarray(t, dtype=float)
    s = demos.min_jerk(t / duration)
    discrete = np.stack([0.5 + 0.3 * s, 0.08 * np.sin(np.pi * s), 0.7 + 0 * s], axis=1)
    phase = 2 * np.pi * (f0 * t + 0.5 * (f1 - f0) * t**2 / duration)
    gain = 1.0 + 0.2 * np.sin(np.pi * t / duration)
    periodic = gain[:, None] * np.stack([0.03 * np.cos(phase), 0.015 * np.sin(phase), 0 * t], axis=1)
    return discrete, periodic


def demonstration(f0, f1, offset):
    """Generate ``(t, poses)`` of one case (uneven stamps, noise)."""
    return demos.sampled(DEMO_S, lambda t: demos.poses(np.add(*parts(t, f0, f1))), offset)


def run_case(f0, f1, offset):
    """Return the decomposition and the learned model's reproduction for one case."""
    t_raw, raw = demonstration(f0, f1, offset)
    model, report = learn_ccdmp("discrete-periodic", (t_raw, raw), n_basis=30)
    t = model.demonstration["t"]
    y = resample_poses(t_raw, raw, t)[:, :3]
    dec = decompose(t, y)
    discrete, periodic = parts(t, f0, f1)
    follower, leader, _ = model.rollout(t)
    row = {"true_frequency_hz": 0.5 * (f0 + f1), "frequency_hz": dec.frequency,
           "frequency_error_pct": 100.0 * abs(dec.frequency / (0.5 * (f0 + f1)) - 1.0),
           "window": int(dec.window), "samples": int(t.size),
           "discrete_rmse_m": metrics.rmse(dec.discrete, discrete),
           "periodic_rmse_m": metrics.rmse(dec.periodic, periodic),
           "reproduction_rmse_m": metrics.rmse(follower, y),
           "report_rmse_m": report["rmse_m"],
           "frequency_drift_pct": report.get("frequency_drift_pct")}
    series = {"t": t, "y": y, "discrete": dec.discrete, "periodic": dec.periodic,
              "true_discrete": discrete, "true_periodic": periodic, "reproduction": follower[:, :3]}
    return row, series


def compute():
    """Both cases: ``{"rows": [...], "series": {case: ...}}``."""
    rows, series = [], {}
    for k, (name, (f0, f1)) in enumerate(CASES.items()):
        try:
            row, s = run_case(f0, f1, 60 + k)
        except CCDMPError as exc:  # a refused demonstration is a result too: stated, not hidden
            row, s = {"true_frequency_hz": 0.5 * (f0 + f1), "error": str(exc)}, None
        rows.append({"case": name, **row})
        series[name] = s
    return {"rows": rows, "series": series}


FREQUENCY_PCT = 0.2
DRIFT_FREQUENCY_PCT = 1.0
PARTS_M = 2e-3
DRIFT_PARTS_M = 5e-3
REPRO_M = 2e-3
DRIFT_REPRO_M = 5e-3


def claims(r):
    """Figs. 3 and 8, judged against the known parts."""
    c, d = (_measured(x) for x in r["rows"])
    return [
        claim(f"constant frequency: detected within {FREQUENCY_PCT:g} %, both parts within {mm(PARTS_M, 0)} mm RMSE "
              f"of the true ones, the window one period ({c['window']} samples for {c['samples']})",
              c["frequency_error_pct"] < FREQUENCY_PCT and max(c["discrete_rmse_m"], c["periodic_rmse_m"]) < PARTS_M,
              **{k: c[k] for k in ("frequency_error_pct", "discrete_rmse_m", "periodic_rmse_m")}),
        claim(f"constant frequency: the learned model reproduces the demonstration within {mm(REPRO_M, 0)} mm RMSE",
              c["reproduction_rmse_m"] < REPRO_M, reproduction_rmse_m=c["reproduction_rmse_m"]),
        claim(f"drifting frequency: the mean frequency detected within {DRIFT_FREQUENCY_PCT:g} %, both parts within "
              f"{mm(DRIFT_PARTS_M, 0)} mm RMSE",
              d["frequency_error_pct"] < DRIFT_FREQUENCY_PCT
              and max(d["discrete_rmse_m"], d["periodic_rmse_m"]) < DRIFT_PARTS_M,
              **{k: d[k] for k in ("frequency_error_pct", "discrete_rmse_m", "periodic_rmse_m")}),
        claim(f"drifting frequency: the learned model reproduces the demonstration within {mm(DRIFT_REPRO_M, 0)} mm "
              "RMSE (it must follow the tempo, not only the mean frequency)",
              d["reproduction_rmse_m"] < DRIFT_REPRO_M, reproduction_rmse_m=d["reproduction_rmse_m"],
              frequency_drift_pct=d["frequency_drift_pct"]),
    ]


_FIELDS = ("frequency_hz", "frequency_error_pct", "window", "samples", "discrete_rmse_m", "periodic_rmse_m",
           "reproduction_rmse_m", "report_rmse_m", "frequency_drift_pct")


def _measured(x):
    """Return a row with every field; a refused case has NaN numbers (every claim on it fails)."""
    return {k: x.get(k, float("nan")) for k in _FIELDS} | x


def plot(r, path):
    """Per case: the demonstration with both discrete parts, the periodic parts, the reproduction."""
    fig, axes = figure(2, 3, (13, 6.6))
    for (name, s), x, ax in zip(r["series"].items(), r["rows"], axes):
        if s is None:
            ax[0].set_title(f"{name}: refused", fontsize=9)
            ax[1].text(0.02, 0.5, "\n".join(x["error"][i:i + 60] for i in range(0, len(x["error"]), 60)),
                       fontsize=8, transform=ax[1].transAxes)
            continue
        ax[0].plot(s["y"][:, 0], s["y"][:, 1], color="0.6", lw=0.8, label="demonstration")
        ax[0].plot(s["true_discrete"][:, 0], s["true_discrete"][:, 1], color="k", lw=2.5, alpha=0.4,
                   label="true discrete")
        ax[0].plot(s["discrete"][:, 0], s["discrete"][:, 1], "--", color="tab:orange", lw=1.5,
                   label="discrete part (decompose)")
        ax[0].set_title(f"{name}: {x['frequency_hz']:.4f} Hz detected, window {x['window']}", fontsize=9)
        ax[0].set_aspect("equal", adjustable="datalim")
        ax[1].plot(s["t"], s["true_periodic"][:, 0], color="k", lw=2.5, alpha=0.4, label="true periodic (x)")
        ax[1].plot(s["t"], s["periodic"][:, 0], color="tab:blue", lw=0.8, label="residual (x)")
        ax[1].set_title(f"periodic part: RMSE {mm(x['periodic_rmse_m'])} mm", fontsize=9)
        ax[1].set_xlabel("t [s]")
        ax[1].set_ylabel("x [m]")
        for a in (ax[0], ax[2]):
            a.set_xlabel("x [m]")
            a.set_ylabel("y [m]")
        ax[2].plot(s["y"][:, 0], s["y"][:, 1], color="0.6", lw=2, label="demonstration")
        ax[2].plot(s["reproduction"][:, 0], s["reproduction"][:, 1], color="tab:red", lw=0.8, label="CCDMP")
        ax[2].set_title(f"reproduction: RMSE {mm(x['reproduction_rmse_m'])} mm", fontsize=9)
        ax[2].set_aspect("equal", adjustable="datalim")
        for a in ax:
            a.grid(alpha=0.3)
            a.legend(fontsize=7, loc="lower right")
    fig.suptitle("Decomposition (Figs. 3, 8): generated wiping, constant and drifting frequency", fontsize=10)
    save(fig, path)


def run(out_dir):
    """Compute, draw ``decomposition.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    rows = [[x["case"], num(x["true_frequency_hz"], 4), num(x["frequency_hz"], 4), num(x["frequency_error_pct"], 3),
             x["window"], mm(x["discrete_rmse_m"]), mm(x["periodic_rmse_m"]), mm(x["reproduction_rmse_m"]),
             num(x["frequency_drift_pct"], 1), x.get("error", "")] for x in map(_measured, r["rows"])]
    cols = ["case", "true (mean) [Hz]", "detected [Hz]", "error [%]", "window [samples]", "discrete part RMSE [mm]",
            "periodic part RMSE [mm]", "reproduction RMSE [mm]", "drift reported [%]", "refused"]
    c, d = (_measured(x) for x in r["rows"])
    refused = [f"{x['case']}: refused ({x['error']})" for x in r["rows"] if "error" in x]
    headline = "; ".join(refused) if refused else (
        f"frequency within {num(c['frequency_error_pct'], 3)} % (constant) and {num(d['frequency_error_pct'], 3)} % "
        f"(drifting, of the mean); reproduction {mm(c['reproduction_rmse_m'])} mm and "
        f"{mm(d['reproduction_rmse_m'])} mm")
    return row(sys.modules[__name__], headline, claims(r), cols, rows, {"rows": r["rows"]})
