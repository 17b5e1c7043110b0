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
The launch files in launch/: launched for real where ``launch_ros`` imports, read statically everywhere.

There is no ``launch``/``launch_ros`` wheel, so on this project's machines (ROS 2 from PyPI wheels) the
files cannot run. Everywhere, each file is parsed with :mod:`ast` and its ``Node(...)`` actions,
``DeclareLaunchArgument(...)`` and ``LaunchConfiguration(...)`` calls are followed back to literal values
(through local names, function parameters at their call sites, ``LaunchConfiguration(NAME).perform()``
to the argument's default, ``os.path.join`` and ``get_package_share_directory``): every package is
``ccdmp_ros``, every executable a ``console_scripts`` entry point of setup.py whose module's
``NODE_NAME`` is the node's ``name``, the nodes and namespaces are the documented ones, every parameter
file exists in config/ and loads as YAML whose ``/**`` keys match the launched nodes, every launch
argument has a default and a description and every one used is declared. A value the reader cannot
follow fails the test: the files are kept literal enough to be checked.

Where ``launch_ros`` imports and ccdmp_ros is installed in an ament prefix (``colcon build`` and a
sourced workspace), each file is also run by a ``LaunchService`` on a localhost-only domain until its
nodes are in the graph under their namespaced names with the parameters the arguments give.
"""

import ast
import asyncio
import os
from pathlib import Path
import re
import time

import pytest
import yaml

from helpers.code_shape import header_problem

try:
    import launch_ros  # noqa: F401  (only whether it imports)
except ImportError:
    HAVE_LAUNCH_ROS = False
else:
    HAVE_LAUNCH_ROS = True

ROOT = Path(__file__).resolve().parents[2]
LAUNCH_DIR = ROOT / "launch"
CONFIG_DIR = ROOT / "config"
PACKAGE = "ccdmp_ros"
SHARE = f"<share:{PACKAGE}>"

#: What each file starts (namespace, node name, executable), whatever its arguments; its parameter file;
#: the launch arguments it must offer.
EXPECTED = {
    "handover.launch.py": {
        "nodes": {("", "leader_tracker", "leader_tracker"), ("", "ccdmp", "ccdmp_node"),
                  ("", "ccdmp_learner", "ccdmp_learner")},
        "config": "handover.yaml",
        "arguments": {"namespace", "params_file", "model_path", "use_sim_time"},
    },
    "wiping.launch.py": {
        "nodes": {("", "leader_tracker", "leader_tracker"), ("", "ccdmp", "ccdmp_node"),
                  ("", "ccdmp_learner", "ccdmp_learner")},
        "config": "wiping.yaml",
        "arguments": {"namespace", "params_file", "model_path", "use_sim_time", "moving_surface"},
    },
    "two_arms.launch.py": {
        "nodes": {(ns, name, exe) for ns in ("/left", "/right")
                  for name, exe in (("leader_tracker", "leader_tracker"), ("ccdmp", "ccdmp_node"),
                                    ("ccdmp_learner", "ccdmp_learner"))},
        "config": "two_arms.yaml",
        "arguments": {"params_file", "left_model_path", "right_model_path", "use_sim_time"},
    },
}


class Unresolved(Exception):
    """A value in a launch file that the static reader cannot follow back to literals."""


def call_name(call):
    """Return the called name of ``call`` (``Node`` for ``Node(...)`` and ``launch_ros.actions.Node(...)``)."""
    func = call.func
    if isinstance(func, ast.Name):
        return func.id
    if isinstance(func, ast.Attribute):
        return func.attr
    return None


def dotted(expr):
    """Return the dotted name an expression spells (``os.path.join``), or None for anything else."""
    if isinstance(expr, ast.Name):
        return expr.id
    if isinstance(expr, ast.Attribute):
        base = dotted(expr.value)
        return None if base is None else f"{base}.{expr.attr}"
    return None


class LaunchFile:
    """
    A launch file read with :mod:`ast`, its values followed back to literals.

    Parameters
    ----------
    path : pathlib.Path
        The file.

    """

    def __init__(self, path):
        self.path = path
        self.text = path.read_text(encoding="utf-8")
        self.tree = ast.parse(self.text, filename=str(path))
        self.parent = {child: node for node in ast.walk(self.tree) for child in ast.iter_child_nodes(node)}
        self.functions = {f.name: f for f in self.tree.body if isinstance(f, ast.FunctionDef)}
        self.arguments = {}  # declared launch argument: its DeclareLaunchArgument call
        for call in self.calls("DeclareLaunchArgument"):
            self.arguments[self.argument_name(call)] = call
        self.used = {self.literal(c.args[0] if c.args else self.keyword(c, "variable_name"), c)
                     for c in self.calls("LaunchConfiguration")}

    def calls(self, name):
        """Return every call of ``name`` in the file, in source order."""
        found = [n for n in ast.walk(self.tree) if isinstance(n, ast.Call) and call_name(n) == name]
        return sorted(found, key=lambda n: (n.lineno, n.col_offset))

    def where(self, node):
        """Return ``file:line`` of ``node``."""
        return f"{self.path.name}:{getattr(node, 'lineno', '?')}"

    @staticmethod
    def keyword(call, name):
        """Return the expression of keyword ``name`` of ``call``, or None."""
        return next((k.value for k in call.keywords if k.arg == name), None)

    def literal(self, expr, call):
        """Return the string literal ``expr`` (an argument of ``call``); fail if it is anything else."""
        if not (isinstance(expr, ast.Constant) and isinstance(expr.value, str)):
            raise AssertionError(f"{self.where(call)}: {call_name(call)}(...) needs a string literal here, "
                                 f"not {ast.unparse(expr) if expr is not None else 'nothing'}")
        return expr.value

    def argument_name(self, call):
        """Return the name a ``DeclareLaunchArgument`` call declares."""
        return self.literal(call.args[0] if call.args else self.keyword(call, "name"), call)

    def function_of(self, node):
        """Return the function definition that contains ``node``, or None at module level."""
        while node in self.parent:
            node = self.parent[node]
            if isinstance(node, ast.FunctionDef):
                return node
        return None

    def resolve(self, expr, depth=0):
        """
        Return the values ``expr`` can have, followed back to literals.

        Parameters
        ----------
        expr : ast.expr
            An expression of the file.
        depth : int
            How deep the reader is already (it gives up at 30).

        Returns
        -------
        list
            The possible values (strings, or ``<share:PKG>/...`` for a package's share folder).

        Raises
        ------
        Unresolved
            For an expression the reader cannot follow.

        """
        if depth > 30:
            raise Unresolved(f"{self.where(expr)}: too deep")
        if isinstance(expr, ast.Constant):
            return [expr.value]
        if isinstance(expr, ast.Name):
            return self.resolve_name(expr, depth + 1)
        if isinstance(expr, ast.Call):
            return self.resolve_call(expr, depth + 1)
        raise Unresolved(f"{self.where(expr)}: {ast.unparse(expr)}")

    def resolve_name(self, name, depth):
        """Return the values of a name: its assignments, or its function's arguments at every call site."""
        scope = self.function_of(name)
        values = []
        for body in ([scope] if scope is not None else []) + [self.tree]:
            for node in ast.walk(body) if body is scope else body.body:
                if isinstance(node, ast.Assign) and any(isinstance(t, ast.Name) and t.id == name.id
                                                        for t in node.targets):
                    values += self.resolve(node.value, depth)
            if values:
                return values
            if body is scope and name.id in [a.arg for a in scope.args.args]:
                return self.resolve_parameter(scope, name.id, depth)
        raise Unresolved(f"{self.where(name)}: {name.id} is not assigned")

    def resolve_parameter(self, function, name, depth):
        """Return the values parameter ``name`` of ``function`` gets at the function's call sites."""
        index = [a.arg for a in function.args.args].index(name)
        values = []
        sites = [c for c in self.calls(function.name) if isinstance(c.func, ast.Name)]
        if not sites:
            raise Unresolved(f"{self.where(function)}: {function.name}() is never called")
        for call in sites:
            arg = call.args[index] if index < len(call.args) else self.keyword(call, name)
            if arg is None:
                raise Unresolved(f"{self.where(call)}: {function.name}() without {name}")
            values += self.resolve(arg, depth)
        return values

    def resolve_call(self, call, depth):
        """Return the values of the calls the launch files use: LaunchConfiguration, os.path.join, ..."""
        name = call_name(call)
        if name == "LaunchConfiguration":
            argument = self.literal(call.args[0] if call.args else self.keyword(call, "variable_name"), call)
            if argument not in self.arguments:
                raise AssertionError(f"{self.where(call)}: launch argument {argument!r} is not declared")
            default = self.keyword(self.arguments[argument], "default_value")
            if default is None:
                raise AssertionError(f"{self.where(call)}: launch argument {argument!r} has no default_value")
            return self.resolve(default, depth)
        if name == "perform" and isinstance(call.func.value, ast.Call):
            return self.resolve(call.func.value, depth)
        if dotted(call.func) == "os.path.join":
            parts = [self.resolve(a, depth) for a in call.args]
            joined = [""]
            for options in parts:
                joined = [f"{j}/{o}" if j else str(o) for j in joined for o in options]
            return joined
        if name == "get_package_share_directory":
            return [f"<share:{v}>" for v in self.resolve(call.args[0], depth)]
        raise Unresolved(f"{self.where(call)}: {ast.unparse(call)}")

    def values(self, call, keyword):
        """Return the values of keyword ``keyword`` of ``call``; fail where it is missing or cannot be followed."""
        expr = self.keyword(call, keyword)
        assert expr is not None, f"{self.where(call)}: {call_name(call)}(...) without {keyword}="
        try:
            return self.resolve(expr)
        except Unresolved as e:
            raise AssertionError(f"{keyword}= cannot be followed to literals: {e}") from None

    def parameter_files(self, call):
        """Return the parameter files a Node call gives (dictionaries of values are left out)."""
        params = self.keyword(call, "parameters")
        assert isinstance(params, ast.List), f"{self.where(call)}: parameters= must be a list literal"
        files = []
        for element in params.elts:
            try:
                files += self.resolve(element)
            except Unresolved:  # a dictionary of values (use_sim_time, model_path, ...)
                continue
        return files


def entry_points():
    """Return setup.py's ``console_scripts`` as ``{executable: module}``."""
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    scripts = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    for item in value.elts:
                        exe, target = (s.strip() for s in item.value.split("="))
                        scripts[exe] = target.split(":")[0]
    assert {"leader_tracker", "ccdmp_node", "ccdmp_learner"} <= set(scripts), scripts
    return scripts


def node_name_of(module):
    """Return the ``NODE_NAME`` a node module defines, read from its source."""
    path = ROOT.joinpath(*module.split(".")).with_suffix(".py")
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "NODE_NAME" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError(f"{path} defines no NODE_NAME")


def launched_nodes(lf):
    """
    Return what the ``Node`` actions of a launch file start, checked against setup.py and the node modules.

    Parameters
    ----------
    lf : LaunchFile
        The launch file.

    Returns
    -------
    dict
        ``{(namespace, name, executable): [parameter files]}``.

    """
    scripts = entry_points()
    nodes = {}
    calls = lf.calls("Node")
    assert calls, f"{lf.path.name} starts no Node"
    for call in calls:
        packages = lf.values(call, "package")
        assert set(packages) == {PACKAGE}, f"{lf.where(call)}: package {packages}, not {PACKAGE!r}"
        for exe in lf.values(call, "executable"):
            assert exe in scripts, (f"{lf.where(call)}: executable {exe!r} is not a console_scripts entry "
                                    f"point of setup.py ({sorted(scripts)})")
            assert scripts[exe].startswith("ccdmp_ros.nodes."), f"{lf.where(call)}: {exe!r} is not a node"
            for name in lf.values(call, "name"):
                assert name == node_name_of(scripts[exe]), \
                    f"{lf.where(call)}: {exe} is node {node_name_of(scripts[exe])!r}, launched as {name!r}"
                for namespace in lf.values(call, "namespace"):
                    nodes.setdefault((namespace, name, exe), []).extend(lf.parameter_files(call))
    return nodes


def config_path(value, where):
    """Return the file in config/ that an installed parameter file path names."""
    prefix = f"{SHARE}/config/"
    assert isinstance(value, str) and value.startswith(prefix), \
        f"{where}: parameter file {value!r} is not in get_package_share_directory({PACKAGE!r})/config"
    path = CONFIG_DIR / value[len(prefix):]
    assert path.is_file(), f"{where}: parameter file {path.relative_to(ROOT)} does not exist"
    return path


def check_config_keys(path, nodes):
    """Check that the YAML keys of a parameter file are ``/**`` keys matching the launched nodes."""
    with open(path, encoding="utf-8") as f:
        doc = yaml.safe_load(f)
    assert isinstance(doc, dict) and doc, f"{path.name}: not a YAML mapping"
    pairs = {(ns or "/", name) for ns, name, _exe in nodes}
    names = {name for _ns, name in pairs}
    for key, value in doc.items():
        assert isinstance(value, dict) and isinstance(value.get("ros__parameters"), dict), \
            f"{path.name}: {key!r} has no ros__parameters mapping"
        if key == "/**":
            continue
        wildcard = re.fullmatch(r"/\*\*/([A-Za-z_]\w*)", key)
        if wildcard:
            assert wildcard.group(1) in names, f"{path.name}: key {key!r} matches no launched node ({names})"
            continue
        full = re.fullmatch(r"(/[A-Za-z_]\w*)+/([A-Za-z_]\w*)", key)
        assert full, f"{path.name}: key {key!r} is neither /** nor /**/NODE nor /NAMESPACE/NODE"
        ns, name = key.rsplit("/", 1)
        assert (ns, name) in pairs, f"{path.name}: key {key!r} matches no launched node ({sorted(pairs)})"
    for ns, name in pairs:
        keys = {f"/**/{name}", f"{ns.rstrip('/')}/{name}"}
        assert keys & set(doc), f"{path.name}: nothing for node {ns.rstrip('/')}/{name} (keys {sorted(keys)})"


def check_arguments(lf, required):
    """Check that every launch argument has a default and a description, and every one used is declared."""
    assert lf.arguments, f"{lf.path.name} declares no launch argument"
    for name, call in lf.arguments.items():
        assert lf.keyword(call, "default_value") is not None, f"{lf.where(call)}: {name!r} has no default_value"
        description = lf.keyword(call, "description")
        text = lf.literal(description, call) if description is not None else ""
        assert len(text.strip()) >= 10, f"{lf.where(call)}: launch argument {name!r} has no description"
    assert lf.used <= set(lf.arguments), f"{lf.path.name}: used, not declared: {sorted(lf.used - set(lf.arguments))}"
    assert set(lf.arguments) <= lf.used, f"{lf.path.name}: declared, never used: {sorted(set(lf.arguments) - lf.used)}"
    missing = sorted(required - set(lf.arguments))
    assert not missing, f"{lf.path.name}: missing launch arguments {missing}"


def test_launch_folder_holds_the_documented_files():
    """Every launch file in launch/ is one this test checks, and each of them is there."""
    assert sorted(p.name for p in LAUNCH_DIR.glob("*.py")) == sorted(EXPECTED)


@pytest.mark.parametrize("filename", sorted(EXPECTED))
def test_launch_file_statically(filename):
    """Executables, node names, namespaces, parameter files and launch arguments of one launch file."""
    lf = LaunchFile(LAUNCH_DIR / filename)
    expected = EXPECTED[filename]
    assert header_problem(lf.text) is None, f"{filename}: {header_problem(lf.text)}"
    generate = lf.functions.get("generate_launch_description")
    assert generate is not None and not generate.args.args, f"{filename}: no generate_launch_description()"
    for call in lf.calls("get_package_share_directory"):
        assert lf.resolve(call.args[0]) == [PACKAGE], f"{lf.where(call)}: not the share folder of {PACKAGE}"

    nodes = launched_nodes(lf)
    assert set(nodes) == expected["nodes"], \
        f"{filename}: starts {sorted(nodes)}, documented {sorted(expected['nodes'])}"
    check_arguments(lf, expected["arguments"])
    for key, files in nodes.items():
        paths = {config_path(v, f"{filename} {key}") for v in files}
        assert paths == {CONFIG_DIR / expected["config"]}, f"{filename}: {key} reads {sorted(paths)}"
    check_config_keys(CONFIG_DIR / expected["config"], nodes)
    if "namespace" in lf.arguments:  # by default no namespace: every name stays the global one
        assert lf.resolve(lf.keyword(lf.arguments["namespace"], "default_value")) == [""]


def test_setup_installs_launch_and_config_files():
    """setup.py's data_files put launch/*.launch.py and config/*.yaml where ros2 launch and the files look."""
    tree = ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))
    constants = {t.id: n.value.value for n in tree.body if isinstance(n, ast.Assign)
                 for t in n.targets if isinstance(t, ast.Name) and isinstance(n.value, ast.Constant)}

    def text(expr):
        if isinstance(expr, ast.Constant):
            return expr.value
        if isinstance(expr, ast.Name):
            return constants[expr.id]
        assert isinstance(expr, ast.BinOp) and isinstance(expr.op, ast.Add), ast.unparse(expr)
        return text(expr.left) + text(expr.right)

    data_files = next(k.value for n in ast.walk(tree) if isinstance(n, ast.Call)
                      for k in n.keywords if k.arg == "data_files")
    installed = {}
    for entry in data_files.elts:
        target, sources = entry.elts
        assert isinstance(sources, (ast.Call, ast.List)), ast.unparse(sources)  # glob("...") or a list
        patterns = [text(sources.args[0])] if isinstance(sources, ast.Call) else [text(e) for e in sources.elts]
        installed.setdefault(text(target), set()).update(p.relative_to(ROOT) for pattern in patterns
                                                         for p in ROOT.glob(pattern))
    assert installed.get(f"share/{PACKAGE}/launch") >= {Path("launch") / f for f in EXPECTED}, installed
    assert installed.get(f"share/{PACKAGE}/config") >= {Path("config") / e["config"] for e in EXPECTED.values()}


