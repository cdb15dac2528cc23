# A starter check-in template, written by `checkin init` from 1 log(s) (test2.mcap).
# It loads and runs as written. Next: enable the signals you want (the commented ones), name
# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).
# Alignment: every signal follows the default rule (docs/template.md, alignment), so none writes a
# tolerance: a measurement is sampled within 5 periods of its own topic (a longer silence is a
# gap: no value there), text, flags, small integers and latched topics hold until they change, a
# one-shot topic is a constant. `hold: true` marks a state the rule would sample (a wide integer,
# a topic logged twice); give a signal `tolerance_s` only to override the rule.
version: 1
experiment: robot_localization            # the folder robot_localization
title: "robot_localization: nightly check-in"

runs:
  path: <real-recordings>/robot_localization            # the logs are outside the project: an absolute path
  glob: test2.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: test2        # the variant every other one is compared with

alignment:
  clock: /imu/data   # steady, 3061 messages, every 0.02 s, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /imu/data (sensor_msgs/msg/Imu; 3061 messages, every 0.02 s); stamped: header.stamp
  imu_data_orientation: {topic: /imu/data, field: orientation}   # orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  imu_data_orientation_angle: {angle_from_first: imu_data_orientation}
  imu_data_angular_velocity: {topic: /imu/data, field: angular_velocity, unit: rad/s}   # angular_velocity: (x, y, z)
  imu_data_angular_velocity_norm: {norm: imu_data_angular_velocity}
  imu_data_linear_acceleration: {topic: /imu/data, field: linear_acceleration, unit: "m/s^2"}   # linear_acceleration: (x, y, z)
  imu_data_linear_acceleration_norm: {norm: imu_data_linear_acceleration}
  # /jackal_velocity_controller/odom (nav_msgs/msg/Odometry; 3060 messages, every 0.025 s); stamped: header.stamp
  odom_pose_position: {topic: /jackal_velocity_controller/odom, field: pose.pose.position, unit: m}   # pose.pose.position: (x, y, z)
  odom_pose_position_norm: {norm: odom_pose_position}
  # odom_pose_orientation: {topic: /jackal_velocity_controller/odom, field: pose.pose.orientation}   # pose.pose.orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  # odom_pose_orientation_angle: {angle_from_first: odom_pose_orientation}
  odom_twist_linear: {topic: /jackal_velocity_controller/odom, field: twist.twist.linear, unit: m/s}   # twist.twist.linear: (x, y, z)
  odom_twist_linear_norm: {norm: odom_twist_linear}
  odom_twist_angular: {topic: /jackal_velocity_controller/odom, field: twist.twist.angular, unit: rad/s}   # twist.twist.angular: (x, y, z)
  odom_twist_angular_norm: {norm: odom_twist_angular}

windows:
  whole: {}

metrics:
  imu_data_angular_velocity_norm_p99: {reducer: p99, signal: imu_data_angular_velocity_norm}
  imu_data_angular_velocity_norm_median: {reducer: median, signal: imu_data_angular_velocity_norm}
  imu_data_angular_velocity_norm_max: {reducer: max, signal: imu_data_angular_velocity_norm}
  odom_pose_position_norm_p99: {reducer: p99, signal: odom_pose_position_norm}
  odom_pose_position_norm_median: {reducer: median, signal: odom_pose_position_norm}
  odom_pose_position_norm_max: {reducer: max, signal: odom_pose_position_norm}
  imu_data_linear_acceleration_norm_p99: {reducer: p99, signal: imu_data_linear_acceleration_norm}
  imu_data_linear_acceleration_norm_median: {reducer: median, signal: imu_data_linear_acceleration_norm}
  imu_data_linear_acceleration_norm_max: {reducer: max, signal: imu_data_linear_acceleration_norm}
  odom_twist_linear_norm_p99: {reducer: p99, signal: odom_twist_linear_norm}
  odom_twist_linear_norm_median: {reducer: median, signal: odom_twist_linear_norm}
  odom_twist_linear_norm_max: {reducer: max, signal: odom_twist_linear_norm}
  imu_data_orientation_angle_p99: {reducer: p99, signal: imu_data_orientation_angle}
  imu_data_orientation_angle_median: {reducer: median, signal: imu_data_orientation_angle}
  imu_data_orientation_angle_max: {reducer: max, signal: imu_data_orientation_angle}
  odom_twist_angular_norm_p99: {reducer: p99, signal: odom_twist_angular_norm}
  odom_twist_angular_norm_median: {reducer: median, signal: odom_twist_angular_norm}
  odom_twist_angular_norm_max: {reducer: max, signal: odom_twist_angular_norm}

figures:
  imu_data_angular_velocity_norm: {kind: overlay, signal: imu_data_angular_velocity_norm}
  odom_pose_position_norm: {kind: overlay, signal: odom_pose_position_norm}
  imu_data_linear_acceleration_norm: {kind: overlay, signal: imu_data_linear_acceleration_norm}

outputs:
  root: logs
  summary: [imu_data_angular_velocity_norm_p99, odom_pose_position_norm_p99, imu_data_linear_acceleration_norm_p99, odom_twist_linear_norm_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: imu_data_angular_velocity_norm_p99, direction: lower}]}
