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
Speed of the ccdmp_ros core beside movement_primitives (Cython path) and pydmps, in one run.

Run: ``.venv/bin/python benchmarks/bench_core.py`` (or ``make bench``). Prints a markdown table
and writes it to ``benchmarks/core_results.md``. The machines are shared and noisy: every case
is timed in several rounds, the implementations interleaved within each round, and the best
round is reported, so the ratios compare like with like. Nothing here is asserted.

Cases (all 6-D unless said, the same demonstration for everyone):
- fit: one 1000-sample demonstration, 50 basis functions per dimension (the weights; and the
  weights plus what it takes to be ready to step: our forcing lookup table, their configure);
- step: one online step of 1 ms (movement_primitives with ``dt = int_dt = 1 ms``, one RK4
  step per call, its Cython step function; pydmps ``dt = 1 ms``);
- rollout: 1000 steps of 1 ms offline (ours: the IIR-filter rollout; theirs: open_loop / rollout);
- CCDMP step: one step of our CCDMP (a leader pose primitive and a follower pose primitive in
  the leader's moving, turning frame) beside movement_primitives' DualCartesianDMP step (two
  poses, ``dt = int_dt = 1 ms``); and our step with an observed leader pose passed in;
- CCDMP step with an observed leader, the clock on time and driven by the partner (the partner's
  progress estimated from its pose every step, :mod:`ccdmp_ros.core.partner_progress`), beside
  one ``CartesianDMP.step`` of movement_primitives (one pose, ``dt = int_dt = 1 ms``).
- learning time: ``learn_ccdmp("discrete-discrete", ...)`` of a 10 s handover (leader and
  follower poses with 0.3 mm of noise) sampled at 1e4, 1e5 and 1e6 rows, in memory (no CSV):
  the default 0.1 s smoothing window grows with the rate (10001 samples at 1e6 rows), so this
  row shows that learning stays linear in the samples. ``bench_core.py learning`` prints only it.
"""
import os
import sys
import time
import warnings

from movement_primitives.dmp import CartesianDMP, DMP, DualCartesianDMP
import numpy as np
from pydmps.dmp_discrete import DMPs_discrete

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import CCDMP, Level
from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.pose_dmp import PosePrimitive
from ccdmp_ros.core.trajectory import derivatives
import readme_tables  # beside this script

warnings.filterwarnings("ignore")

N, NB, DT = 1000, 50, 0.001


def demo():
    t = np.linspace(0.0, 1.0, N)
    s = t
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    Y = np.stack([0.3 * mj, 0.1 * np.sin(np.pi * mj), -0.2 * mj, 0.2 * mj, 0.05 * np.sin(2 * np.pi * mj), 0.1 * mj], 1)
    return t, Y


def best(fn, number, rounds):
    out = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        out.append((time.perf_counter() - t0) / number)
    return min(out)


def interleaved(cases, number, rounds=7):
    """Best time per call of every case, the cases interleaved within each round."""
    res = {k: [] for k in cases}
    for _ in range(rounds):
        for k, fn in cases.items():
            res[k].append(best(fn, number, 1))
    return {k: min(v) for k, v in res.items()}


def main():
    t, Y = demo()

    # --- fit ------------------------------------------------------------------------------------
    def fit_ours():
        dy, ddy = derivatives(Y, t[1] - t[0])
        return DiscreteDMP.fit(t, Y, dy, ddy, n_basis=NB)

    def fit_mp():
        d = DMP(n_dims=6, execution_time=1.0, dt=DT, n_weights_per_dim=NB, int_dt=DT)
        d.imitate(t, Y)
        return d

    def fit_pydmps():
        d = DMPs_discrete(n_dmps=6, n_bfs=NB, dt=DT)
        d.imitate_path(y_des=Y.T)
        return d

    def fit_ours_ready():
        d = fit_ours()
        d.reset(0.0)  # builds the forcing lookup table: ready to step
        return d

    def fit_mp_ready():
        d = fit_mp()
        d.configure(start_y=Y[0], goal_y=Y[-1])
        return d

    def fit_pydmps_ready():
        d = fit_pydmps()
        d.reset_state()
        return d

    fit = interleaved({"ours": fit_ours, "mp": fit_mp, "pydmps": fit_pydmps}, number=3)
    ready = interleaved({"ours": fit_ours_ready, "mp": fit_mp_ready, "pydmps": fit_pydmps_ready}, number=3)

    # --- one step ---------------------------------------------------------------------------------
    ours = fit_ours()
    ours.reset(0.0)
    clock = [0.0]

    def step_ours():
        clock[0] += DT
        ours.step(clock[0])

    mp = fit_mp()
    mp.configure(start_y=Y[0], goal_y=Y[-1])
    state = [Y[0].copy(), np.zeros(6)]

    def step_mp():
        if mp.t >= 0.99:  # keep it inside the movement: restart the phase
            mp.reset()
            state[0], state[1] = Y[0].copy(), np.zeros(6)
        state[0], state[1] = mp.step(state[0], state[1])

    py = fit_pydmps()
    py.reset_state()

    def step_pydmps():
        if py.cs.x < 0.02:
            py.reset_state()
        py.step()

    def reset_ours_if_done():
        if clock[0] > 0.99:
            clock[0] = 0.0
            ours.reset(0.0)

    def step_ours_wrapped():
        reset_ours_if_done()
        step_ours()

    step = interleaved({"ours": step_ours_wrapped, "mp": step_mp, "pydmps": step_pydmps}, number=2000)

    # --- 1000-step rollout ------------------------------------------------------------------------
    t_roll = np.arange(1000) * DT

    def roll_ours():
        ours.reset(0.0)
        return ours.rollout(t_roll)

    def roll_mp():
        mp.reset()
        return mp.open_loop()

    def roll_pydmps():
        py.reset_state()
        return py.rollout(timesteps=1000)

    roll = interleaved({"ours": roll_ours, "mp": roll_mp, "pydmps": roll_pydmps}, number=3)

    # --- CCDMP step vs DualCartesianDMP step ------------------------------------------------------
    ang = 0.8 * t
    lq = np.stack([np.zeros_like(ang), np.zeros_like(ang), np.sin(ang / 2), np.cos(ang / 2)], 1)
    L = np.hstack([np.stack([0.5 + 0.2 * t, 0.1 * t, 0.3 + 0 * t], 1), lq])
    local = np.hstack([Y[:, :3], quat.exp(Y[:, 3:] * 0.5)])
    lead = PosePrimitive.fit("discrete", t, L, NB)
    fol = PosePrimitive.fit("discrete", t, local, NB)
    model = CCDMP([Level(lead), Level(fol)])
    observed = CCDMP([Level(None, observed=True, demo_duration=1.0),
                      Level(PosePrimitive.fit("discrete", t, local, NB))])
    model.reset(0.0)
    observed.reset(0.0, leader_pose=L[0])
    cc = [0.0, 0.0]

    def ccdmp_step():
        cc[0] += DT
        if cc[0] > 0.99:
            cc[0] = 0.0
            model.reset(0.0)
        model.step(cc[0])

    k_obs = [0]

    def ccdmp_step_observed():
        k = k_obs[0] = (k_obs[0] + 1) % N
        if k == 0:
            cc[1] = 0.0
            observed.reset(0.0, leader_pose=L[0])
        cc[1] += DT
        observed.step(cc[1], L[k])

    global_follower = np.hstack([L[:, :3] + quat.rotate(L[:, 3:], local[:, :3]), quat.multiply(L[:, 3:], local[:, 3:])])
    dual = DualCartesianDMP(execution_time=1.0, dt=DT, n_weights_per_dim=NB, int_dt=DT)
    dual.imitate(t, np.hstack([L, global_follower])[:, [0, 1, 2, 6, 3, 4, 5, 7, 8, 9, 13, 10, 11, 12]])
    dual.configure()
    dstate = [dual.start_y.copy(), np.zeros(12)]

    def dual_step():
        if dual.t >= 0.99:
            dual.reset()
            dstate[0], dstate[1] = dual.start_y.copy(), np.zeros(12)
        dstate[0], dstate[1] = dual.step(dstate[0], dstate[1])

    # an observed leader with its learned primitive: the clock on time, and driven by the partner
    partner_driven = CCDMP([Level(lead, observed=True), Level(PosePrimitive.fit("discrete", t, local, NB))])
    partner_driven.set_clock_source("partner")
    partner_driven.reset(0.0, leader_pose=L[0])
    k_par = [0, 0.0]

    def ccdmp_step_partner():
        k = k_par[0] = (k_par[0] + 1) % N
        if k == 0:
            k_par[1] = 0.0
            partner_driven.reset(0.0, leader_pose=L[0])
        k_par[1] += DT
        partner_driven.step(k_par[1], L[k])

    cart = CartesianDMP(execution_time=1.0, dt=DT, n_weights_per_dim=NB, int_dt=DT)
    cart.imitate(t, global_follower[:, [0, 1, 2, 6, 3, 4, 5]])
    cart.configure()
    cstate = [cart.start_y.copy(), np.zeros(6)]

    def cartesian_step():
        if cart.t >= 0.99:
            cart.reset()
            cstate[0], cstate[1] = cart.start_y.copy(), np.zeros(6)
        cstate[0], cstate[1] = cart.step(cstate[0], cstate[1])

    cstep = interleaved({"ours": ccdmp_step, "ours_observed": ccdmp_step_observed, "ours_partner": ccdmp_step_partner,
                         "mp": dual_step, "mp_cartesian": cartesian_step}, number=1000)

    rows = [
        ("fit 6-D, 1000 samples, 50 basis (weights)", fit["ours"], fit["mp"], fit["pydmps"]),
        ("fit and ready to step (ours builds its forcing table)", ready["ours"], ready["mp"], ready["pydmps"]),
        ("one online step (6-D, 1 ms)", step["ours"], step["mp"], step["pydmps"]),
        ("offline rollout, 1000 steps (6-D)", roll["ours"], roll["mp"], roll["pydmps"]),
        ("CCDMP step (leader + follower poses) vs DualCartesianDMP step", cstep["ours"], cstep["mp"], None),
        ("CCDMP step, observed leader pose vs DualCartesianDMP step", cstep["ours_observed"], cstep["mp"], None),
        ("CCDMP step, observed leader, clock on time vs CartesianDMP step", cstep["ours_observed"],
         cstep["mp_cartesian"], None),
        ("CCDMP step, observed leader, clock driven by the partner (estimator) vs CartesianDMP step",
         cstep["ours_partner"], cstep["mp_cartesian"], None),
    ]

    def fmt(x):
        if x is None:
            return "-"
        return f"{x * 1e6:.1f} µs" if x < 1e-3 else f"{x * 1e3:.2f} ms"

    lines = ["| operation | ccdmp_ros | movement_primitives (Cython) | pydmps | mp / ours | pydmps / ours |",
             "|---|---|---|---|---|---|"]
    for name, a, b, c in rows:
        lines.append(f"| {name} | {fmt(a)} | {fmt(b)} | {fmt(c)} | {b / a:.1f}x | "
                     f"{'-' if c is None else f'{c / a:.1f}x'} |")
    table = "\n".join(lines) + "\n\n" + learning_table()
    header = (f"Measured {time.strftime('%Y-%m-%d')} on {os.cpu_count()} cores, Python "
              f"{sys.version.split()[0]}, numpy {np.__version__}; best of 7 interleaved rounds.\n\n")
    print(header + table)
    with open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "core_results.md"), "w") as f:
        f.write(header + table + "\n")
    readme_tables.replace_block("core", header + table)


def handover_rows(n, duration=10.0):
    """Return a ``duration`` s handover of ``n`` rows: times, leader poses (n, 7), follower poses (n, 7)."""
    rng = np.random.default_rng(0)
    t = np.linspace(0.0, duration, n)
    s = t / duration
    mj = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    lead = np.hstack([[0.8, 0.0, 1.0] + mj * [-0.3, 0.1, 0.05], quat.exp(mj * [0.0, 0.0, 0.5])])
    fol = np.hstack([[0.2, 0.3, 0.8] + mj * [0.45, -0.25, 0.25], quat.exp(mj * [0.2, 0.1, 0.0])])
    lead[:, :3] += rng.normal(0.0, 3e-4, (n, 3))
    fol[:, :3] += rng.normal(0.0, 3e-4, (n, 3))
    return t, lead, fol


def learning_table(sizes=(10_000, 100_000, 1_000_000)):
    """Markdown table: learning time of a discrete-discrete model against the demonstration's rows."""
    lines = ["| learning (discrete-discrete, 10 s, 30 basis) | rows | time | per row |", "|---|---|---|---|"]
    for n in sizes:
        t, lead, fol = handover_rows(n)
        rounds = 3 if n <= 100_000 else 1
        best_s = best(lambda: learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=30), 1, rounds)
        lines.append(f"| learn_ccdmp | {n:.0e} | {best_s:.2f} s | {best_s / n * 1e6:.1f} µs |")
    return "\n".join(lines)


if __name__ == "__main__":
    if sys.argv[1:] == ["learning"]:
        print(learning_table())
    else:
        main()