# --- launched for real (a full ROS 2 install: launch_ros, and ccdmp_ros built and sourced) ---

#: (file, launch arguments, nodes expected in the graph as (namespace, name), parameters expected).
LIVE_CASES = [
    ("handover.launch.py", {},
     {("/", "leader_tracker"), ("/", "ccdmp"), ("/", "ccdmp_learner")},
     {"/ccdmp": {"model_path": "ccdmp_models/handover.yaml", "use_sim_time": False}}),
    ("handover.launch.py", {"namespace": "/arm", "model_path": "other/handover.yaml", "start_learner": "false",
                            "use_sim_time": "true"},
     {("/arm", "leader_tracker"), ("/arm", "ccdmp")},
     {"/arm/ccdmp": {"model_path": "other/handover.yaml", "use_sim_time": True},
      "/arm/leader_tracker": {"use_sim_time": True}}),
    ("wiping.launch.py", {},
     {("/", "ccdmp"), ("/", "ccdmp_learner")},
     {"/ccdmp": {"leader_source": "auto"}, "/ccdmp_learner": {"leader_topic": ""}}),
    ("wiping.launch.py", {"moving_surface": "true", "surface_topic": "/back/pose"},
     {("/", "leader_tracker"), ("/", "ccdmp"), ("/", "ccdmp_learner")},
     {"/ccdmp": {"leader_source": "topic"}, "/ccdmp_learner": {"leader_topic": "/back/pose"},
      "/leader_tracker": {"partner_topics": ["/back/pose"]}}),
    ("two_arms.launch.py", {"right_model_path": "other/right.yaml"},
     {(ns, name) for ns in ("/left", "/right") for name in ("leader_tracker", "ccdmp", "ccdmp_learner")},
     {"/left/ccdmp": {"model_path": "ccdmp_models/left/handover.yaml"},
      "/right/ccdmp": {"model_path": "other/right.yaml"},
      "/left/ccdmp_learner": {"model_dir": "ccdmp_models/left"}}),
]


