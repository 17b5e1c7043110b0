# Handover (paper Sec. IV-A): a discrete-discrete CCDMP. The partner's hand is the observed leader;
# the robot hand's approach is learned in the hand's moving frame, so the robot reaches the
# handover pose from the demonstrated direction wherever the partner's hand goes and however it turns.
#
#   python -m ccdmp_ros.nodes.leader_tracker --ros-args --params-file config/handover.yaml
#   python -m ccdmp_ros.nodes.ccdmp_node     --ros-args --params-file config/handover.yaml
#   python -m ccdmp_ros.nodes.ccdmp_learner  --ros-args --params-file config/handover.yaml
# (or `ros2 run ccdmp_ros <exe> --ros-args --params-file $(ros2 pkg prefix ccdmp_ros)/share/ccdmp_ros/config/handover.yaml`)
#
# Learn: record a demonstration (/ccdmp_learner/record_start, hand the object over, record_stop),
# then /ccdmp_learner/learn writes ccdmp_models/handover.yaml; /ccdmp/reload loads it.

/**/leader_tracker:
  ros__parameters:
    # Motion capture first; the vision estimate takes over when the markers are occluded.
    partner_topics: ["/mocap/partner_hand/pose", "/partner/pose"]
    output_topic: ccdmp/leader_pose
    world_frame: world
    rate_hz: 200.0
    stale_timeout_s: 0.3
    max_future_stamp_s: 1.0       # a pose stamped later than 1 s ahead of this clock is a glitch: dropped

/**/ccdmp:
  ros__parameters:
    model_path: ccdmp_models/handover.yaml
    rate_hz: 200.0
    leader_topic: ccdmp/leader_pose
    leader_source: topic          # the partner is an observed agent
    goal_topic: ~/follower_goal
    follower_state_topic: robot/pose   # start each run from where the robot hand is
    world_frame: world
    temporal_factor_ratio: 1.0
    amplitude_scale: 1.0
    autostart: true
    stale_timeout_s: 0.3          # lose the partner's hand for 0.3 s: the robot pauses
    wait_for_subscriber: true
    # A human receiver's reach: real receivers' hands move at up to 3.6 m/s (median of the clips' 99th
    # percentiles, dynamic handover dataset; KTH 2.1 m/s). At the node's default 2 m/s the goal lagged the
    # CCDMP by 333 mm at the 95th percentile on held-out real partners, at 4 m/s by 2 mm (experiment
    # real_handovers). Lower it for an arm that cannot follow: the goal then lags, straight, never overshoots.
    max_linear_speed: 4.0

/**/ccdmp_learner:
  ros__parameters:
    bag_path: ""                  # set by record_stop
    # what the tracker follows, whichever of its partner topics is live (motion capture, else vision):
    # a demonstration recorded from one source alone is lost when only the other publishes
    leader_topic: ccdmp/leader_pose
    follower_topic: robot/pose
    mode: discrete-discrete
    n_basis: 30
    output_path: ccdmp_models/handover.yaml
    model_dir: ccdmp_models
