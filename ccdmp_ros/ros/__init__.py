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
The ROS 2 plumbing shared by the nodes, the command line, the demo and the tests (rclpy).

For the nodes:

* :mod:`~ccdmp_ros.ros.parameters` -- described and validated parameters (``ParamSpec``, checks);
* :mod:`~ccdmp_ros.ros.qos` -- QoS of the pose streams, of recording and of playing bags;
* :mod:`~ccdmp_ros.ros.control_loop` -- a fixed-rate callback scheduled by the spin loop;
* :mod:`~ccdmp_ros.ros.executor` -- executors, the spin loop, start-up and shutdown of a node process;
* :mod:`~ccdmp_ros.ros.throttle` -- rate-limited warnings.

For talking to the nodes from outside (``ccdmp play/record/call``, the demo, the tests):

* :mod:`~ccdmp_ros.ros.session` -- ``RosSession``, the one helper node: waits, services,
  another node's parameters, topic logs and publishers;
* :mod:`~ccdmp_ros.ros.streams` -- ``TopicLog`` and ``PosePublisher`` (made by the session);
* :mod:`~ccdmp_ros.ros.remote_parameters` -- parameter messages typed as the node declared them;
* :mod:`~ccdmp_ros.ros.bag_player` -- what ``ccdmp play`` runs;
* :mod:`~ccdmp_ros.ros.recorder` -- what ``ccdmp record`` runs;
* :mod:`~ccdmp_ros.ros.names` -- topic/service/node names and interface types as a user types them;
* :mod:`~ccdmp_ros.ros.tool_support` -- the tools' one-line messages, option checks, signals.
"""
