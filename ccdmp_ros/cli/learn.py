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
``ccdmp learn``: fit a CCDMP from one demonstration and write the model file.

:func:`learn` is the job (keyword arguments, returns the JSON object the command prints);
:func:`main` is the argparse adapter. A fit that fails raises
:class:`~ccdmp_ros.core.errors.CCDMPError` and writes nothing.
"""
import json

from ccdmp_ros.cli.convert import add_import_arguments, import_options as import_options_of
from ccdmp_ros.core.ccdmp import MODES
from ccdmp_ros.core.discrete_dmp import SCALING_MODES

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
    parser.add_argument("--leader", metavar="LEADER", help="leader poses: CSV file or BAG:TOPIC")
    parser.add_argument("--follower", required=True, metavar="FOLLOWER",
                        help="follower poses: CSV file or BAG:TOPIC")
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
    return add_import_arguments(parser)


def learn(mode, follower, output, leader=None, basis=30, smoothing=None, leader_scaling=LEADER_SCALING,
          follower_scaling=FOLLOWER_SCALING, import_options=None) -> dict:
    """
    Fit a model from one demonstration and write it to ``output``.

    Parameters
    ----------
    mode : str
        One of :data:`~ccdmp_ros.core.ccdmp.MODES`.
    follower, leader : str or tuple
        Sources: a pose CSV path, ``BAG:TOPIC``, or a ``(t, poses)`` tuple; no ``leader`` with
        ``discrete-periodic`` decomposes the follower.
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

    Returns
    -------
    dict
        The JSON object of ``ccdmp learn``: model, mode, samples, measured reproduction errors, ...

    """
    from ccdmp_ros.io.jobs import learn_to_file

    return learn_to_file(mode, follower, leader, n_basis=basis, output=str(output), leader_scaling=leader_scaling,
                         follower_scaling=follower_scaling, smoothing_s=smoothing, import_options=import_options)


def main(args) -> int:
    """Run :func:`learn` and print its JSON object; return 0 (the argparse adapter)."""
    result = learn(args.mode, args.follower, args.output, leader=args.leader, basis=args.basis,
                   smoothing=args.smoothing, leader_scaling=args.leader_scaling,
                   follower_scaling=args.follower_scaling, import_options=import_options_of(args))
    print(json.dumps(result))
    return 0
