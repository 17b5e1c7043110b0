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
The node processes' spin loop, start-up and command line (ccdmp_ros.ros.executor).

The command line is read without ROS; the start-up, the spin loop and run_node run on a test domain.
"""

import io
import sys
import threading
import types

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.ros.control_loop import ControlLoop
from ccdmp_ros.ros.executor import (init_node, make_executor, node_main, params_file_problem, params_files,
                                    run_node, spin_loop, user_args, wants_help)
from ccdmp_ros.ros.parameters import ParamSpec

PROBE_DOC = """
The probe node: it publishes ``~/ticks`` at the rate of :class:`~ccdmp_ros.ros.control_loop.ControlLoop`.

Parameters
----------
rate_hz : double
    Not in the usage: the parameters are listed from their ParamSpecs.

Notes
-----
One tick per period.
"""


@pytest.fixture
def probe_module(monkeypatch):
    module = types.ModuleType("probe_node_module", PROBE_DOC)
    module.PARAMS = (ParamSpec("rate_hz", 100.0, "Control rate (Hz).", constraints=">= 0.1"),
                     ParamSpec("topics", ["/a"], "Partner topics.", read_only=True))
    module.MORE = [ParamSpec("enabled", True, "Publish at all."), ParamSpec("rate_hz", 5.0, "A duplicate.")]
    module.PUBLISHES = (("~/ticks", "std_msgs/msg/UInt64", "one per tick"),)
    module.SUBSCRIBES = (("/clock", "rosgraph_msgs/msg/Clock", ""),)
    monkeypatch.setitem(sys.modules, module.__name__, module)
    return module


def test_help_and_the_params_files_are_read_outside_and_inside_the_ros_arguments():
    argv = ["probe", "in", "--ros-args", "-p", "a:=1", "--params-file", "p1.yaml", "-h", "--", "out",
            "--params-file", "not_ros.yaml", "--ros-args", "--params-file", "p2.yaml"]
    assert user_args(argv) == ["in", "out", "--params-file", "not_ros.yaml"]
    assert params_files(argv) == ["p1.yaml", "p2.yaml"]
    assert not wants_help(argv)  # -h inside the ROS arguments is rcl's
    assert wants_help(["probe", "--ros-args", "-p", "a:=1", "--", "--help"])
    assert wants_help(["probe", "-h", "--ros-args"])
    assert params_file_problem(["probe", "--ros-args", "--params-file"]) == "--params-file needs a file name"


def test_a_params_file_must_be_a_yaml_mapping_of_nodes(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("/**:\n  ros__parameters:\n    topics: !!python/tuple\n    - /a\n")  # launch_ros's tag
    listed = tmp_path / "list.yaml"
    listed.write_text("- /**\n- ros__parameters\n")
    broken = tmp_path / "broken.yaml"
    broken.write_text("/**:\n  ros__parameters:\n    rate_hz: [1.0\n")
    assert params_file_problem(["probe", "--ros-args", "--params-file", str(good)]) is None
    assert params_file_problem(["probe", "--ros-args", "--params-file", str(listed)]) == \
        f"--params-file {listed}: expected node names as keys, each with ros__parameters"
    problem = params_file_problem(["probe", "--ros-args", "--params-file", str(broken)])
    assert problem.startswith(f"--params-file {broken}: not YAML at line 4 (") and "\n" not in problem
    # the first file with a problem is the one named
    missing = tmp_path / "missing.yaml"
    assert params_file_problem(["probe", "--ros-args", "--params-file", str(good), "--params-file", str(missing),
                                "--params-file", str(listed)]) == f"--params-file {missing}: no such file"


def test_help_prints_the_usage_from_the_module_without_making_the_node(probe_module, capsys):
    def factory():
        raise AssertionError("the node was made for --help")

    factory.__module__ = probe_module.__name__
    assert node_main(factory, ["/opt/lib/ccdmp_ros/probe_exe.py", "--help"], name="probe") == 0
    assert capsys.readouterr().out == "\n".join([
        "usage: probe_exe [-h] [--ros-args [-r FROM:=TO] [-r __ns:=/NS] [-p NAME:=VALUE] [--params-file FILE] "
        "[--log-level LEVEL] ...]",
        "",
        "The probe node: it publishes ~/ticks at the rate of ControlLoop.",
        "",
        "Notes",
        "-----",
        "One tick per period.",
        "",
        "parameters (--ros-args -p NAME:=VALUE, or a --params-file; at run time: ccdmp param set /probe NAME VALUE):",
        "  rate_hz (double, default 100.0)",
        "      Control rate (Hz).",
        "      constraints: >= 0.1",
        "  topics (string array, default ['/a'], read-only)",
        "      Partner topics.",
        "  enabled (bool, default true)",
        "      Publish at all.",
        "",
        "publishes:",
        "  ~/ticks [std_msgs/msg/UInt64]: one per tick",
        "subscribes to:",
        "  /clock [rosgraph_msgs/msg/Clock]",
    ]) + "\n"
    assert node_main(factory, ["probe", "--ros-args", "--params-file", "/no/such.yaml"], name="probe") == 2
    assert capsys.readouterr().err == "probe: cannot start: --params-file /no/such.yaml: no such file\n"


@pytest.mark.dds
def test_a_node_that_cannot_be_made_is_one_line_and_rclpy_is_shut_down(ros_domain, capsys):
    def refuse():
        raise CCDMPError("rate_hz must be at least 0.1, got 0.01\n(the control loop's rate)")

    assert init_node(refuse, ["probe"], "probe") is None
    assert capsys.readouterr().err == "probe: cannot start: rate_hz must be at least 0.1, got 0.01\n"
    assert not rclpy.ok()
    node = init_node(lambda: rclpy.create_node("probe_ok"), ["probe", "--ros-args", "-r", "__ns:=/left"], "probe")
    try:
        assert node.get_fully_qualified_name() == "/left/probe_ok"  # the ROS arguments reached rcl
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


@pytest.fixture
def context(ros_domain):
    ctx = Context()
    rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    yield ctx
    ctx.try_shutdown()


@pytest.mark.dds
def test_make_executor_falls_back_without_a_stderr_file_and_spin_loop_ends_on_stop(context, monkeypatch):
    monkeypatch.setattr(sys, "stderr", sys.__stderr__)
    events = make_executor("events", context=context)
    assert type(events).__name__ == "EventsExecutor"
    events.shutdown()
    monkeypatch.setattr(sys, "stderr", io.StringIO())  # EventsExecutor enables faulthandler: it needs a file
    executor = make_executor("events", context=context)
    assert isinstance(executor, SingleThreadedExecutor)
    monkeypatch.undo()
    node = Node("spin_probe", context=context)
    executor.add_node(node)
    stop, ticks = threading.Event(), []

    def tick():
        ticks.append(1)
        if len(ticks) == 3:
            stop.set()

    node.create_timer(0.005, tick)
    spin_loop(executor, context, timeout_sec=0.05, stop=stop)
    assert len(ticks) == 3 and context.ok()  # the stop ended the loop, not a shutdown
    executor.shutdown()
    node.destroy_node()


class ClosingNode(Node):
    """Record when it is closed and destroyed, and what spun its timer."""

    def __init__(self, name, context, events, period_s=0.005):
        super().__init__(name, context=context)
        self.events = events
        self.threads = []
        self.create_timer(period_s, lambda: self.threads.append(threading.current_thread().name))

    def close(self):
        self.events.append(f"close {self.get_name()}")

    def destroy_node(self):
        self.events.append(f"destroy {self.get_name()}")
        return super().destroy_node()


@pytest.mark.dds
def test_run_node_schedules_the_control_loop_spins_the_background_and_cleans_up_in_order(context):
    events, ticks = [], []
    main = ClosingNode("main_probe", context, events)
    extra = ClosingNode("extra_probe", context, events)
    side = Node("side_probe", context=context)
    side_threads = []
    side.create_timer(0.005, lambda: side_threads.append(threading.current_thread().name))
    main.background_nodes = [side]

    def tick():
        ticks.append(threading.current_thread().name)
        if (len(ticks) >= 5 and side_threads and main.threads and extra.threads) or len(ticks) >= 2000:
            context.shutdown()  # what rclpy's SIGINT handler does

    main.control_loops = [ControlLoop(main, 200.0, tick)]
    run_node(main, executor="events", extra_nodes=[extra])
    assert main.control_loops[0].external  # taken over by the spin loop
    assert len(ticks) < 2000 and set(ticks) == {threading.current_thread().name}
    assert set(side_threads) == {"background-spin"}  # the background node had an executor of its own
    assert set(main.threads) == set(extra.threads) == {threading.current_thread().name}
    assert events == ["close main_probe", "destroy main_probe", "close extra_probe", "destroy extra_probe"]
    assert not any(t.name == "background-spin" and t.is_alive() for t in threading.enumerate())
    assert not context.ok()
    side.destroy_node()