def installed_share():
    """Return ccdmp_ros's installed share folder, or skip when ccdmp_ros is not in an ament prefix."""
    from ament_index_python.packages import get_package_share_directory, PackageNotFoundError

    try:
        return get_package_share_directory(PACKAGE)
    except PackageNotFoundError:
        pytest.skip("ccdmp_ros is not installed in an ament prefix (colcon build, then source install/setup.bash)")


async def launch_until(service, done, timeout):
    """Run ``service`` until ``done()`` (a blocking check, run off the loop) is true or ``timeout`` passes."""
    loop = asyncio.get_running_loop()
    task = asyncio.ensure_future(service.run_async())
    deadline = time.monotonic() + timeout
    ok = False
    try:
        while not ok and not task.done() and time.monotonic() < deadline:
            await asyncio.sleep(0.25)
            ok = await loop.run_in_executor(None, done)
    finally:
        pending = service.shutdown()
        if pending is not None:
            await pending
        await asyncio.wait_for(task, 30)
    return ok


@pytest.mark.dds
@pytest.mark.skipif(not HAVE_LAUNCH_ROS, reason="no launch_ros here (no wheel; a full ROS 2 install has it)")
@pytest.mark.parametrize("filename, arguments, nodes, params", LIVE_CASES,
                         ids=[f"{c[0]}-{'-'.join(c[1]) or 'defaults'}" for c in LIVE_CASES])
