# A starter check-in template, written by `checkin init` from 1 log(s) (nav2_turtlebot.mcap).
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
  glob: nav2_turtlebot.mcap
  # no metadata record names a variant: each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: nav2_turtlebot        # the variant every other one is compared with

alignment:
  clock: /odom   # steady, 2639 messages, every 0.0364 s, 3 gaps, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /odom (nav_msgs/msg/Odometry; 2639 messages, every 0.0364 s, 3 gaps); stamped: header.stamp
  odom_pose_position: {topic: /odom, field: pose.pose.position, unit: m}   # pose.pose.position: (x, y, z)
  odom_pose_position_norm: {norm: odom_pose_position}
  odom_pose_orientation: {topic: /odom, field: pose.pose.orientation}   # pose.pose.orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  odom_pose_orientation_angle: {angle_from_first: odom_pose_orientation}
  odom_twist_linear: {topic: /odom, field: twist.twist.linear, unit: m/s}   # twist.twist.linear: (x, y, z)
  odom_twist_linear_norm: {norm: odom_twist_linear}
  odom_twist_angular: {topic: /odom, field: twist.twist.angular, unit: rad/s}   # twist.twist.angular: (x, y, z)
  odom_twist_angular_norm: {norm: odom_twist_angular}
  # /amcl_pose (geometry_msgs/msg/PoseWithCovarianceStamped; 135 messages, every 0.691 s, 1 gap); stamped: header.stamp
  amcl_pose_pose_position: {topic: /amcl_pose, field: pose.pose.position, unit: m}   # pose.pose.position: (x, y, z)
  amcl_pose_pose_position_norm: {norm: amcl_pose_pose_position}
  amcl_pose_pose_orientation: {topic: /amcl_pose, field: pose.pose.orientation}   # pose.pose.orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  amcl_pose_pose_orientation_angle: {angle_from_first: amcl_pose_pose_orientation}

  # Not in this starter: 2 topic(s). The 48 most relevant topics (not infrastructure,
  # spanning most of the log, steady, many messages) are read; these were left out or hold no signal.
  # `checkin info LOG` lists every topic with its fields; add one as
  #   my_signal: {topic: /the/topic, field: the.field}
  #   /tf (tf2_msgs/msg/TFMessage; 5422 messages, every 0.0287 s, 3 gaps): ROS infrastructure (transforms, log, parameters): not a measurement
  #   /tf_static (tf2_msgs/msg/TFMessage; 1 message): ROS infrastructure (transforms, log, parameters): not a measurement

windows:
  whole: {}

metrics:
  odom_pose_position_norm_p99: {reducer: p99, signal: odom_pose_position_norm}
  odom_pose_position_norm_median: {reducer: median, signal: odom_pose_position_norm}
  odom_pose_position_norm_max: {reducer: max, signal: odom_pose_position_norm}
  amcl_pose_pose_position_norm_p99: {reducer: p99, signal: amcl_pose_pose_position_norm}
  amcl_pose_pose_position_norm_median: {reducer: median, signal: amcl_pose_pose_position_norm}
  amcl_pose_pose_position_norm_max: {reducer: max, signal: amcl_pose_pose_position_norm}
  odom_twist_linear_norm_p99: {reducer: p99, signal: odom_twist_linear_norm}
  odom_twist_linear_norm_median: {reducer: median, signal: odom_twist_linear_norm}
  odom_twist_linear_norm_max: {reducer: max, signal: odom_twist_linear_norm}
  amcl_pose_pose_orientation_angle_p99: {reducer: p99, signal: amcl_pose_pose_orientation_angle}
  amcl_pose_pose_orientation_angle_median: {reducer: median, signal: amcl_pose_pose_orientation_angle}
  amcl_pose_pose_orientation_angle_max: {reducer: max, signal: amcl_pose_pose_orientation_angle}
  odom_twist_angular_norm_p99: {reducer: p99, signal: odom_twist_angular_norm}
  odom_twist_angular_norm_median: {reducer: median, signal: odom_twist_angular_norm}
  odom_twist_angular_norm_max: {reducer: max, signal: odom_twist_angular_norm}
  odom_pose_orientation_angle_p99: {reducer: p99, signal: odom_pose_orientation_angle}
  odom_pose_orientation_angle_median: {reducer: median, signal: odom_pose_orientation_angle}
  odom_pose_orientation_angle_max: {reducer: max, signal: odom_pose_orientation_angle}

figures:
  odom_pose_position_norm: {kind: overlay, signal: odom_pose_position_norm}
  amcl_pose_pose_position_norm: {kind: overlay, signal: amcl_pose_pose_position_norm}
  odom_twist_linear_norm: {kind: overlay, signal: odom_twist_linear_norm}

outputs:
  root: logs
  summary: [odom_pose_position_norm_p99, amcl_pose_pose_position_norm_p99, odom_twist_linear_norm_p99, amcl_pose_pose_orientation_angle_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: odom_pose_position_norm_p99, direction: lower}]}
