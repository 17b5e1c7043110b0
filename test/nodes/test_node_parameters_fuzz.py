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
Every parameter of every node, set at run time through the parameter service to its range's edges and beyond.

One process per node (``leader_tracker``, ``ccdmp`` with a model and a partner streaming through the
tracker, ``ccdmp_learner``), many sets: just inside and just outside each declared range, absurd
finite values (1e300, 1e-300, subnormals), NaN, Inf, wrong types, odd strings. Each set is refused
with a one-line reason or accepted (then set back); the node lives through all of them, and at the
end the streams still run at their rates. The cases come from the nodes' ``PARAMS``: a parameter
added later is covered without touching this file, and a number without a declared range fails it.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from rcl_interfaces.srv import SetParameters

from ccdmp_ros.nodes import ccdmp_learner, ccdmp_node, leader_tracker
from ccdmp_ros.ros.parameters import check_non_empty, FloatListSpec
from helpers.data import handover_demo
from helpers.nodes import PoseStreamer, process_output, RosHarness, start_node_process, stop_process
from helpers.rates import tick_rate

pytestmark = pytest.mark.dds

NODES = {"leader_tracker": ("leader_tracker", leader_tracker.PARAMS),
         "ccdmp": ("ccdmp_node", ccdmp_node.PARAMS),
         "ccdmp_learner": ("ccdmp_learner", ccdmp_learner.PARAMS)}
ACCEPT, REFUSE, EITHER = "accept", "refuse", "either"
ABSURD = [-0.0, 5e-324, -5e-324, 1e-300, 1e-12, 1e300, -1e300, 1.7976931348623157e308]
ODD_STRINGS = ["x" * 10000, "\u00fcml\u00e4ut/\u00f6 \t", "../escape.yaml", "/nonexistent/dir/m.yaml"]
POSE7 = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]


def _inside(check, v) -> bool:
    """Whether ``v`` lies in the range ``check`` declares (see ccdmp_ros.ros.parameters._bounded)."""
    if not math.isfinite(v) or (v <= 0 if check.lower_strict else v < 0):
        return False
    if check.maximum is not None and v > check.maximum:
        return False
    return not (check.minimum is not None and v < check.minimum and not (check.zero_ok and v == 0))


def number_cases(spec):
    check = spec.check
    assert check is not None and hasattr(check, "maximum"), f"{spec.name}: a number parameter must declare its range"
    values = [spec.default, 1, 0, 0.0, *ABSURD]
    for edge in (check.minimum, check.maximum):
        if edge is not None:
            values += [edge, math.nextafter(edge, -math.inf), math.nextafter(edge, math.inf)]
    cases = [(v, ACCEPT if _inside(check, float(v)) else REFUSE) for v in values]
    return cases + [(math.nan, REFUSE), (math.inf, REFUSE), (-math.inf, REFUSE), ("1.0", REFUSE), (True, REFUSE)]


def integer_cases(spec):
    lo, hi = spec.check.minimum, spec.check.maximum
    return [(spec.default, ACCEPT), (lo, ACCEPT), (hi, ACCEPT), (lo - 1, REFUSE), (hi + 1, REFUSE),
            (2**62, REFUSE), (-2**62, REFUSE), (30.5, REFUSE), ("30", REFUSE), (True, REFUSE)]


def string_cases(spec):
    check = spec.check
    cases = [(spec.default, ACCEPT), (3.0, REFUSE), (True, REFUSE)]
    choices = getattr(check, "choices", None)
    if choices is not None:
        return (cases + [(c, ACCEPT) for c in choices if c != spec.default]
                + [(v, REFUSE) for v in ("", " auto", "x" * 10000)])
    if check is check_non_empty:
        return (cases + [("", REFUSE), (" w", REFUSE), ("w\n", REFUSE), ("w2", ACCEPT)]
                + [(v, EITHER) for v in ODD_STRINGS])
    return cases + [(v, EITHER) for v in ["", " x", "not a topic", *ODD_STRINGS]]


