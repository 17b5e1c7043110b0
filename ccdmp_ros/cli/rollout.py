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
``ccdmp rollout``: run a model offline and write the follower's and the leader's poses.

:func:`rollout` is the job (keyword arguments, returns the JSON object the command prints);
:func:`main` is the argparse adapter.
"""
import json


def add_arguments(parser):
    """Add the ``rollout`` options to ``parser`` (an argparse (sub)parser); returns it."""
    parser.add_argument("model", metavar="MODEL.yaml", help="model file written by ccdmp learn")
    parser.add_argument("-o", "--output", required=True, metavar="OUT.csv",
                        help="pose CSV to write: t, the follower's pose, then the leader's (its folder must exist)")
    parser.add_argument("--leader", metavar="LEADER",
                        help="observed leader poses (CSV or BAG:TOPIC), held at their last sample; default: the "
                             "model's leader primitive generates the leader")
    parser.add_argument("--dt", type=float, default=0.01, metavar="S", help="sample period in s (default 0.01)")
    parser.add_argument("--duration", type=float, metavar="S",
                        help="seconds to generate (default: the observed leader's duration, else the model's "
                             "motion plus a fifth)")
    parser.add_argument("--follower-start", type=float, nargs=3, metavar=("X", "Y", "Z"),
                        help="the follower's global start position in m (default: the demonstration's start, "
                             "expressed in the leader's frame at t = 0); the demonstrated orientation is kept")
    parser.add_argument("--leader-goal", type=float, nargs=3, metavar=("X", "Y", "Z"),
                        help="move the leader primitive's goal (discrete) or anchor (periodic) to this position "
                             "in m; not with --leader")
    parser.add_argument("--tfr", type=float, default=1.0, metavar="R",
                        help="temporal factor ratio tau_f / tau_l (Fig. 6): larger gives more periodic cycles over "
                             "the same leader motion (default 1)")
    parser.add_argument("--amplitude", type=float, default=None, metavar="A",
                        help="scale of the periodic follower's amplitude (default 1); refused for a discrete "
                             "follower")
    parser.add_argument("--clock", choices=("time", "partner"), default="time",
                        help="what drives the canonical clock: elapsed time at the demonstrated pace (default), or "
                             "the partner given by --leader (its phase or progress, estimated from its poses "
                             "exactly as the ccdmp node does with clock_source partner)")
    return parser


def rollout(model, output, leader=None, dt=0.01, duration=None, follower_start=None, leader_goal=None, tfr=1.0,
            amplitude=None, clock="time") -> dict:
    """
    Roll the model file ``model`` out and write the poses to the CSV ``output``.

    Parameters
    ----------
    model, output : str or os.PathLike
        The model file to load, the pose CSV to write.
    leader : str or tuple, optional
        The observed leader (CSV path, ``BAG:TOPIC`` or ``(t, poses)``), held at its last sample;
        without it the model's leader primitive generates the leader.
    dt, duration : float
        Sample period and length (s; default: the model's own duration).
    follower_start, leader_goal : sequence of 3 float, optional
        The follower's global start position, the leader primitive's new goal position.
    tfr, amplitude : float
        Temporal factor ratio (Fig. 6) and the periodic follower's amplitude scale (None: 1, and
        no check that the follower is periodic).
    clock : {"time", "partner"}
        What drives the canonical clock (``partner`` needs ``leader``).

    Raises
    ------
    CCDMPError
        On bad options, options that would be ignored (``leader_goal`` with ``leader``,
        ``amplitude`` for a discrete follower), a missing output folder or a bad model.

    Returns
    -------
    dict
        The JSON object of ``ccdmp rollout``.

    """
    from ccdmp_ros.io.jobs import rollout_to_file

    return rollout_to_file(str(model), str(output), leader=leader, dt=dt, duration=duration,
                           follower_start=follower_start, leader_goal=leader_goal, tfr=tfr, amplitude=amplitude,
                           clock=clock)


def main(args) -> int:
    """Run :func:`rollout` and print its JSON object; return 0 (the argparse adapter)."""
    result = rollout(args.model, args.output, leader=args.leader, dt=args.dt, duration=args.duration,
                     follower_start=args.follower_start, leader_goal=args.leader_goal, tfr=args.tfr,
                     amplitude=args.amplitude, clock=args.clock)
    print(json.dumps(result))
    return 0