def test_launch_file_runs(filename, arguments, nodes, params, ros_domain, tmp_path, monkeypatch):
    """A LaunchService runs the installed file: its nodes come up namespaced, with the arguments' values."""
    from launch import LaunchDescription, LaunchService
    from launch.actions import IncludeLaunchDescription, RegisterEventHandler
    from launch.event_handlers import OnProcessExit
    from launch.launch_description_sources import PythonLaunchDescriptionSource

    from ccdmp_ros.ros.session import RosSession

    path = os.path.join(installed_share(), "launch", filename)
    assert os.path.isfile(path), f"{path} is not installed"
    monkeypatch.chdir(tmp_path)  # the nodes' relative paths (ccdmp_models/...) land here
    service = LaunchService(noninteractive=True)
    exits = []  # a node that ends while the test waits fails it at once
    service.include_launch_description(LaunchDescription([
        RegisterEventHandler(OnProcessExit(on_exit=lambda event, _context: exits.append(
            f"{event.action.name} exited with {event.returncode}"))),
        IncludeLaunchDescription(PythonLaunchDescriptionSource(path), launch_arguments=list(arguments.items()))]))
    # the fixture's domain as it is (RosHarness moves ids from 80 up, which a CCDMP_TEST_DOMAIN_BASE can reach)
    h = RosSession("launch_probe", domain_id=ros_domain, executor="single", spin_thread=True)
    seen, got, died = set(), {}, []

    def done():
        if exits:  # the exits while waiting (at the end, launch stops every node)
            died.extend(exits)
            return True
        seen.update(h.node.get_node_names_and_namespaces())
        if not {(name, ns) for ns, name in nodes} <= seen:
            return False
        for node, values in params.items():
            got[node] = dict(zip(values, h.get_params(node, list(values), timeout=10)))
        return True

    loop = asyncio.new_event_loop()
    try:
        ok = loop.run_until_complete(launch_until(service, done, timeout=40))
    finally:
        loop.close()
        h.close()
    launched = {(ns, name) for name, ns in seen if name != "launch_probe"}
    assert not died and ok, \
        f"{filename} {arguments}: {died}; expected {sorted(nodes)}, the graph had {sorted(launched)}"
    assert launched == nodes, f"{filename} {arguments}: other nodes came up: {sorted(launched - nodes)}"
    for node, values in params.items():
        assert got[node] == values, (node, got[node])
