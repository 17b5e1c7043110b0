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
The architecture as gates.

Imports only go down the layers, the core needs only numpy and scipy, core and I/O work without rclpy, and functions
stay small (docs/architecture.md).
"""
import ast
import os
import subprocess
import sys

import pytest

from helpers.code_shape import oversized, python_files, ROOT

#: The layers from the bottom up; a module may import its own layer and the ones below.
LAYERS = ("core", "io", "ros", "nodes", "cli")
#: Applications on top of every layer (they may import anything, nothing imports them but the CLI).
APPS = ("demo", "experiments")


def _layer(path):
    rel = os.path.relpath(path, os.path.join(ROOT, "ccdmp_ros")).split(os.sep)
    return rel[0] if len(rel) > 1 else None


def _imports(path):
    with open(path) as f:
        tree = ast.parse(f.read(), path)
    for node in ast.walk(tree):  # lazy imports inside functions count too
        if isinstance(node, ast.Import):
            for a in node.names:
                yield node.lineno, a.name
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.lineno, node.module
            for a in node.names:
                yield node.lineno, f"{node.module}.{a.name}"


def _target_layer(module):
    parts = module.split(".")
    if parts[0] != "ccdmp_ros" or len(parts) < 2:
        return None
    return parts[1]


def test_imports_only_go_down_the_layers():
    faults = []
    for path in python_files(packages=("ccdmp_ros",)):
        own = _layer(path)
        if own not in LAYERS:
            continue
        for line, module in _imports(path):
            target = _target_layer(module)
            if target in APPS or (target in LAYERS and LAYERS.index(target) > LAYERS.index(own)):
                if not (own == "cli" and target in APPS):  # the command line runs the applications
                    faults.append(f"{os.path.relpath(path, ROOT)}:{line} ({own}) imports {module}")
    assert not faults, "imports that climb the layers:\n" + "\n".join(faults)


def test_msg_adapters_depend_only_on_the_core():
    faults = [f"{os.path.relpath(p, ROOT)}:{line} imports {m}" for p in python_files(packages=("msg_adapters",))
              for line, m in _imports(p) if _target_layer(m) not in (None, "core")]
    assert not faults, "\n".join(faults)


def _modules(layer):
    base = os.path.join(ROOT, "ccdmp_ros", layer)
    return sorted("ccdmp_ros." + layer + "." + n[:-3] for n in os.listdir(base) if n.endswith(".py")
                  and n != "__init__.py")


BLOCK = """
import sys
class _Blocked:
    def __init__(self, names):
        self.names = names
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in self.names:
            raise ImportError(name + " is blocked in this test")
sys.meta_path.insert(0, _Blocked({blocked!r}))
import importlib
for m in {modules!r}:
    importlib.import_module(m)
"""


@pytest.mark.parametrize("layer, blocked", [
    ("core", ["rclpy", "yaml", "rosbags", "matplotlib", "geometry_msgs", "msg_adapters"]),
    ("io", ["rclpy", "matplotlib", "geometry_msgs"]),
])
def test_core_and_io_import_without_ros(layer, blocked):
    """
    Every core module imports with rclpy, file formats and plotting made unimportable (numpy and scipy only).

    Every I/O module with rclpy made unimportable.
    """
    modules = _modules(layer)
    assert len(modules) >= 4, modules
    code = BLOCK.format(blocked=blocked, modules=modules)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]


def test_public_api():
    import ccdmp_ros

    for name in ccdmp_ros.__all__:
        assert getattr(ccdmp_ros, name) is not None, name
    with pytest.raises(AttributeError):
        ccdmp_ros.no_such_thing  # noqa: B018


def test_functions_stay_small():
    """No function over about 60 lines or with more than about 12 branches (code_shape.py)."""
    assert not oversized(), "\n".join(oversized())
