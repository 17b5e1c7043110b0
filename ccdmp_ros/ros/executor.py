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
How the node processes spin: the executor, the spin loop, start-up and shutdown.

:func:`run_node` spins with ``rclpy.experimental.EventsExecutor`` (falls back to
``SingleThreadedExecutor``) in a ``while context.ok(): executor.spin_once(timeout_sec=...)``
loop, because in these wheels ``EventsExecutor.spin()`` hangs once a timer exists, and
``MultiThreadedExecutor`` loses most messages of a high-rate stream on a small machine (what
the nodes achieve this way is measured in ``benchmarks/ros_results.md``). ``rclpy.init``
installs the rclpy SIGINT and SIGTERM handlers, which shut the context down; the loop then
ends, the executors are shut down and the nodes destroyed, and the process exits with status 0.

A node may carry two optional attributes that :func:`run_node` honours:

* ``control_loops`` -- :class:`~ccdmp_ros.ros.control_loop.ControlLoop` objects the spin loop
  schedules itself;
* ``background_nodes`` -- more nodes spun by an executor of their own in a second thread (the
  learner's recorder keeps receiving while a fit blocks the learner's own executor);

and a ``close()`` method, called before the node is destroyed.

:func:`node_main` handles the executable's own command line before ``rclpy.init``: ``-h`` or
``--help`` prints :func:`node_usage` (built from the node module's docstring, ParamSpecs and
topics) and exits 0 without starting ROS; a ``--params-file`` that does not exist, and any
argument rcl refuses, is one line ``<node>: cannot start: ...`` and exit 2.
"""

from __future__ import annotations

import inspect
import os
import re
import sys
import threading
from typing import Any, Callable, Iterable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["make_executor", "spin_loop", "run_node", "node_main", "init_node", "ros_now_s", "node_usage", "user_args",
           "wants_help", "params_files", "params_file_problem"]


def ros_now_s(node) -> float:
    """Return the node's ROS time (simulated when ``use_sim_time`` is true) in seconds."""
    return node.get_clock().now().nanoseconds * 1e-9


def make_executor(kind: str = "events", context=None):
    """
    Create an executor.

    Parameters
    ----------
    kind : {"events", "single"}
        ``events``: ``rclpy.experimental.EventsExecutor`` (less CPU per callback than the
        single-threaded one), falling back to ``SingleThreadedExecutor`` if it is unavailable
        (or cannot start: it enables ``faulthandler``, which needs a real stderr file);
        ``single``: ``SingleThreadedExecutor``.
    context : rclpy.context.Context, optional
        Context (default: the global one).

    """
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except Exception:  # noqa: B902 - not in this build, or no stderr file: fall back
            pass
    return SingleThreadedExecutor(context=context)


def spin_loop(executor, context=None, timeout_sec: float = 0.1, stop=None, loops=()) -> None:
    """
    Spin ``executor`` with ``spin_once`` until the context shuts down.

    Parameters
    ----------
    executor : rclpy executor
        Executor with the node(s) added.
    context : rclpy.context.Context, optional
        Context to watch (default: the global one).
    timeout_sec : float
        Upper bound of each ``spin_once`` wait; bounds the reaction time to ``stop``.
    stop : threading.Event, optional
        Also ends the loop when set.
    loops : iterable of ControlLoop
        Control loops taken over by this loop; the executor's waits end at their deadlines.

    """
    context = context or rclpy.get_default_context()
    loops = [lp for lp in loops if lp.take_over()]
    try:
        while context.ok() and (stop is None or not stop.is_set()):
            wait = timeout_sec
            for lp in loops:
                wait = min(wait, lp.poll())
            executor.spin_once(timeout_sec=wait)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: B902 - re-raised unless the context is gone
        # a signal shut the context down while the executor waited: rcl then refuses the wait set
        # ("the given context is not valid"); that is the shutdown, not a failure
        if context.ok():
            raise


