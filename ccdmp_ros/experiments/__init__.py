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
The experiments of the paper's Section IV with this library (``ccdmp experiments``).

:data:`EXPERIMENTS` is the registry, in the order of the results page. Each module has
``compute()`` (the numbers, and the series its figure needs), ``plot(result, path)`` and
``run(out_dir) -> dict`` (compute, draw ``out_dir/FIGURE``, return its result row, see
:func:`ccdmp_ros.experiments.report.row`). The core never imports this package.
"""
import importlib
import json
from pathlib import Path
import time

from ccdmp_ros.core.errors import CCDMPError

#: Experiment names in the order of the issue; each is a module of this package.
EXPERIMENTS = ("handover", "docking", "goal3d", "wiping", "surface", "decomposition", "balls", "partner_clock", "nodes",
               "real_handovers")


def module(name):
    """Return the module of experiment ``name`` (a CCDMPError naming the known ones otherwise)."""
    if name not in EXPERIMENTS:
        raise CCDMPError(f"unknown experiment {name!r}; expected one of {', '.join(EXPERIMENTS)}")
    return importlib.import_module(f"ccdmp_ros.experiments.{name}")


def _previous(out):
    """Rows of an earlier run in ``out`` (kept when only some experiments run again)."""
    try:
        doc = json.loads((out / "results.json").read_text())
        return {r["name"]: r for r in doc.get("experiments", []) if r.get("name") in EXPERIMENTS}
    except (OSError, ValueError, AttributeError, TypeError):
        return {}


def run_all(out_dir, only=None, data=None):
    """
    Run the experiments (all, or those named in ``only``) and write the results.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Folder of the figures, ``results.json`` and ``results.md``; the page goes beside it
        (``docs/experiments`` -> ``docs/experiments.md``).
    only : sequence of str, optional
        Names from :data:`EXPERIMENTS`; the rows of the others are kept from an earlier run.
    data : str or os.PathLike, optional
        A recorded dataset's folder for the experiments that take one (``TAKES_DATA``: real_handovers).

    Returns
    -------
    list of dict
        The rows written, in registry order.

    """
    names = list(EXPERIMENTS) if not only else list(dict.fromkeys(only))
    modules = [module(n) for n in names]  # refuse a bad name before any work
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CCDMPError(f"cannot create {str(out)!r}: {exc.strerror or exc}") from exc
    rows = _previous(out) if only else {}
    t0 = time.monotonic()
    for m in modules:
        start = time.monotonic()
        try:
            r = m.run(out, data=data) if getattr(m, "TAKES_DATA", False) else m.run(out)
        except CCDMPError as exc:  # the core refused this experiment's data: a result, the others still run
            from ccdmp_ros.experiments import report

            r = report.failed(m, str(exc).splitlines()[0])
        r["wall_time_s"] = round(time.monotonic() - start, 2)
        rows[m.NAME] = r
    results = [rows[n] for n in EXPERIMENTS if n in rows]
    from ccdmp_ros.experiments import report

    report.write(results, out, wall_time_s=round(time.monotonic() - t0, 2))
    return results
