"""
``ccdmp demo``: the end-to-end handover demo over localhost DDS (:mod:`ccdmp_ros.demo`).

:func:`run` is the job (returns the summary the command prints); :func:`main` is the argparse
adapter. The demo imports rclpy only when it runs.
"""
import json

DEFAULT_OUT = "ccdmp-demo"


def add_arguments(parser):
    """Add the ``demo`` options to ``parser`` (an argparse (sub)parser); returns it."""
    parser.add_argument("--out", default=DEFAULT_OUT, help=f"output folder (default {DEFAULT_OUT})")
    return parser


def run(out=DEFAULT_OUT) -> dict:
    """Run the demo into the folder ``out``; returns the content of ``out/summary.json``."""
    from ccdmp_ros.demo import run_demo

    return run_demo(out)


def main(args) -> int:
    """Run :func:`run` and print the summary as JSON; return 0 (the argparse adapter)."""
    print(json.dumps(run(out=args.out)))
    return 0
