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
``ccdmp demo``: a handover learned from one demonstration, run end to end over localhost DDS.

What :func:`run_demo` does, in order (:mod:`ccdmp_ros.demo.run`, one function per step):

1. Environment (for itself and its children, :func:`setup_env`): ``ROS_AUTOMATIC_DISCOVERY_RANGE=
   LOCALHOST``, the caller's ``ROS_DOMAIN_ID`` or :data:`~ccdmp_ros.demo.processes.DEFAULT_DOMAIN_ID`,
   ``ROS_LOG_DIR`` a temporary folder when unset.
2. Synthesises a handover demonstration (:func:`demonstration`): the partner's hand (leader) moves
   towards a meeting point and turns a little; the robot's hand (follower) makes a minimum-jerk
   approach from the front of the partner's palm to the handover pose, a fixed pose in the partner
   hand's frame (:data:`HANDOVER_OFFSET`: 8 cm in front of the palm, facing it). Written as the
   rosbag2 bag ``DIR/demonstration`` (sqlite3, PoseStamped on ``/partner/pose`` and
   ``/robot/pose``, frame ``world``).
3. Starts ``leader_tracker``, ``ccdmp_learner`` and ``ccdmp_node`` as separate processes
   (:class:`Child`: ``sys.executable -m ccdmp_ros.nodes.<name> --ros-args -p ...``), sets the
   learner's ``bag_path`` through its parameter service and calls ``/ccdmp_learner/learn`` (the
   model goes to ``DIR/model.yaml``), then sets ``ccdmp``'s ``model_path`` and calls
   ``/ccdmp/reload``. The ccdmp node runs with ``autostart:=false`` and ``leader_source:=topic``;
   ``/ccdmp/start`` is called once the partner stream flows through the tracker, at the start of
   the new motion.
4. Publishes a new partner motion that the demonstration did not contain (:func:`partner_motion`:
   another start, a 35 deg turn plus a slow yaw and sideways drift that goes on until the end) on
   ``/partner/pose`` at the nodes' rate in real time (stamps = now), through ``leader_tracker`` ->
   ``/ccdmp/leader_pose`` -> ``ccdmp`` -> ``/ccdmp/follower_goal``, and records the three topics
   into the bag ``DIR/run`` (:class:`Recorder`). The demo's own node is :class:`Probe`.
5. Writes ``DIR/model.yaml``, ``DIR/plot.png`` (:mod:`ccdmp_ros.demo.plot`) and
   ``DIR/summary.json`` (:mod:`ccdmp_ros.demo.summary`); node logs go to ``DIR/logs``.
6. Stops every child process (SIGINT, then SIGTERM, then SIGKILL, with timeouts), also on failure.
   Failures raise :class:`~ccdmp_ros.core.errors.CCDMPError` with a one-line reason.

The modules: :mod:`~ccdmp_ros.demo.scenario` (the demonstration, the partner motion, topics and
timings), :mod:`~ccdmp_ros.demo.processes` (the node processes), :mod:`~ccdmp_ros.demo.probe`
(the demo's node and recorder), :mod:`~ccdmp_ros.demo.run`, :mod:`~ccdmp_ros.demo.summary`,
:mod:`~ccdmp_ros.demo.plot`. Importing the package imports neither rclpy nor matplotlib.
"""
from ccdmp_ros.demo.probe import Probe, Recorder
from ccdmp_ros.demo.processes import Child, setup_env
from ccdmp_ros.demo.run import run_demo
from ccdmp_ros.demo.scenario import (demonstration, FRAME, GOAL_TOPIC, HANDOVER_OFFSET, LEADER_TOPIC, partner_motion,
                                     PARTNER_TOPIC, ROBOT_TOPIC)

__all__ = ["run_demo", "HANDOVER_OFFSET", "demonstration", "partner_motion", "FRAME", "PARTNER_TOPIC",
           "ROBOT_TOPIC", "GOAL_TOPIC", "LEADER_TOPIC", "setup_env", "Child", "Probe", "Recorder"]
