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
