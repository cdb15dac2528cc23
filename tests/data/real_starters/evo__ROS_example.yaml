# A starter check-in template, written by `checkin init` from 1 log(s) (ROS_example.mcap).
# It loads and runs as written. Next: enable the signals you want (the commented ones), name
# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).
# Alignment: every signal follows the default rule (docs/template.md, alignment), so none writes a
# tolerance: a measurement is sampled within 5 periods of its own topic (a longer silence is a
# gap: no value there), text, flags, small integers and latched topics hold until they change, a
# one-shot topic is a constant. `hold: true` marks a state the rule would sample (a wide integer,
# a topic logged twice); give a signal `tolerance_s` only to override the rule.
version: 1
experiment: evo            # the folder evo
title: "evo: nightly check-in"

runs:
  path: <real-recordings>/evo            # the logs are outside the project: an absolute path
  glob: ROS_example.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: ROS_example        # the variant every other one is compared with

alignment:
  clock: groundtruth   # steady, 12765 messages, every 0.0601 s, 85 gaps, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # groundtruth (geometry_msgs/msg/PoseStamped; 12765 messages, every 0.0601 s, 85 gaps); stamped: header.stamp
  groundtruth_pose_position: {topic: groundtruth, field: pose.position, unit: m}   # pose.position: (x, y, z)
  groundtruth_pose_position_norm: {norm: groundtruth_pose_position}
  groundtruth_pose_orientation: {topic: groundtruth, field: pose.orientation}   # pose.orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  groundtruth_pose_orientation_angle: {angle_from_first: groundtruth_pose_orientation}
  # ORB-SLAM (geometry_msgs/msg/PoseStamped; 8362 messages, every 0.0676 s); stamped: header.stamp
  ORB_SLAM_pose_position: {topic: ORB-SLAM, field: pose.position, unit: m}   # pose.position: (x, y, z)
  ORB_SLAM_pose_position_norm: {norm: ORB_SLAM_pose_position}
  ORB_SLAM_pose_orientation: {topic: ORB-SLAM, field: pose.orientation}   # pose.orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  ORB_SLAM_pose_orientation_angle: {angle_from_first: ORB_SLAM_pose_orientation}
  # S-PTAM (geometry_msgs/msg/PoseStamped; 5439 messages, every 0.133 s); stamped: header.stamp
  S_PTAM_pose_position: {topic: S-PTAM, field: pose.position, unit: m}   # pose.position: (x, y, z)
  S_PTAM_pose_position_norm: {norm: S_PTAM_pose_position}
  S_PTAM_pose_orientation: {topic: S-PTAM, field: pose.orientation}   # pose.orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  S_PTAM_pose_orientation_angle: {angle_from_first: S_PTAM_pose_orientation}

windows:
  whole: {}

metrics:
  groundtruth_pose_position_norm_p99: {reducer: p99, signal: groundtruth_pose_position_norm}
  groundtruth_pose_position_norm_median: {reducer: median, signal: groundtruth_pose_position_norm}
  groundtruth_pose_position_norm_max: {reducer: max, signal: groundtruth_pose_position_norm}
  ORB_SLAM_pose_position_norm_p99: {reducer: p99, signal: ORB_SLAM_pose_position_norm}
  ORB_SLAM_pose_position_norm_median: {reducer: median, signal: ORB_SLAM_pose_position_norm}
  ORB_SLAM_pose_position_norm_max: {reducer: max, signal: ORB_SLAM_pose_position_norm}
  S_PTAM_pose_position_norm_p99: {reducer: p99, signal: S_PTAM_pose_position_norm}
  S_PTAM_pose_position_norm_median: {reducer: median, signal: S_PTAM_pose_position_norm}
  S_PTAM_pose_position_norm_max: {reducer: max, signal: S_PTAM_pose_position_norm}
  groundtruth_pose_orientation_angle_p99: {reducer: p99, signal: groundtruth_pose_orientation_angle}
  groundtruth_pose_orientation_angle_median: {reducer: median, signal: groundtruth_pose_orientation_angle}
  groundtruth_pose_orientation_angle_max: {reducer: max, signal: groundtruth_pose_orientation_angle}
  ORB_SLAM_pose_orientation_angle_p99: {reducer: p99, signal: ORB_SLAM_pose_orientation_angle}
  ORB_SLAM_pose_orientation_angle_median: {reducer: median, signal: ORB_SLAM_pose_orientation_angle}
  ORB_SLAM_pose_orientation_angle_max: {reducer: max, signal: ORB_SLAM_pose_orientation_angle}
  S_PTAM_pose_orientation_angle_p99: {reducer: p99, signal: S_PTAM_pose_orientation_angle}
  S_PTAM_pose_orientation_angle_median: {reducer: median, signal: S_PTAM_pose_orientation_angle}
  S_PTAM_pose_orientation_angle_max: {reducer: max, signal: S_PTAM_pose_orientation_angle}

figures:
  groundtruth_pose_position_norm: {kind: overlay, signal: groundtruth_pose_position_norm}
  ORB_SLAM_pose_position_norm: {kind: overlay, signal: ORB_SLAM_pose_position_norm}
  S_PTAM_pose_position_norm: {kind: overlay, signal: S_PTAM_pose_position_norm}

outputs:
  root: logs
  summary: [groundtruth_pose_position_norm_p99, ORB_SLAM_pose_position_norm_p99, S_PTAM_pose_position_norm_p99, groundtruth_pose_orientation_angle_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: groundtruth_pose_position_norm_p99, direction: lower}]}