class _Background:
    """Nodes spun by an executor of their own in a thread, until :meth:`stop`."""

    def __init__(self, nodes, context, kind: str = "events"):
        self.stop_event = threading.Event()
        self.executor = make_executor(kind, context=context)
        for n in nodes:
            self.executor.add_node(n)
        self.thread = threading.Thread(target=spin_loop, name="background-spin", daemon=True,
                                       args=(self.executor, context, 0.1, self.stop_event))
        self.thread.start()

    def stop(self) -> None:
        self.stop_event.set()
        _shutdown(self.executor)
        self.thread.join(timeout=5)


def _shutdown(executor) -> None:
    try:
        executor.shutdown()
    except Exception:  # noqa: B902 - already shut down by the signal
        pass


def run_node(node, executor: str = "events", extra_nodes: Iterable = ()) -> None:
    """
    Spin ``node`` until SIGINT/SIGTERM (or context shutdown), then clean up.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; destroyed on return.
    executor : {"events", "single"}
        See :func:`make_executor`.
    extra_nodes : iterable of Node
        More nodes spun by the same executor (destroyed on return too).

    """
    ex = make_executor(executor, context=node.context)
    nodes = [node, *extra_nodes]
    for n in nodes:
        ex.add_node(n)
    background = [b for n in nodes for b in getattr(n, "background_nodes", ())]
    side = _Background(background, node.context) if background else None
    try:
        spin_loop(ex, node.context, loops=[lp for n in nodes for lp in getattr(n, "control_loops", ())])
    finally:
        _shutdown(ex)
        if side is not None:
            side.stop()
        for n in nodes:
            close = getattr(n, "close", None)
            if close is not None:
                close()
            n.destroy_node()
        rclpy.try_shutdown()


def node_main(factory: Callable[[], Any], args=None, executor: str = "events",
              name: str = "node", usage: str | None = None) -> int:
    """
    Entry point body of a node executable.

    Parameters
    ----------
    factory : callable
        Creates the node (after ``rclpy.init``).
    args : list of str, optional
        Command line (default ``sys.argv``), with ``--ros-args``.
    executor : {"events", "single"}
        See :func:`make_executor`.
    name : str
        Name used in the start-up error message.
    usage : str, optional
        The text of ``-h``/``--help``; default :func:`node_usage` of ``factory``: the node's module
        docstring, its ParamSpecs and topics.

    Returns
    -------
    int
        0 after a clean shutdown or after printing the usage (``-h``/``--help`` before any
        ``--ros-args``: ROS is not started); 2 when the node could not start (a missing or bad
        ``--params-file``, bad ROS arguments, a bad parameter or model); the reason is printed
        as one line on stderr.

    """
    argv = list(sys.argv if args is None else args)
    if wants_help(argv):
        print(usage if usage is not None else node_usage(factory, name, _prog(argv, name)))
        return 0
    problem = params_file_problem(argv)
    if problem is not None:
        print(f"{name}: cannot start: {problem}", file=sys.stderr)
        return 2
    node = init_node(factory, argv, name)
    if node is None:
        return 2
    run_node(node, executor=executor)
    return 0


def _one_line(exc: BaseException) -> str:
    """Return the first line of an rclpy/rcl error, without rcl's ``, at <file>:<line>`` source locations."""
    if type(exc).__name__ == "UnknownROSArgsError":  # its message is the list of the arguments
        return "unknown ROS argument(s): " + str(exc).strip("[]").replace("'", "")
    text = exc.args[0] if exc.args and isinstance(exc.args[0], str) else str(exc)
    text = " ".join(text.split()) or type(exc).__name__
    return re.sub(r",? at \S+:\d+", "", text).strip()


