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
``ccdmp demo``: the end-to-end handover demo over localhost DDS (:mod:`ccdmp_ros.demo`).

:func:`run` is the job (returns the summary the command prints); :func:`main` is the argparse
adapter. The demo imports rclpy only when it runs.
"""
import json

DEFAULT_OUT = "ccdmp-demo"


def add_arguments(parser):
    """Add the ``demo`` options to ``parser`` (an argparse (sub)parser); returns it."""
    parser.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                        help=f"folder of the demo's bags, model, plot, summary and node logs (default {DEFAULT_OUT}; "
                             "created if missing, but the folder it goes into must exist)")
    return parser


def run(out=DEFAULT_OUT) -> dict:
    """
    Run the demo into the folder ``out``; returns the content of ``out/summary.json``.

    ``out`` is created if it is missing, but the folder it goes into must exist (CCDMPError
    otherwise, before anything starts): a typo must not create folders silently.
    """
    from ccdmp_ros.demo import run_demo
    from ccdmp_ros.io.files import check_parent_folder

    check_parent_folder(out, f"--out {out}")
    return run_demo(out)


def main(args) -> int:
    """Run :func:`run` and print the summary as JSON; return 0 (the argparse adapter)."""
    print(json.dumps(run(out=args.out)))
    return 0
