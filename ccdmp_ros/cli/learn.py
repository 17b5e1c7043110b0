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
``ccdmp learn``: fit a CCDMP from one demonstration or several and write the model file.

:func:`learn` is the job (keyword arguments, returns the JSON object the command prints);
:func:`main` is the argparse adapter. A fit that fails raises
:class:`~ccdmp_ros.core.errors.CCDMPError` and writes nothing.
"""
import json

from ccdmp_ros.cli.convert import add_import_arguments, import_options as import_options_of
from ccdmp_ros.core.ccdmp import MODES
from ccdmp_ros.core.discrete_dmp import SCALING_MODES
from ccdmp_ros.core.leader_frame import ATTACHMENTS

#: Default spatial scaling of a discrete leader: frame independent (it moves in the world).
LEADER_SCALING = "rotation"
#: Default spatial scaling of a discrete follower: sets off towards the goal, arrives from the
#: demonstrated side (it moves in the leader's frame).
FOLLOWER_SCALING = "approach"


def add_arguments(parser):
    """Add the ``learn`` options to ``parser`` (an argparse (sub)parser); returns it."""
    parser.add_argument("--mode", required=True, choices=MODES, metavar="MODE",
                        help="the leader's and the follower's primitive kinds: " + ", ".join(MODES)
                        + " (discrete-periodic without --leader decomposes the follower's trajectory)")
    parser.add_argument("--leader", metavar="LEADER", action="append",
                        help="leader poses: CSV file or BAG:TOPIC; repeat it with --follower for several "
                             "demonstrations (the i-th of each form one)")
    parser.add_argument("--follower", required=True, metavar="FOLLOWER", action="append",
                        help="follower poses: CSV file or BAG:TOPIC (repeatable, see --leader)")
    parser.add_argument("--basis", type=int, default=30, metavar="N",
                        help="basis functions per primitive (default 30)")
    parser.add_argument("-o", "--output", required=True, metavar="MODEL.yaml",
                        help="model file to write (YAML; its folder must exist)")
    parser.add_argument("--smoothing", type=float, metavar="S",
                        help="Savitzky-Golay window of the derivatives in seconds (default: 2 %% of the "
                             "demonstration's duration, at most 0.1 s)")
    parser.add_argument("--leader-scaling", choices=SCALING_MODES, default=LEADER_SCALING,
                        help="spatial scaling of a discrete leader (default rotation: frame independent)")
    parser.add_argument("--follower-scaling", choices=SCALING_MODES, default=FOLLOWER_SCALING,
                        help="spatial scaling of a discrete follower in the leader's frame (default approach: "
                             "sets off towards the goal, arrives from the demonstrated side)")
    parser.add_argument("--leader-frame", choices=ATTACHMENTS, default=None,
                        help="how the follower hangs on the leader: pose (its full pose, the paper's; the default), "
                             "heading (position and turn about the vertical) or position (a handed object, a hand "
                             "whose orientation does not matter); a position-only leader is always position")
    parser.add_argument("--leader-cutoff", type=float, metavar="HZ",
                        help="low-pass the leader's orientation at HZ before it becomes the follower's frame "
                             "(removes tracking noise, delays the frame by about 1/(2 pi HZ) s)")
    # no choices=: core.learning (scipy) is imported only when a verb learns; learn_ccdmp refuses
    # anything but its FOLLOWER_ENDS in one line
    parser.add_argument("--follower-end", default="rest", metavar="END",
                        help="where the follower's local motion ends: rest (where it comes to rest in the leader's "
                             "frame, default), closest (where it comes closest to the leader: a tracked hand that "
                             "takes an object), clip (the end of the clip)")
    parser.add_argument("--start", type=float, metavar="S",
                        help="cut every demonstration: keep from S seconds after its start")
    parser.add_argument("--end", type=float, metavar="S",
                        help="cut every demonstration: keep up to S seconds after its start")
    return add_import_arguments(parser)


def learn(mode, follower, output, leader=None, basis=30, smoothing=None, leader_scaling=LEADER_SCALING,
          follower_scaling=FOLLOWER_SCALING, import_options=None, leader_frame=None, leader_cutoff=None,
          follower_end="rest", start=None, end=None) -> dict:
    """
    Fit a model from one demonstration or several and write it to ``output``.

    Parameters
    ----------
    mode : str
        One of :data:`~ccdmp_ros.core.ccdmp.MODES`.
    follower, leader : str or tuple, or lists of them
        Sources: a pose CSV path, ``BAG:TOPIC``, or a ``(t, poses)`` tuple; no ``leader`` with
        ``discrete-periodic`` decomposes the follower. Lists: several demonstrations, the i-th
        follower with the i-th leader.
    output : str or os.PathLike
        The model file (YAML), written only after a successful fit.
    basis : int
        Basis functions per primitive.
    smoothing : float, optional
        Savitzky-Golay window of the derivatives (s).
    leader_scaling, follower_scaling : str
        Spatial scalings, one of :data:`~ccdmp_ros.core.discrete_dmp.SCALING_MODES`.
    import_options : ImportOptions, optional
        Read both sources as motion-capture recordings (:mod:`ccdmp_ros.io.recordings`); the
        result then has their import reports, ``follower_import`` and ``leader_import``.
    leader_frame : {"pose", "heading", "position"}, optional
        How the follower hangs on the leader (:mod:`ccdmp_ros.core.leader_frame`); default pose.
    leader_cutoff : float, optional
        Low-pass cut-off of the leader's orientation (Hz).
    follower_end : {"rest", "closest", "clip"}
        Where the follower's local motion ends (:func:`ccdmp_ros.core.learning.learn_ccdmp`).
    start, end : float, optional
        Cut every demonstration to this span (s after its start).

    Returns
    -------
    dict
        The JSON object of ``ccdmp learn``: model, mode, samples, measured reproduction errors, ...

    """
    from ccdmp_ros.io.jobs import learn_to_file

    one = {"follower": follower, "leader": leader}
    for key, value in one.items():  # a list of one is one demonstration
        if isinstance(value, list) and len(value) == 1:
            one[key] = value[0]
    return learn_to_file(mode, one["follower"], one["leader"], n_basis=basis, output=str(output),
                         leader_scaling=leader_scaling, follower_scaling=follower_scaling, smoothing_s=smoothing,
                         import_options=import_options, leader_frame=leader_frame, leader_cutoff_hz=leader_cutoff,
                         follower_end=follower_end, start_s=start, end_s=end)


def main(args) -> int:
    """Run :func:`learn` and print its JSON object; return 0 (the argparse adapter)."""
    result = learn(args.mode, args.follower, args.output, leader=args.leader, basis=args.basis,
                   smoothing=args.smoothing, leader_scaling=args.leader_scaling,
                   follower_scaling=args.follower_scaling, import_options=import_options_of(args),
                   leader_frame=args.leader_frame, leader_cutoff=args.leader_cutoff,
                   follower_end=args.follower_end, start=args.start, end=args.end)
    print(json.dumps(result))
    return 0