def static_frames_cases(spec):
    ok = "cam 0.5 0 1.2 0 0 0.7071068 0.7071068"
    return [([], ACCEPT), ([ok], ACCEPT), ([ok, "tool 0 0 0.1 0 0 0 1"], ACCEPT),
            (["cam 1e300 0 0 0 0 0 1"], REFUSE), (["cam 0 0 0 1e200 0 0 1"], REFUSE),
            (["cam nan 0 0 0 0 0 1"], REFUSE), (["cam inf 0 0 0 0 0 1"], REFUSE), (["cam 0 0 0 0 0 0 0"], REFUSE),
            (["cam 0 0 0 5e-324 0 0 0"], REFUSE), ([ok, ok], REFUSE), (["cam"], REFUSE), (["cam 1 2 3"], REFUSE),
            ([""], REFUSE), ([1.0, 2.0], REFUSE), (5.0, REFUSE)]


def float_list_cases(spec):
    return [([], ACCEPT), (POSE7, ACCEPT), ([1e7, -1e7, 0.0, 0.0, 0.0, 2.0, 0.0], ACCEPT),
            ([1e300, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], REFUSE), ([math.nan, *POSE7[1:]], REFUSE),
            ([0.0, 0.0, math.inf, *POSE7[3:]], REFUSE), ([0.0] * 7, REFUSE),
            ([0.0, 0.0, 0.0, 1e200, 0.0, 0.0, 1.0], REFUSE),
            ([0.0] * 6, REFUSE), ([0.0] * 8, REFUSE), (["a"] * 7, REFUSE), (1.0, REFUSE)]


def offset_cases(spec):
    """``local_goal_offset``: 3 numbers, each within 2 m."""
    return [([0.0, 0.0, 0.0], ACCEPT), ([0.05, -0.02, 0.1], ACCEPT), ([2.0, -2.0, 0.0], ACCEPT),
            ([math.nextafter(2.0, 3.0), 0.0, 0.0], REFUSE), ([], REFUSE), ([math.nan, 0.0, 0.0], REFUSE),
            ([0.0, math.inf, 0.0], REFUSE), ([0.0] * 2, REFUSE), ([0.0] * 4, REFUSE), (["a"] * 3, REFUSE),
            (1.0, REFUSE)]


def leader_goal_cases(spec):
    """``leader_goal``: empty, or 3 numbers; the fuzzed node's leader comes from the topic, so it has none to move."""
    return [([], ACCEPT), ([0.5, 0.0, 1.0], REFUSE), ([1e300, 0.0, 0.0], REFUSE), ([math.nan, 0.0, 0.0], REFUSE),
            ([0.0] * 7, REFUSE), (["a"] * 3, REFUSE), (1.0, REFUSE)]


def cases_of(spec):
    if spec.read_only:
        return [(spec.default, REFUSE)]
    if spec.name == "local_goal_offset":
        return offset_cases(spec)
    if spec.name == "leader_goal":
        return leader_goal_cases(spec)
    if isinstance(spec, FloatListSpec):
        return float_list_cases(spec)
    if spec.name == "static_frames":
        return static_frames_cases(spec)
    if spec.is_number:
        return number_cases(spec)
    if isinstance(spec.default, bool):
        return [(True, ACCEPT), (False, ACCEPT), ("true", REFUSE), (1, REFUSE), (0.5, REFUSE)]
    if isinstance(spec.default, int):
        return integer_cases(spec)
    return string_cases(spec)


CASES = [pytest.param(node, spec, value, expect, id=f"{node}:{spec.name}={value!r}"[:80])
         for node, (_module, specs) in NODES.items() for spec in specs for value, expect in cases_of(spec)]


