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
Wiping (paper Sec. IV-B): ``ccdmp`` and ``ccdmp_learner`` with config/wiping.yaml; a tracker for a moving surface.

On a full ROS 2 Jazzy install, after ``colcon build`` and sourcing the workspace::

    ros2 launch ccdmp_ros wiping.launch.py
    ros2 launch ccdmp_ros wiping.launch.py model_path:=/data/models/wiping.yaml use_sim_time:=true
    ros2 launch ccdmp_ros wiping.launch.py moving_surface:=true surface_topic:=/mocap/back/pose

By default the surface is still: the model's decomposed leader primitive drives the arm's discrete
motion (``leader_source: auto``) and no tracker runs; the learner decomposes a single recorded hand
trajectory. With ``moving_surface:=true`` the surface's pose is the observed leader instead: a
``leader_tracker`` follows ``surface_topic`` and publishes ``ccdmp/leader_pose``, the ``ccdmp`` node
follows that topic (``leader_source: topic``), and the learner records ``surface_topic`` as the leader.
With ``namespace:=/NS`` every name lives under ``/NS`` (``/NS/ccdmp/start``, ``/NS/ccdmp/follower_goal``).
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


def launch_setup(context):
    """
    Return the nodes, made from the launch arguments' values.

    Parameters
    ----------
    context : launch.LaunchContext
        The context the launch arguments are read in.

    Returns
    -------
    list
        The ``Node`` actions.

    """
    namespace = LaunchConfiguration("namespace").perform(context)
    params_file = LaunchConfiguration("params_file").perform(context)
    model_path = LaunchConfiguration("model_path").perform(context)
    log_level = LaunchConfiguration("log_level").perform(context)
    moving_surface = as_bool(LaunchConfiguration("moving_surface").perform(context))
    surface_topic = LaunchConfiguration("surface_topic").perform(context)
    common = {"use_sim_time": as_bool(LaunchConfiguration("use_sim_time").perform(context))}
    ccdmp_values = dict(common, model_path=model_path) if model_path else dict(common)
    learner_values = dict(common)
    if moving_surface:
        ccdmp_values["leader_source"] = "topic"
        learner_values["leader_topic"] = surface_topic
    ros_arguments = ["--log-level", log_level]
    nodes = [
        Node(package="ccdmp_ros", executable="ccdmp_node", name="ccdmp", namespace=namespace,
             parameters=[params_file, ccdmp_values], ros_arguments=ros_arguments, output="screen"),
    ]
    if moving_surface:
        nodes.append(Node(package="ccdmp_ros", executable="leader_tracker", name="leader_tracker",
                          namespace=namespace, parameters=[params_file, dict(common, partner_topics=[surface_topic])],
                          ros_arguments=ros_arguments, output="screen"))
    if as_bool(LaunchConfiguration("start_learner").perform(context)):
        nodes.append(Node(package="ccdmp_ros", executable="ccdmp_learner", name="ccdmp_learner",
                          namespace=namespace, parameters=[params_file, learner_values], ros_arguments=ros_arguments,
                          output="screen"))
    return nodes


def generate_launch_description():
    """
    Return the wiping task's launch description.

    Returns
    -------
    launch.LaunchDescription
        The launch arguments and the nodes.

    """
    config = os.path.join(get_package_share_directory("ccdmp_ros"), "config", "wiping.yaml")
    return LaunchDescription([
        DeclareLaunchArgument(
            "namespace", default_value="",
            description="Namespace of the nodes (e.g. /arm: /arm/ccdmp/start, /arm/ccdmp/follower_goal); "
                        "empty: the global names (/ccdmp/start, /ccdmp/follower_goal, /ccdmp_learner/learn)"),
        DeclareLaunchArgument(
            "params_file", default_value=config,
            description="Parameter file of the nodes (keys /**/leader_tracker, /**/ccdmp, /**/ccdmp_learner)"),
        DeclareLaunchArgument(
            "model_path", default_value="",
            description="Model file the ccdmp node loads (and /ccdmp/reload reloads); "
                        "empty: the params file's model_path (ccdmp_models/wiping.yaml)"),
        DeclareLaunchArgument(
            "use_sim_time", default_value="false",
            description="true: every node runs on /clock (a simulator or `ccdmp play BAG --clock`)"),
        DeclareLaunchArgument(
            "moving_surface", default_value="false",
            description="true: the surface moves (a person's back): start leader_tracker on surface_topic, the ccdmp "
                        "node follows it (leader_source topic) and the learner records it as the leader; "
                        "false: the model's leader primitive drives the arm and no tracker runs"),
        DeclareLaunchArgument(
            "surface_topic", default_value="/surface/pose",
            description="With moving_surface:=true, the surface's geometry_msgs/PoseStamped topic"),
        DeclareLaunchArgument(
            "start_learner", default_value="true",
            description="true: also start ccdmp_learner (record_start, record_stop and learn a demonstration)"),
        DeclareLaunchArgument(
            "log_level", default_value="info",
            description="Log level of the nodes (debug, info, warn, error, fatal)"),
        OpaqueFunction(function=launch_setup),
    ])
