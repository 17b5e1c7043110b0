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
Thin rclpy nodes of ccdmp_ros.

* :mod:`ccdmp_ros.nodes.leader_tracker` -- node ``leader_tracker``: one tracked leader pose
  from prioritised partner pose topics.
* :mod:`ccdmp_ros.nodes.ccdmp_node` -- node ``ccdmp``: steps a CCDMP model at a fixed rate on
  the node's ROS clock and publishes the follower's goal pose.
* :mod:`ccdmp_ros.nodes.ccdmp_learner` -- node ``ccdmp_learner``: fits models from bags and
  records demonstrations.
* what they share lives in :mod:`ccdmp_ros.ros`: described and validated parameters
  (:mod:`~ccdmp_ros.ros.parameters`), QoS profiles (:mod:`~ccdmp_ros.ros.qos`), the control
  loop (:mod:`~ccdmp_ros.ros.control_loop`), the spin loop and start-up
  (:mod:`~ccdmp_ros.ros.executor`), throttled warnings (:mod:`~ccdmp_ros.ros.throttle`).

All numerics live in the core (:mod:`ccdmp_ros.core.ccdmp`, :mod:`ccdmp_ros.io.jobs`); all message
conversions in :mod:`msg_adapters`. Each module runs as ``python -m ccdmp_ros.nodes.<name>``.
"""
