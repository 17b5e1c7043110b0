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
Two arms: a ``leader_tracker``, a ``ccdmp`` and a ``ccdmp_learner`` in ``/left`` and in ``/right``, one partner.

On a full ROS 2 Jazzy install, after ``colcon build`` and sourcing the workspace::

    ros2 launch ccdmp_ros two_arms.launch.py
    ros2 launch ccdmp_ros two_arms.launch.py left_model_path:=/data/left.yaml right_model_path:=/data/right.yaml

The six nodes read config/two_arms.yaml: its ``/**`` and ``/**/NODE`` values apply to both arms, its
``/left/NODE`` and ``/right/NODE`` values (the models) to one. Both trackers follow the one partner on
``/partner/pose``. Each arm's names live in its namespace: ``/left/ccdmp/start|stop|reset|reload``,
``/left/ccdmp/follower_goal`` (what the left arm's controller reads), ``/left/ccdmp/phase``,
``/left/ccdmp/leader_pose``, ``/left/robot/pose`` (the left hand, read at each start),
``/left/ccdmp_learner/learn|record_start|record_stop``, and the same under ``/right``;
``/left/ccdmp/stop`` stops the left arm only.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def as_bool(text):
    """
    Return a launch argument's text as a boolean.

    Parameters
    ----------
    text : str
        ``true``/``false`` (also ``1``/``0``, ``yes``/``no``, any case).

    Returns
    -------
    bool
        Its value.

    Raises
    ------
    ValueError
        For any other text.

    """
    value = text.strip().lower()
    if value in ("true", "1", "yes", "on"):
        return True
    if value in ("false", "0", "no", "off"):
        return False
    raise ValueError(f"not a boolean: {text!r} (true or false)")


def arm_nodes(namespace, model_path, params_file, common, ros_arguments, start_learner):
    """
    Return one arm's nodes, in its namespace.

    Parameters
    ----------
    namespace : str
        The arm's namespace, ``/left`` or ``/right``.
    model_path : str
        Model file of its ``ccdmp`` node; empty: the parameter file's (``/NS/ccdmp`` key).
    params_file : str
        The parameter file of all six nodes.
    common : dict
        Parameters every node gets after the file (``use_sim_time``).
    ros_arguments : list of str
        ROS arguments of every node (the log level).
    start_learner : bool
        Whether the arm gets a ``ccdmp_learner``.

    Returns
    -------
    list
        The ``Node`` actions.

    """
    ccdmp_values = dict(common, model_path=model_path) if model_path else common
    nodes = [
        Node(package="ccdmp_ros", executable="leader_tracker", name="leader_tracker", namespace=namespace,
             parameters=[params_file, common], ros_arguments=ros_arguments, output="screen"),
        Node(package="ccdmp_ros", executable="ccdmp_node", name="ccdmp", namespace=namespace,
             parameters=[params_file, ccdmp_values], ros_arguments=ros_arguments, output="screen"),
    ]
    if start_learner:
        nodes.append(Node(package="ccdmp_ros", executable="ccdmp_learner", name="ccdmp_learner",
                          namespace=namespace, parameters=[params_file, common], ros_arguments=ros_arguments,
                          output="screen"))
    return nodes


def launch_setup(context):
    """
    Return both arms' nodes, made from the launch arguments' values.

    Parameters
    ----------
    context : launch.LaunchContext
        The context the launch arguments are read in.

    Returns
    -------
    list
        The ``Node`` actions, the left arm's first.

    """
    params_file = LaunchConfiguration("params_file").perform(context)
    common = {"use_sim_time": as_bool(LaunchConfiguration("use_sim_time").perform(context))}
    ros_arguments = ["--log-level", LaunchConfiguration("log_level").perform(context)]
    start_learner = as_bool(LaunchConfiguration("start_learner").perform(context))
    left_model = LaunchConfiguration("left_model_path").perform(context)
    right_model = LaunchConfiguration("right_model_path").perform(context)
    return (arm_nodes("/left", left_model, params_file, common, ros_arguments, start_learner)
            + arm_nodes("/right", right_model, params_file, common, ros_arguments, start_learner))


def generate_launch_description():
    """
    Return the two arms' launch description.

    Returns
    -------
    launch.LaunchDescription
        The launch arguments and the nodes.

    """
    config = os.path.join(get_package_share_directory("ccdmp_ros"), "config", "two_arms.yaml")
    return LaunchDescription([
        DeclareLaunchArgument(
            "params_file", default_value=config,
            description="Parameter file of the six nodes (keys /**, /**/NODE for both arms, /left/NODE and "
                        "/right/NODE for one)"),
        DeclareLaunchArgument(
            "left_model_path", default_value="",
            description="Model file of /left/ccdmp; empty: the params file's (ccdmp_models/left/handover.yaml)"),
        DeclareLaunchArgument(
            "right_model_path", default_value="",
            description="Model file of /right/ccdmp; empty: the params file's (ccdmp_models/right/handover.yaml)"),
        DeclareLaunchArgument(
            "use_sim_time", default_value="false",
            description="true: every node runs on /clock (a simulator or `ccdmp play BAG --clock`)"),
        DeclareLaunchArgument(
            "start_learner", default_value="true",
            description="true: also start /left/ccdmp_learner and /right/ccdmp_learner (record and learn each arm)"),
        DeclareLaunchArgument(
            "log_level", default_value="info",
            description="Log level of the nodes (debug, info, warn, error, fatal)"),
        OpaqueFunction(function=launch_setup),
    ])
