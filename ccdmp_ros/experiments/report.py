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
Results of the experiments: ``results.json``, ``results.md`` and the page ``docs/experiments.md``.

Every experiment's ``run`` returns one *row* (:func:`row`): its name, title, figure, a one-line
headline, its claims (each computed from the numbers, with the criterion in its text) and a
detail table. The numbers in all three files come from those rows; nothing is typed in.
"""
import inspect
import json
import os
from pathlib import Path
import re

from ccdmp_ros.experiments import demos

DPI = 90


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend, imported only when a figure is drawn."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def figure(nrows, ncols, size):
    """Return a figure and its grid of axes (``plt.subplots``) on the Agg backend."""
    return pyplot().subplots(nrows, ncols, figsize=size, dpi=DPI)


def save(fig, path, layout=True):
    """
    Write ``fig`` as a small PNG (256 colours: line plots lose nothing visible) and close it.

    ``layout=False`` keeps a layout the caller made.
    """
    import io

    import matplotlib.pyplot as plt
    from PIL import Image

    if layout:
        fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    buf.seek(0)
    tmp = Path(str(path) + ".tmp")
    Image.open(buf).convert("RGB").quantize(colors=256).save(tmp, format="png", optimize=True)
    os.replace(tmp, path)


def claim(text, holds, **values):
    """One claim: its text (with the criterion), whether it holds, the numbers it was judged on."""
    return {"claim": text, "holds": bool(holds), "values": {k: _plain(v) for k, v in values.items()}}


def row(module, headline, claims, columns, rows, numbers=None):
    """Return the result row of one experiment module (JSON-able); its setup is the module's docstring."""
    setup = markdown(inspect.cleandoc(module.__doc__ or "").split("\n", 1)[-1].strip())
    return {"name": module.NAME, "title": module.TITLE, "paper": module.PAPER, "figure": module.FIGURE,
            "setup": setup, "headline": headline, "claims": claims, "columns": list(columns),
            "rows": [[_plain(v) for v in r] for r in rows], "numbers": _plain(numbers or {})}


def _plain(v):
    """Numpy scalars and arrays as plain Python values (for JSON)."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    if hasattr(v, "tolist"):
        return v.tolist()
    return v


def markdown(text):
    """Return a docstring's reStructuredText roles and literals as Markdown."""
    text = re.sub(r":(?:func|class|data|meth|mod):`~?([\w.]+)`", lambda m: f"`{m.group(1).split('.')[-1]}`", text)
    return re.sub(r"``([^`]+)``", r"`\1`", text).replace("::\n", ":\n")


def definitions(doc):
    """Return the "Definitions" section of a numpydoc docstring as a Markdown list."""
    part = doc.split("Definitions\n-----------\n", 1)[-1]
    items, term = [], None
    for line in part.splitlines():
        if line.strip() and not line.startswith(" "):
            term = line.strip()
            items.append([term, ""])
        elif line.strip() and term is not None:
            items[-1][1] += " " + line.strip()
    return "\n".join(f"- **{t}**: {markdown(d.strip())}" for t, d in items)


def _missing(x):
    return x is None or (isinstance(x, float) and x != x)


def mm(x, digits=2):
    """Metres as millimetres text ("-" for None or NaN)."""
    return "-" if _missing(x) else f"{1e3 * x:.{digits}f}"


def num(x, digits=2):
    """Return a number as text ("-" for None or NaN)."""
    return "-" if _missing(x) else f"{x:.{digits}f}"


def failed(module, reason):
    """Return the row of an experiment that could not run: its reason, one claim that does not hold."""
    return row(module, f"**failed**: {reason}", [claim("the experiment runs", False, reason=reason)], [], [])


def _table(columns, rows):
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines)


def _held(r):
    n = sum(c["holds"] for c in r["claims"])
    return f"{n}/{len(r['claims'])}"


