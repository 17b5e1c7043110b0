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
``ccdmp experiments``: rerun the paper's experiments (:mod:`ccdmp_ros.experiments`).

:func:`run` is the job (returns the JSON object the command prints); :func:`main` is the argparse
adapter, whose status is 1 when an experiment failed (it is written up, but the run is not a
success).
"""
import json
import os
import time

from ccdmp_ros.core.errors import CCDMPError

DEFAULT_OUT = "docs/experiments"


def add_arguments(parser):
    """Add the ``experiments`` options to ``parser`` (an argparse (sub)parser); returns it."""
    parser.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                        help="folder of the figures and results (default docs/experiments; the page goes beside "
                             "it, docs/experiments.md; created if missing, but the folder it goes into must exist)")
    parser.add_argument("--only", nargs="+", metavar="NAME",
                        help="run only these experiments (the others' rows are kept)")
    parser.add_argument("--data", metavar="DIR",
                        help="the dynamic handover dataset's data/whole_motions folder for real_handovers (not "
                             "installed: no licence is stated); without it that experiment uses the KTH recording only")
    return parser


def _failed(row) -> bool:
    return row["headline"].startswith("**failed**")


def run(out=DEFAULT_OUT, only=None, data=None) -> dict:
    """
    Run the experiments (all, or the names in ``only``) into ``out`` and write the results.

    ``data`` is the dynamic handover dataset's folder for ``real_handovers`` (refused when it is not a folder).

    Returns
    -------
    dict
        ``out``, ``ran`` (the names asked for), ``experiments`` (the rows written), ``claims_held``,
        ``claims``, ``failed`` (experiments the core refused) and ``wall_time_s``.

    """
    from ccdmp_ros.experiments import run_all
    from ccdmp_ros.io.files import check_parent_folder

    if str(out) != DEFAULT_OUT:  # the default is the source tree's folder
        check_parent_folder(out, f"--out {out}")
    t0 = time.monotonic()
    if data is not None and not os.path.isdir(data):
        raise CCDMPError(f"--data {data}: not a folder (give the dynamic handover dataset's data/whole_motions)")
    rows = run_all(out, only=only, data=data)
    return {"out": str(out), "ran": list(only) if only else [r["name"] for r in rows],
            "experiments": [r["name"] for r in rows],
            "claims_held": sum(c["holds"] for r in rows for c in r["claims"]),
            "claims": sum(len(r["claims"]) for r in rows),
            "failed": [r["name"] for r in rows if _failed(r)],
            "wall_time_s": round(time.monotonic() - t0, 2)}


def main(args) -> int:
    """Run :func:`run` and print its JSON object; return 1 if an experiment failed (the argparse adapter)."""
    result = run(out=args.out, only=args.only, data=args.data)
    print(json.dumps(result))
    return 1 if result["failed"] else 0