def init_node(factory: Callable[[], Any], args=None, name: str = "node"):
    """
    Call ``rclpy.init`` and create the node with ``factory``.

    On bad ROS arguments (an unreadable parameter file, an unknown ``--ros-args`` option) or a bad
    parameter or model print one line on stderr, shut rclpy down and return None (the caller
    exits with status 2).
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    try:
        rclpy.init(args=args)
    except Exception as exc:  # noqa: B902 - rcl's errors (RCLError, UnknownROSArgsError) have no public base
        print(f"{name}: cannot start: {_one_line(exc)}", file=sys.stderr)
        return None
    try:
        return factory()
    except (CCDMPError, InvalidParameterValueException, InvalidParameterTypeException,
            ValueError) as exc:
        text = exc.args[0] if exc.args and isinstance(exc.args[0], str) else str(exc)
        msg = text.splitlines()[0] if text else type(exc).__name__
        print(f"{name}: cannot start: {msg}", file=sys.stderr)
        rclpy.try_shutdown()
        return None


# ------------------------------------------------------------------ the command line of a node

#: What ``-h``/``--help`` prints above the node's own text.
USAGE_LINE = ("usage: {prog} [-h] [--ros-args [-r FROM:=TO] [-r __ns:=/NS] [-p NAME:=VALUE] "
              "[--params-file FILE] [--log-level LEVEL] ...]")


def user_args(argv) -> list[str]:
    """Return the arguments of ``argv`` (program name first) that are not ROS arguments."""
    out, in_ros = [], False
    for a in argv[1:]:
        if a == "--ros-args":
            in_ros = True
        elif in_ros and a == "--":
            in_ros = False
        elif not in_ros:
            out.append(a)
    return out


def wants_help(argv) -> bool:
    """Whether ``argv`` asks for the usage (``-h`` or ``--help`` outside the ROS arguments)."""
    return any(a in ("-h", "--help") for a in user_args(argv))


def params_files(argv) -> list[str]:
    """Return the ``--params-file FILE`` arguments inside the ROS arguments of ``argv``."""
    out, in_ros = [], False
    for i, a in enumerate(argv[1:], start=1):
        if a == "--ros-args":
            in_ros = True
        elif in_ros and a == "--":
            in_ros = False
        elif in_ros and a == "--params-file":
            out.append(argv[i + 1] if i + 1 < len(argv) else "")
    return out


def _params_file_content_problem(path: str) -> str | None:
    """Why the file is not a parameter file (not YAML, not a mapping of nodes), or None; rcl checks the rest."""
    import yaml

    try:
        with open(path) as f:
            # composed, not constructed: launch_ros writes lists with python/tuple tags that rcl reads
            doc = yaml.compose(f, Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except OSError as exc:
        return f"--params-file {path}: cannot read it ({exc.strerror})"
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        return f"--params-file {path}: not YAML{where} ({getattr(exc, 'problem', None) or 'syntax error'})"
    if not isinstance(doc, yaml.MappingNode):
        return f"--params-file {path}: expected node names as keys, each with ros__parameters"
    return None


def params_file_problem(argv) -> str | None:
    """Return why a ``--params-file`` of ``argv`` cannot be used (missing, a folder, not YAML), or None."""
    for path in params_files(argv):
        if not path:
            return "--params-file needs a file name"
        if not os.path.exists(path):
            return f"--params-file {path}: no such file"
        if not os.path.isfile(path):
            return f"--params-file {path}: not a file"
        problem = _params_file_content_problem(path)
        if problem is not None:
            return problem
    return None


def _prog(argv, name: str) -> str:
    base = os.path.basename(argv[0]) if argv else ""
    if base in ("", "__main__.py", "-c", "-m"):
        return name
    return base[:-3] if base.endswith(".py") else base


def _param_specs(module) -> list:
    """Every ParamSpec of the module's constants (tuples or lists of them), in order, each name once."""
    from ccdmp_ros.ros.parameters import ParamSpec

    specs: dict[str, Any] = {}
    for value in vars(module).values() if module is not None else ():
        if isinstance(value, (tuple, list)) and value and all(isinstance(v, ParamSpec) for v in value):
            for spec in value:
                specs.setdefault(spec.name, spec)
    return list(specs.values())


