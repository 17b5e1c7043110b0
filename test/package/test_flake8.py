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
The code and docstring gates in one pass over the tree: ament_flake8 with ``setup.cfg`` [flake8].

ament_pep257's check (pydocstyle with every code but ament's ignore list) runs inside that pass, as
flake8-docstrings with ``docstring-convention = all`` and the same ignore list: one parse of each
file instead of two (ament_pep257 read the tree again, 12 s of a worker in ``make test``). The tests
below hold that the two gates are one: the same codes, and a docstring ament_pep257 refuses fails.
"""
import configparser
from pathlib import Path
import re

from ament_flake8.main import main_with_errors
from ament_pep257.main import _ament_ignore
import pytest

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]


def _flake8_config() -> configparser.SectionProxy:
    cfg = configparser.ConfigParser()
    cfg.read(ROOT / "setup.cfg")
    return cfg["flake8"]


@pytest.mark.flake8
@pytest.mark.pep257
@pytest.mark.linter
def test_flake8(monkeypatch):
    monkeypatch.chdir(ROOT)  # ament's linters check the current folder: the package root
    rc, errors = main_with_errors(argv=["--config", "setup.cfg"])
    assert rc == 0, \
        "Found %d code style errors / warnings:\n" % len(errors) + \
        "\n".join(errors)


@pytest.mark.pep257
@pytest.mark.linter
def test_the_docstring_codes_are_ament_pep257s():
    """flake8 checks every pydocstyle code but exactly ament_pep257's ignore list (its ``ament`` convention)."""
    section = _flake8_config()
    assert section["docstring-convention"] == "all"
    ignored = {c.strip() for c in section["extend-ignore"].split(",") if c.strip()}
    assert {c for c in ignored if c.startswith("D")} == set(_ament_ignore)


@pytest.mark.pep257
@pytest.mark.linter
def test_a_docstring_ament_pep257_refuses_fails_the_pass(tmp_path, monkeypatch):
    """D213 (summary not on the second line) and D400 (no period): pydocstyle's pep257 convention skips D213."""
    (tmp_path / "setup.cfg").write_text((ROOT / "setup.cfg").read_text())
    (tmp_path / "bad.py").write_text('"""A module."""\n\n\ndef f():\n    """Do it\n\n    at once.\n    """\n')
    monkeypatch.chdir(tmp_path)
    rc, errors = main_with_errors(argv=["--config", "setup.cfg", "bad.py"])
    codes = {m.group(1) for m in (re.search(r"\b(D\d{3})\b", e) for e in errors) if m}
    assert rc == 1 and {"D213", "D400"} <= codes, errors
