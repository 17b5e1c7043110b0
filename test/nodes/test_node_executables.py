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
The node executables' own options: --help without ROS, a bad params file in one line.

And the params file launch_ros writes (list values with a python/tuple tag).
"""

import importlib
import subprocess
import time

import pytest

from helpers.cli import console_script, start_exe
from helpers.domains import ros_env
from helpers.nodes import process_output, stop_process

pytestmark = pytest.mark.dds


NODE_EXES = {"ccdmp_node": "ccdmp_node", "leader_tracker": "leader_tracker", "ccdmp_learner": "ccdmp_learner"}


@pytest.mark.parametrize("exe", sorted(NODE_EXES))
def test_node_help_prints_usage_without_starting_ros(exe, tmp_path, ros_domain):
    module = importlib.import_module(f"ccdmp_ros.nodes.{exe}")
    env = ros_env(ros_domain)
    env["ROS_LOG_DIR"] = str(tmp_path / "log")
    start = time.monotonic()
    for flag in ("--help", "-h"):
        r = subprocess.run([console_script(exe), flag], env=env, capture_output=True, text=True, timeout=30)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith(f"usage: {exe} ") and "--ros-args" in r.stdout
        for spec in module.PARAMS:  # every parameter is documented with its default
            assert f"  {spec.name} (" in r.stdout, spec.name
    assert time.monotonic() - start < 20
    assert not (tmp_path / "log").exists(), "rclpy was initialised (it created a log folder)"


@pytest.mark.parametrize("exe", sorted(NODE_EXES))
def test_node_bad_params_file_is_one_line(exe, tmp_path, ros_domain):
    not_yaml = tmp_path / "bad.yaml"
    not_yaml.write_text("a: [\n")
    env = ros_env(ros_domain)
    for args, words in ((["--params-file", "/missing.yaml"], ["/missing.yaml", "no such file"]),
                        (["--params-file", str(not_yaml)], [str(not_yaml), "not YAML"]),
                        (["--params-file", str(tmp_path)], ["not a file"]),
                        (["--bogus-option"], ["--bogus-option"])):
        r = subprocess.run([console_script(exe), "--ros-args", *args], env=env, capture_output=True, text=True,
                           timeout=30)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (args, r.stderr)
        assert "cannot start" in lines[0] and all(w in lines[0] for w in words), (args, lines)


def test_node_takes_the_params_file_launch_ros_writes(tmp_path, ros_domain):
    """launch_ros writes list values with a python/tuple tag; rcl reads them, so the node must start with them."""
    params = tmp_path / "launch_params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    partner_topics: !!python/tuple\n    - /surface/pose\n"
                      "    rate_hz: 50.0\n")
    proc = start_exe("leader_tracker", ros_domain, "--params-file", str(params))
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and "tracking" not in process_output(proc) and proc.poll() is None:
            time.sleep(0.2)
        out = process_output(proc)
        assert proc.poll() is None, out
        assert "tracking /surface/pose -> /ccdmp/leader_pose at 50 Hz" in out, out
    finally:
        stop_process(proc)
