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
The ``ccdmp`` command line: learn, rollout, convert, demo, experiments, play, record, call, run, param, topic, bag.

One module per verb (``ccdmp_ros/cli/<verb>.py``), each with ``add_arguments(parser)``, a job
that takes keyword arguments (``learn.learn``, ``rollout.rollout``, ``demo.run``,
``experiments.run``, ...) and ``main(args)``, the argparse adapter. This module only builds the
parser and reports errors: bad input prints one line ``ccdmp <verb>: error: <reason>`` on stderr
and exits with status 2. The ROS verbs import rclpy only when they run, so ``learn``,
``rollout`` and ``bag info`` work anywhere. ``ccdmp --version`` prints the package's version.
"""
import argparse
import importlib
import os
import sys

from ccdmp_ros.core.errors import CCDMPError

#: The verbs in the order of ``ccdmp --help``, with their one-line help.
VERBS = {
    "learn": "fit a CCDMP from one demonstration",
    "rollout": "generate the follower's trajectory from a model",
    "convert": "import a motion-capture recording: clean it, write a pose CSV or a bag",
    "demo": "the end-to-end handover demo over localhost DDS",
    "experiments": "regenerate the paper's experiments: figures and results table",
    "play": "publish a bag's messages with their recorded timing",
    "record": "record topics into a rosbag2 bag until interrupted",
    "call": "set parameters, then call a std_srvs/Trigger service",
    "run": "start a run on a ccdmp node and wait: 0 reached, 1 aborted or timed out",
    "param": "get, set, list or describe a node's parameters",
    "topic": "list the topics, or echo one's messages",
    "bag": "information about a bag: storage, duration, topics",
}


def package_version() -> str:
    """Return the installed package's version (the source tree's when it is not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("ccdmp_ros")
    except PackageNotFoundError:
        from ccdmp_ros import __version__

        return __version__


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose errors are one line, ``ccdmp <verb>: error: <reason> (see ... --help)``, exit 2."""

    def error(self, message):
        """Print the one-line error on stderr and exit with status 2 (argparse prints the usage too)."""
        self.exit(2, f"{self.prog}: error: {' '.join(message.split())} (see {self.prog} --help)\n")

    def _parse_optional(self, arg_string):
        """Take ``-,x,y,...`` (a ``--columns`` value without a time column) as a value, not as an option."""
        if arg_string.startswith("-,"):
            return None
        return super()._parse_optional(arg_string)


def build_parser():
    """Return the ``ccdmp`` parser: one subparser per verb, whose ``func`` default is its ``main``."""
    parser = OneLineParser(prog="ccdmp", description="Coordinate Change DMPs: learn, run and test.")
    parser.add_argument("--version", action="version", version=f"ccdmp {package_version()}",
                        help="print the package's version and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="VERB")
    for name, helptext in VERBS.items():
        verb = importlib.import_module(f"ccdmp_ros.cli.{name}")  # each imports its heavy parts when it runs
        sp = sub.add_parser(name, help=helptext, description=helptext)
        verb.add_arguments(sp)
        sp.set_defaults(func=verb.main)
    return parser


def main(argv=None):
    """Run ``ccdmp`` with ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except CCDMPError as exc:  # chained errors may carry detail lines: the first is the reason
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        print(f"ccdmp {args.command}: error: {reason}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # the reader went away (``ccdmp topic echo ... | head``): stop quietly
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - the interpreter flushes it at exit
        except OSError:
            pass
        return 0
    except Exception as exc:  # noqa: B902 - never a traceback; CCDMP_DEBUG=1 shows it
        if os.environ.get("CCDMP_DEBUG"):
            raise
        text = " ".join(str(exc).split()) or "no message"
        print(f"ccdmp {args.command}: error: {type(exc).__name__}: {text} (CCDMP_DEBUG=1 shows the traceback)",
              file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
