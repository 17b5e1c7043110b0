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
The suite's own layout as gates: tests by module, no test importing another, every folder known.

Every module of ``ccdmp_ros/core``, ``io``, ``ros`` and ``nodes`` has ``test/<layer>/test_<module>.py``,
each module of msg_adapters one in ``test/adapters/``, and every verb of ``ccdmp`` its
``test/cli/test_<verb>.py`` (``demo`` and ``experiments``, which run the whole system, in
``test/system/``). Shared code lives in ``test/helpers/`` and conftest files.
"""

import ast
from pathlib import Path

from ccdmp_ros.cli import VERBS

TEST = Path(__file__).resolve().parents[1]
ROOT = TEST.parent
FOLDERS = {"core", "io", "adapters", "ros", "nodes", "cli", "system", "package", "helpers"}


def _test_modules():
    return sorted(p for p in TEST.rglob("test_*.py") if "__pycache__" not in p.parts)


def test_every_module_has_its_test_file():
    missing = []
    for layer in ("core", "io", "ros", "nodes"):
        for module in sorted((ROOT / "ccdmp_ros" / layer).glob("*.py")):
            if module.stem != "__init__" and not (TEST / layer / f"test_{module.stem}.py").is_file():
                missing.append(f"test/{layer}/test_{module.stem}.py")
    for module in sorted((ROOT / "msg_adapters").glob("*.py")):
        name = "msg_adapters" if module.stem == "__init__" else module.stem
        if not (TEST / "adapters" / f"test_{name}.py").is_file():
            missing.append(f"test/adapters/test_{name}.py")
    for verb in VERBS:
        if not any((TEST / folder / f"test_{verb}.py").is_file() for folder in ("cli", "system")):
            missing.append(f"test/cli/test_{verb}.py")
    assert not missing, f"modules without their test file: {missing}"


def test_no_test_imports_another_and_every_folder_is_known():
    tests = {p.stem for p in _test_modules()}
    wrong = []
    for path in _test_modules() + sorted((TEST / "helpers").glob("*.py")):
        rel = path.relative_to(TEST)
        if len(rel.parts) != 2 or rel.parts[0] not in FOLDERS:
            wrong.append(f"{rel}: not in one of the folders {sorted(FOLDERS)}")
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
                [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            wrong += [f"{rel}: imports the test module {n}" for n in names if n.split(".")[-1] in tests]
    assert not wrong, wrong


def test_basenames_are_unique():
    seen = {}
    for path in _test_modules():
        seen.setdefault(path.name, []).append(str(path.relative_to(TEST)))
    assert all(len(v) == 1 for v in seen.values()), {k: v for k, v in seen.items() if len(v) > 1}


def test_the_solo_pass_collects_every_solo_test():
    """``make test``'s second pass collects only SOLO_FILES: every file with a test marked ``solo`` is among them."""
    import re

    make = (TEST.parent / "Makefile").read_text(encoding="utf-8")
    listed = re.search(r"^SOLO_FILES := (.+)$", make, re.M).group(1).split()
    solo = re.compile(r"^\s*(@pytest\.mark\.solo\b|pytestmark\b.*\bsolo\b)", re.M)  # a decorator, or a module mark
    marked = {str(p.relative_to(TEST.parent)) for p in _test_modules() if solo.search(p.read_text("utf-8"))}
    covered = [m for m in marked if not any(m == f or m.startswith(f.rstrip("/") + "/") for f in listed)]
    assert not covered, f"tests marked solo outside SOLO_FILES (the solo pass would not run them): {covered}"
    assert "test/system" in listed  # conftest marks the system runs over DDS solo
