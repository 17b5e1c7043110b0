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

"""A bad parameter at start-up: the node exits with status 2 and one line naming the parameter."""
import pytest

from helpers.nodes import process_output, start_node_process, stop_process

pytestmark = pytest.mark.dds

CASES = [
    ("leader_tracker", {"rate_hz": -5.0}, "rate_hz"),
    ("leader_tracker", {"partner_topics": ["not a topic"]}, "partner_topics"),
    ("ccdmp_node", {"leader_source": "camera"}, "leader_source"),
    ("ccdmp_node", {"temporal_factor_ratio": 0.0}, "temporal_factor_ratio"),
    ("ccdmp_learner", {"n_basis": -3}, "n_basis"),
    ("ccdmp_learner", {"mode": "sideways"}, "mode"),
    # inside the ranges once declared, but past what the code honoured (OverflowError at start-up)
    ("leader_tracker", {"rate_hz": 1e-300}, "rate_hz must be at least 0.1"),
    ("ccdmp_node", {"rate_hz": 1e-12}, "rate_hz must be at least 0.1"),
]


@pytest.mark.parametrize("module,params,name", CASES)
def test_bad_startup_parameter_exits_2_with_one_line(module, params, name, ros_domain):
    proc = start_node_process(module, ros_domain, params)
    try:
        code = proc.wait(timeout=30)
    finally:
        stop_process(proc)
    out = process_output(proc)
    assert code == 2, out
    lines = [ln for ln in out.splitlines() if "cannot start" in ln]
    assert len(lines) == 1 and name in lines[0], out
    assert "Traceback" not in out, out


@pytest.mark.parametrize("module,text,name", [
    ("ccdmp_node", "stale_timeout_s: 1.0e+300", "stale_timeout_s must be at most 86400"),
    ("leader_tracker", "stale_timeout_s: 1.0e+300", "stale_timeout_s must be at most 86400"),
])
def test_bad_parameter_in_a_params_file_exits_2_with_one_line(module, text, name, tmp_path, ros_domain):
    path = tmp_path / "params.yaml"
    path.write_text("/**:\n  ros__parameters:\n    " + text + "\n")
    proc = start_node_process(module, ros_domain, params_file=str(path))
    try:
        code = proc.wait(timeout=30)
    finally:
        stop_process(proc)
    out = process_output(proc)
    assert code == 2, out
    lines = [ln for ln in out.splitlines() if "cannot start" in ln]
    assert len(lines) == 1 and name in lines[0], out
    assert "Traceback" not in out, out