def summary_table(results):
    """One line per experiment: the results table of the issue."""
    rows = [[i + 1, r["title"], r["paper"], r["headline"], _held(r)] for i, r in enumerate(results)]
    return _table(["#", "experiment", "paper", "result", "claims held"], rows)


def section(r, figure_prefix):
    """Return the markdown section of one experiment: figure, claims, detail table."""
    out = [f"## {r['title']} ({r['paper']})", "", r.get("setup", ""), "",
           f"![{r['name']}]({figure_prefix}{r['figure']})", "", f"**Result.** {r['headline']}", ""]
    out += [f"- {'holds' if c['holds'] else '**does not hold**'}: {c['claim']}" for c in r["claims"]]
    out += ["", _table(r["columns"], r["rows"]) if r["columns"] else "", ""]
    return "\n".join(out)


def write(results, out_dir, page=None, wall_time_s=None):
    """
    Write ``results.json`` and ``results.md`` into ``out_dir`` and the page; return the page's path.

    The page defaults to the folder's name plus ``.md`` beside it, with links relative to it.
    """
    out = Path(out_dir)
    page = Path(page) if page is not None else out.with_suffix(".md")
    meta = {"generated_by": "ccdmp experiments", "demonstrations": demos.describe(),
            "wall_time_s": wall_time_s}
    _atomic(out / "results.json", json.dumps({"meta": meta, "experiments": results}, indent=1) + "\n")
    _atomic(out / "results.md", "# Results\n\n" + summary_table(results) + "\n")
    prefix = os.path.relpath(out, page.parent).replace(os.sep, "/") + "/"
    body = ["# Experiments: the paper's figures with this library", "",
            "Generated by `make experiments` (`ccdmp experiments`): every figure, number and "
            "verdict below is computed by "
            "`ccdmp_ros/experiments/` from generated data; `test/system/test_experiments.py` asserts "
            "the same claims.", "", meta["demonstrations"], "", summary_table(results), ""]
    body += [section(r, prefix) for r in results]
    from ccdmp_ros.experiments import metrics

    body += ["## Definitions (`ccdmp_ros/experiments/metrics.py`)", "", definitions(metrics.__doc__), ""]
    _atomic(page, "\n".join(body))
    update_readme(page.parent.parent / "README.md", results, page)
    return page


BEGIN, END = "<!-- experiments:begin -->", "<!-- experiments:end -->"


def update_readme(readme, results, page):
    """Replace the block between the markers of ``readme`` (if it has them) by the summary table."""
    try:
        text = Path(readme).read_text()
    except OSError:
        return False
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        return False
    link = os.path.relpath(page, Path(readme).parent).replace(os.sep, "/")
    rows = [[i + 1, f"[{r['title']}]({link}#{_anchor(r)})", r["paper"], r["headline"], _held(r)]
            for i, r in enumerate(results)]
    block = (f"{BEGIN}\n*Generated by `make experiments`. {demos.describe()}*\n\n"
             + _table(["#", "experiment", "paper", "result", "claims held"], rows) + "\n")
    _atomic(readme, text[:i] + block + text[j:])
    return True


def _anchor(r):
    """Return GitHub's anchor of an experiment's section heading."""
    head = f"{r['title']} ({r['paper']})".lower()
    return "".join(c for c in head.replace(" ", "-") if c.isalnum() or c in "-_")


def _atomic(path, text):
    tmp = Path(str(path) + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def equal_3d(ax, *point_sets):
    """Equal scales on a 3-D axis, a cube around all the points (n, >=3) given."""
    import numpy as np

    p = np.vstack([np.asarray(s)[:, :3] for s in point_sets])
    centre = (p.max(axis=0) + p.min(axis=0)) / 2
    half = float((p.max(axis=0) - p.min(axis=0)).max()) / 2 * 1.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(centre[2] - half, centre[2] + half)
    ax.set_box_aspect((1, 1, 1))
