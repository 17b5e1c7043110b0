# Two arms (a bimanual robot, or two robots): two CCDMP followers, one in /left and one in /right,
# each with its own model, following one partner shared by both (its hand on /partner/pose).
# Every arm runs its own leader_tracker, ccdmp and ccdmp_learner in its namespace:
#
#   python -m ccdmp_ros.nodes.leader_tracker --ros-args -r __ns:=/left  --params-file config/two_arms.yaml
#   python -m ccdmp_ros.nodes.ccdmp_node     --ros-args -r __ns:=/left  --params-file config/two_arms.yaml
#   python -m ccdmp_ros.nodes.ccdmp_learner  --ros-args -r __ns:=/left  --params-file config/two_arms.yaml
#   (the same three with -r __ns:=/right; or `ros2 launch ccdmp_ros two_arms.launch.py` on a full install)
#
# Names under /left (and the same under /right): /left/ccdmp/start|stop|reset|reload,
# /left/ccdmp/follower_goal (what the left arm's Cartesian controller reads), /left/ccdmp/phase,
# /left/ccdmp/leader_pose (left tracker -> left ccdmp), /left/robot/pose (the left hand, read at
# each start), /left/ccdmp_learner/learn|record_start|record_stop. /left/ccdmp/stop stops the
# left arm only. Any topic can be remapped per arm, e.g. `-r ccdmp/leader_pose:=tracked_partner`
# on both of an arm's nodes.
#
# Keys: `/**` applies to every node, `/**/NODE` to that node in any namespace, `/left/NODE` to
# the one in /left. Where several keys match a node, the later one in the file wins, so the
# shared values come first and the per-arm ones (the models) last.
#
# Learn each arm's handover: in /left, /left/ccdmp_learner/record_start, hand the object over to
# the left hand, record_stop, /left/ccdmp_learner/learn (writes ccdmp_models/left/handover.yaml),
# /left/ccdmp/reload; the same in /right.

/**:
  ros__parameters:
    world_frame: world
    rate_hz: 100.0
    stale_timeout_s: 0.3          # lose the partner's hand for 0.3 s: both arms pause

/**/leader_tracker:
  ros__parameters:
    partner_topics: ["/partner/pose"]  # absolute: the one partner both arms follow
    output_topic: ccdmp/leader_pose    # relative: /left/ccdmp/leader_pose, /right/ccdmp/leader_pose
    # Partner poses in a camera's frame: its pose in world_frame, "FRAME x y z qx qy qz qw"
    # (tf2 is used instead where tf2_ros is installed and the frame is not listed here).
    # static_frames: ["partner_camera 0.8 0.0 1.6 0.0 0.7071068 0.0 0.7071068"]

/**/ccdmp:
  ros__parameters:
    leader_topic: ccdmp/leader_pose
    leader_source: topic          # the partner is an observed agent
    goal_topic: ~/follower_goal
    follower_state_topic: robot/pose   # each arm starts from where its own hand is
    temporal_factor_ratio: 1.0
    amplitude_scale: 1.0
    autostart: true
    wait_for_subscriber: true

/**/ccdmp_learner:
  ros__parameters:
    bag_path: ""                  # set by record_stop
    leader_topic: /partner/pose
    follower_topic: robot/pose
    mode: discrete-discrete
    n_basis: 30

/left/ccdmp:
  ros__parameters:
    model_path: ccdmp_models/left/handover.yaml

/right/ccdmp:
  ros__parameters:
    model_path: ccdmp_models/right/handover.yaml

/left/ccdmp_learner:
  ros__parameters:
    output_path: ccdmp_models/left/handover.yaml
    model_dir: ccdmp_models/left

/right/ccdmp_learner:
  ros__parameters:
    output_path: ccdmp_models/right/handover.yaml
    model_dir: ccdmp_models/right
