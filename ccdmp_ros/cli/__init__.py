"""The ``ccdmp`` command line: learn, rollout, demo, experiments, play, record, call.

Bad input prints one line ``ccdmp <command>: error: <reason>`` on stderr and exits with status 2.
The ROS subcommands import rclpy only when they run, so ``learn`` and ``rollout`` work anywhere.
"""
import argparse
import json
import sys

from ccdmp_ros.core.ccdmp import MODES
from ccdmp_ros.core.discrete_dmp import SCALING_MODES
from ccdmp_ros.core.errors import CCDMPError


def _learn(args):
    from ccdmp_ros.io.jobs import learn_to_file

    result = learn_to_file(args.mode, args.follower, args.leader, n_basis=args.basis, output=args.output,
                           leader_scaling=args.leader_scaling, follower_scaling=args.follower_scaling,
                           smoothing_s=args.smoothing)
    print(json.dumps(result))
    return 0


def _rollout(args):
    from ccdmp_ros.io.jobs import rollout_to_file

    result = rollout_to_file(args.model, args.output, leader=args.leader, dt=args.dt, duration=args.duration,
                             follower_start=args.follower_start, leader_goal=args.leader_goal,
                             tfr=args.tfr, amplitude=args.amplitude)
    print(json.dumps(result))
    return 0


def _demo(args):
    from ccdmp_ros.demo import run_demo

    print(json.dumps(run_demo(args.out)))
    return 0


def _experiments(args):
    import time

    from ccdmp_ros.experiments import run_all

    t0 = time.monotonic()
    rows = run_all(args.out, only=args.only)
    print(json.dumps({"out": args.out, "ran": args.only or [r["name"] for r in rows],
                      "experiments": [r["name"] for r in rows],
                      "claims_held": sum(c["holds"] for r in rows for c in r["claims"]),
                      "claims": sum(len(r["claims"]) for r in rows),
                      "failed": [r["name"] for r in rows if r["headline"].startswith("**failed**")],
                      "wall_time_s": round(time.monotonic() - t0, 2)}))
    # an experiment the core refused is written up, but the run is not a success
    return 1 if any(r["headline"].startswith("**failed**") for r in rows) else 0


def _ros_tool(name):
    def run(args):
        from ccdmp_ros.ros import tools as ros_tools

        return getattr(ros_tools, f"{name}_main")(args)
    return run


def build_parser():
    p = argparse.ArgumentParser(prog="ccdmp", description="Coordinate Change DMPs: learn, run and test.")
    sub = p.add_subparsers(dest="command", required=True)

    lp = sub.add_parser("learn", help="fit a CCDMP from one demonstration")
    lp.add_argument("--mode", required=True, choices=MODES)
    lp.add_argument("--leader", help="leader poses: CSV file or BAG:TOPIC")
    lp.add_argument("--follower", required=True, help="follower poses: CSV file or BAG:TOPIC")
    lp.add_argument("--basis", type=int, default=30, help="basis functions per primitive (default 30)")
    lp.add_argument("-o", "--output", required=True, help="model file to write (YAML)")
    lp.add_argument("--smoothing", type=float, metavar="S",
                    help="Savitzky-Golay window of the derivatives in seconds (default: 2 %% of the "
                         "demonstration's duration, at most 0.1 s)")
    lp.add_argument("--leader-scaling", choices=SCALING_MODES, default="rotation",
                    help="spatial scaling of a discrete leader (default rotation: frame independent)")
    lp.add_argument("--follower-scaling", choices=SCALING_MODES, default="approach",
                    help="spatial scaling of a discrete follower in the leader's frame (default approach: "
                         "sets off towards the goal, arrives from the demonstrated side)")
    lp.set_defaults(func=_learn)

    rp = sub.add_parser("rollout", help="generate the follower's trajectory from a model")
    rp.add_argument("model")
    rp.add_argument("-o", "--output", required=True, help="pose CSV to write")
    rp.add_argument("--leader", help="observed leader poses (CSV or BAG:TOPIC)")
    rp.add_argument("--dt", type=float, default=0.01, help="sample period in s (default 0.01)")
    rp.add_argument("--duration", type=float, help="seconds to generate")
    rp.add_argument("--follower-start", type=float, nargs=3, metavar=("X", "Y", "Z"))
    rp.add_argument("--leader-goal", type=float, nargs=3, metavar=("X", "Y", "Z"))
    rp.add_argument("--tfr", type=float, default=1.0, help="temporal factor ratio tau_f / tau_l (Fig. 6)")
    rp.add_argument("--amplitude", type=float, default=1.0, help="scale of the periodic follower's amplitude")
    rp.set_defaults(func=_rollout)

    dp = sub.add_parser("demo", help="the end-to-end handover demo over localhost DDS")
    dp.add_argument("--out", default="ccdmp-demo")
    dp.set_defaults(func=_demo)

    ep = sub.add_parser("experiments", help="regenerate the paper's experiments: figures and results table")
    ep.add_argument("--out", default="docs/experiments", help="folder of the figures and results (default "
                    "docs/experiments; the page goes beside it, docs/experiments.md)")
    ep.add_argument("--only", nargs="+", metavar="NAME", help="run only these experiments (the others' rows are kept)")
    ep.set_defaults(func=_experiments)

    try:
        from ccdmp_ros.ros import tools as ros_tools
    except ImportError:  # rclpy missing: the numerical commands still work
        ros_tools = None
    for name, helptext in (("play", "publish a bag's messages with their recorded timing"),
                           ("record", "record topics into a rosbag2 bag until interrupted"),
                           ("call", "set parameters, then call a std_srvs/Trigger service")):
        sp = sub.add_parser(name, help=helptext)
        if ros_tools is not None:
            getattr(ros_tools, f"add_{name}_arguments")(sp)
        sp.set_defaults(func=_ros_tool(name))
    return p


def main(argv=None):
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except CCDMPError as e:
        print(f"ccdmp {args.command}: error: {str(e).splitlines()[0]}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