def _plain_text(doc: str) -> str:
    """Return the docstring as plain text: without its numpydoc ``Parameters`` section and the reST markup."""
    lines, skipping = [], False
    doc_lines = inspect.cleandoc(doc).splitlines()
    for i, line in enumerate(doc_lines):
        underline = doc_lines[i + 1] if i + 1 < len(doc_lines) else ""
        if underline.strip() and set(underline.strip()) == {"-"} and line.strip():
            skipping = line.strip() == "Parameters"
        if not skipping:
            lines.append(line)
    text = "\n".join(lines).strip()
    text = re.sub(r":[a-z]+:`(~?)([^`]+)`", lambda m: m.group(2).split(".")[-1] if m.group(1) else m.group(2), text)
    return text.replace("``", "")


def _default_text(value) -> str:
    """Return a default as it is typed after ``-p NAME:=`` (YAML): ``true``, ``100.0``, ``'text'``, ``['/a']``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, list):
        return "[" + ", ".join(_default_text(v) for v in value) + "]"
    return repr(value)


def _type_word(spec) -> str:
    d = spec.default
    if isinstance(d, bool):
        return "bool"
    if isinstance(d, list):
        return "string array" if all(isinstance(v, str) for v in d) else "array"
    return {int: "integer", float: "double", str: "string"}.get(type(d), type(d).__name__)


def _param_lines(specs) -> list[str]:
    lines = []
    for spec in specs:
        flags = [_type_word(spec), f"default {_default_text(spec.default)}"] + (["read-only"] if spec.read_only else [])
        lines.append(f"  {spec.name} ({', '.join(flags)})")
        lines.append(f"      {spec.description}")
        if spec.constraints:
            lines.append(f"      constraints: {spec.constraints}")
    return lines


def _declared_interfaces(module) -> list[str]:
    """Return the lines of the module's ``PUBLISHES``, ``SUBSCRIBES`` and ``SERVICES``: ``(name, type, what)`` rows."""
    lines = []
    for attr, title in (("PUBLISHES", "publishes"), ("SUBSCRIBES", "subscribes to"), ("SERVICES", "services")):
        rows = getattr(module, attr, None) or ()
        if rows:
            lines.append(f"{title}:")
            lines += [f"  {row[0]} [{row[1]}]" + (f": {row[2]}" if len(row) > 2 and row[2] else "") for row in rows]
    return lines


def _interface_lines(module, specs) -> list[str]:
    """Return the node's topics and services: the module's declared ones, else its topic parameters."""
    lines = _declared_interfaces(module)
    if lines:
        return lines
    topics = [f"  {_default_text(s.default) if s.default else '(none by default)'} (parameter {s.name})"
              for s in specs if s.name.endswith(("_topic", "_topics"))]
    topics += [f"  {v} ({k})" for k, v in vars(module).items() if k.endswith("_TOPIC") and isinstance(v, str)]
    if not topics:
        return []
    return ["topics (relative names resolve in the node's namespace, ~/ under the node's name):", *topics]


def node_usage(factory: Callable[[], Any], name: str = "node", prog: str | None = None) -> str:
    """
    Return the ``--help`` text of a node executable, built without starting ROS.

    From the module that defines ``factory``: its docstring (what the node does, its topics,
    services and behaviour; the numpydoc ``Parameters`` section is replaced by the next part), every
    :class:`~ccdmp_ros.ros.parameters.ParamSpec` of its constants (type, default, read-only,
    description, constraints) and its topics and services (the module's ``PUBLISHES``,
    ``SUBSCRIBES`` and ``SERVICES``, sequences of ``(name, type, what)``, where it has them; else
    the topic parameters and ``*_TOPIC`` constants).
    """
    module = sys.modules.get(getattr(factory, "__module__", ""), None)
    specs = _param_specs(module)
    parts = [USAGE_LINE.format(prog=prog or name), "", _plain_text(getattr(module, "__doc__", None) or name)]
    if specs:
        parts += ["", f"parameters (--ros-args -p NAME:=VALUE, or a --params-file; at run time: "
                      f"ccdmp param set /{name} NAME VALUE):", *_param_lines(specs)]
    interfaces = _interface_lines(module, specs) if module is not None else []
    if interfaces:
        parts += ["", *interfaces]
    return "\n".join(parts)
