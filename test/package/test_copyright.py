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
Every source file starts with the project's copyright notice and Apache-2.0 license header.

The test does both checks for a reason. On a full ROS 2 install it also runs ament_copyright, the
check ``ros2 pkg create`` generates and ROS users and build farms run. ament_copyright has no
PyPI wheel, so on this project's machines (ROS 2 from PyPI wheels) it cannot run; the test's own
check runs everywhere, and is stricter: the header must be the first lines of every ``.py`` file
under ccdmp_ros/, msg_adapters/, test/, benchmarks/, docs/ and of setup.py (which ament_copyright
skips beside a package.xml), word for word, and LICENSE must be the Apache License 2.0 that
package.xml and setup.py declare.
"""
from pathlib import Path

import pytest

from helpers.code_shape import header_problem

try:
    from ament_copyright.main import main as ament_copyright
except ImportError:  # no ament_copyright wheel on PyPI: the own check below stands alone
    ament_copyright = None

ROOT = Path(__file__).resolve().parents[2]
SOURCE_DIRS = ("ccdmp_ros", "msg_adapters", "test", "benchmarks", "docs")


def source_files():
    """Return the package's Python source files, relative to the package root."""
    files = [ROOT / "setup.py"]
    for folder in SOURCE_DIRS:
        files += (p for p in (ROOT / folder).rglob("*.py") if "__pycache__" not in p.parts)
    return sorted(p.relative_to(ROOT) for p in files)


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright(monkeypatch):
    monkeypatch.chdir(ROOT)  # ament's linters check the current folder: the package root
    if ament_copyright is not None:
        rc = ament_copyright(argv=[".", "test"])
        assert rc == 0, "Found errors"
    files = source_files()
    assert len(files) > 50, files
    problems = [f"{path}: {problem}" for path in files
                if (problem := header_problem((ROOT / path).read_text(encoding="utf-8"))) is not None]
    assert not problems, "\n".join(problems)
    license_text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert "Apache License" in license_text and "Version 2.0, January 2004" in license_text