@pytest.fixture(scope="module")
def nodes(tmp_path_factory, module_domain):
    """Start the three nodes as processes, a partner streaming into the tracker: (h, procs, logs, start)."""
    from ccdmp_ros.io import jobs

    tmp = tmp_path_factory.mktemp("params")
    model = tmp / "handover.yaml"
    t, leader, follower = handover_demo()
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), n_basis=30, output=str(model))
    procs = {"leader_tracker": start_node_process("leader_tracker", module_domain, {"rate_hz": 100.0}),
             "ccdmp": start_node_process("ccdmp_node", module_domain, {"model_path": str(model), "rate_hz": 100.0}),
             "ccdmp_learner": start_node_process("ccdmp_learner", module_domain, {"model_dir": str(tmp / "models")},
                                                 cwd=str(tmp))}
    h = RosHarness(domain_id=module_domain)
    partner = PoseStreamer(h.node, "/partner/pose", [0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0], rate_hz=100.0)
    logs = {"leader_tracker": h.poses("/ccdmp/leader_pose"), "ccdmp": h.poses("/ccdmp/follower_goal")}
    try:
        partner.start()
        for name in procs:
            h.wait_for_service(f"/{name}/set_parameters", SetParameters, timeout=30.0)
        assert h.wait_for(lambda: logs["ccdmp"].count() > 10, 30), process_output(procs["ccdmp"])
        start = {name: dict(zip([s.name for s in specs], h.get_params(name, [s.name for s in specs])))
                 for name, (_m, specs) in NODES.items()}
        yield h, procs, logs, start
    finally:
        partner.stop()
        h.close()
        rcs = {name: stop_process(p) for name, p in procs.items()}
        assert all(rc == 0 for rc in rcs.values()), {n: process_output(p)[-3000:] for n, p in procs.items()}


def one_line(reason: str) -> bool:
    return bool(reason) and "\n" not in reason.strip()


@pytest.mark.parametrize("node,spec,value,expect", CASES)
def test_a_run_time_set_is_refused_with_a_reason_or_accepted(nodes, node, spec, value, expect):
    h, procs, _logs, start = nodes
    (res,) = h.set_params(node, {spec.name: value})
    assert procs[node].poll() is None, process_output(procs[node])[-3000:]
    if res.successful:
        assert expect != REFUSE, f"{node} accepted {spec.name}={value!r}"
        if value != start[node][spec.name]:  # set back to what it was at start-up
            (back,) = h.set_params(node, {spec.name: start[node][spec.name]})
            assert back.successful, back.reason
    else:
        assert expect != ACCEPT, f"{node} refused {spec.name}={value!r}: {res.reason}"
        assert one_line(res.reason), repr(res.reason)
        if spec.check is not None and not spec.read_only and "type" not in res.reason.lower():
            assert spec.name in res.reason, res.reason  # the package's own reasons name the parameter
    assert procs[node].poll() is None, process_output(procs[node])[-3000:]


def test_the_nodes_run_on_at_their_rates_after_every_set(nodes):
    """After the whole battery: nothing died, the tracker and the goals stream at 100 Hz, the learner answers."""
    h, procs, logs, start = nodes
    assert all(p.poll() is None for p in procs.values())
    for name in NODES:
        assert h.get_params(name, list(start[name])) == list(start[name].values()), name
    t0 = time.monotonic()
    time.sleep(1.0)
    for name, log in logs.items():
        rows = log.since(t0)
        # the goals counted on the node's tick grid (their stamps: the ticks it ran); the tracker's stamps
        # are its partner's, so its output is counted by arrival
        rate = tick_rate([r[1] for r in rows]) if name == "ccdmp" else len(rows) / (time.monotonic() - t0)
        assert 80.0 <= rate <= 115.0, f"{name} at {rate:.1f} Hz"
        assert all(np.all(np.isfinite(r[2])) for r in rows)
    for name, p in procs.items():
        assert "Traceback" not in process_output(p), process_output(p)[-3000:]
