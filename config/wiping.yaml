# Wiping (paper Sec. IV-B): a discrete-periodic CCDMP. The arm's discrete motion over the surface
# leads; the hand's periodic wiping pattern follows in the leader's frame. The demonstration is a
# single global wiping trajectory of the hand, decomposed (FFT frequency + moving average, as in
# the paper) into the discrete leader and the periodic follower, so the learner has no leader topic.
# With the surface moving (a person's back), the surface pose is the observed leader instead:
# set leader_topic on the learner to the recorded surface pose and leader_source on ccdmp to topic.
#
#   python -m ccdmp_ros.nodes.ccdmp_learner  --ros-args --params-file config/wiping.yaml
#   python -m ccdmp_ros.nodes.ccdmp_node     --ros-args --params-file config/wiping.yaml
#   python -m ccdmp_ros.nodes.leader_tracker --ros-args --params-file config/wiping.yaml  (moving surface only)

/**/leader_tracker:
  ros__parameters:
    partner_topics: ["/surface/pose"]
    output_topic: ccdmp/leader_pose
    world_frame: world
    rate_hz: 100.0
    stale_timeout_s: 0.5

/**/ccdmp:
  ros__parameters:
    model_path: ccdmp_models/wiping.yaml
    rate_hz: 100.0
    leader_topic: ccdmp/leader_pose
    leader_source: auto           # the decomposed leader is a primitive: the model drives it
    goal_topic: ~/follower_goal
    follower_state_topic: ""
    world_frame: world
    temporal_factor_ratio: 2.0    # twice the demonstrated wiping cycles over the same arm motion (Fig. 6)
    amplitude_scale: 1.0
    autostart: true
    stale_timeout_s: 0.5
    wait_for_subscriber: true

/**/ccdmp_learner:
  ros__parameters:
    bag_path: ""
    leader_topic: ""              # empty: decompose the hand's trajectory
    follower_topic: robot/pose
    mode: discrete-periodic
    n_basis: 30
    output_path: ccdmp_models/wiping.yaml
    model_dir: ccdmp_models
