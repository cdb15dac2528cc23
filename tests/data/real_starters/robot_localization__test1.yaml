# A starter check-in template, written by `checkin init` from 1 log(s) (test1.mcap).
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
  glob: test1.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: test1        # the variant every other one is compared with

alignment:
  clock: /imu/data   # steady, 11865 messages, every 0.0334 s, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /imu/data (sensor_msgs/msg/Imu; 11865 messages, every 0.0334 s); stamped: header.stamp
  # imu_data_orientation: {topic: /imu/data, field: orientation}   # orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  # imu_data_orientation_angle: {angle_from_first: imu_data_orientation}
  imu_data_angular_velocity: {topic: /imu/data, field: angular_velocity, unit: rad/s}   # angular_velocity: (x, y, z)
  imu_data_angular_velocity_norm: {norm: imu_data_angular_velocity}
  imu_data_linear_acceleration: {topic: /imu/data, field: linear_acceleration, unit: "m/s^2"}   # linear_acceleration: (x, y, z)
  imu_data_linear_acceleration_norm: {norm: imu_data_linear_acceleration}
  # /husky_velocity_controller/odom (nav_msgs/msg/Odometry; 3952 messages, every 0.0991 s); stamped: header.stamp
  husky_velocity_controller_odom_pose_position: {topic: /husky_velocity_controller/odom, field: pose.pose.position, unit: m}   # pose.pose.position: (x, y, z)
  husky_velocity_controller_odom_pose_position_norm: {norm: husky_velocity_controller_odom_pose_position}
  # husky_velocity_controller_odom_pose_orientation: {topic: /husky_velocity_controller/odom, field: pose.pose.orientation}   # pose.pose.orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  # husky_velocity_controller_odom_pose_orientation_angle: {angle_from_first: husky_velocity_controller_odom_pose_orientation}
  husky_velocity_controller_odom_twist_linear: {topic: /husky_velocity_controller/odom, field: twist.twist.linear, unit: m/s}   # twist.twist.linear: (x, y, z)
  husky_velocity_controller_odom_twist_linear_norm: {norm: husky_velocity_controller_odom_twist_linear}
  # husky_velocity_controller_odom_twist_angular: {topic: /husky_velocity_controller/odom, field: twist.twist.angular, unit: rad/s}   # twist.twist.angular: (x, y, z)
  # husky_velocity_controller_odom_twist_angular_norm: {norm: husky_velocity_controller_odom_twist_angular}
  # /fix (sensor_msgs/msg/NavSatFix; 989 messages, every 0.4 s); stamped: header.stamp
  # fix_status: {topic: /fix, field: status.status}   # status.status: constant 1
  # fix_status_service: {topic: /fix, field: status.service}   # status.service: constant 1
  fix_latitude: {topic: /fix, field: latitude, unit: deg}   # latitude (float64)
  fix_longitude: {topic: /fix, field: longitude, unit: deg}   # longitude (float64)
  # fix_altitude: {topic: /fix, field: altitude, unit: m}   # altitude (float64)

windows:
  whole: {}

metrics:
  imu_data_angular_velocity_norm_p99: {reducer: p99, signal: imu_data_angular_velocity_norm}
  imu_data_angular_velocity_norm_median: {reducer: median, signal: imu_data_angular_velocity_norm}
  imu_data_angular_velocity_norm_max: {reducer: max, signal: imu_data_angular_velocity_norm}
  husky_velocity_controller_odom_pose_position_norm_p99: {reducer: p99, signal: husky_velocity_controller_odom_pose_position_norm}
  husky_velocity_controller_odom_pose_position_norm_median: {reducer: median, signal: husky_velocity_controller_odom_pose_position_norm}
  husky_velocity_controller_odom_pose_position_norm_max: {reducer: max, signal: husky_velocity_controller_odom_pose_position_norm}
  fix_latitude_p99: {reducer: p99, signal: fix_latitude}
  fix_latitude_median: {reducer: median, signal: fix_latitude}
  fix_latitude_max: {reducer: max, signal: fix_latitude}
  imu_data_linear_acceleration_norm_p99: {reducer: p99, signal: imu_data_linear_acceleration_norm}
  imu_data_linear_acceleration_norm_median: {reducer: median, signal: imu_data_linear_acceleration_norm}
  imu_data_linear_acceleration_norm_max: {reducer: max, signal: imu_data_linear_acceleration_norm}
  husky_velocity_controller_odom_twist_linear_norm_p99: {reducer: p99, signal: husky_velocity_controller_odom_twist_linear_norm}
  husky_velocity_controller_odom_twist_linear_norm_median: {reducer: median, signal: husky_velocity_controller_odom_twist_linear_norm}
  husky_velocity_controller_odom_twist_linear_norm_max: {reducer: max, signal: husky_velocity_controller_odom_twist_linear_norm}
  fix_longitude_p99: {reducer: p99, signal: fix_longitude}
  fix_longitude_median: {reducer: median, signal: fix_longitude}
  fix_longitude_max: {reducer: max, signal: fix_longitude}

figures:
  imu_data_angular_velocity_norm: {kind: overlay, signal: imu_data_angular_velocity_norm}
  husky_velocity_controller_odom_pose_position_norm: {kind: overlay, signal: husky_velocity_controller_odom_pose_position_norm}
  fix_latitude: {kind: overlay, signal: fix_latitude}

outputs:
  root: logs
  summary: [imu_data_angular_velocity_norm_p99, husky_velocity_controller_odom_pose_position_norm_p99, fix_latitude_p99, imu_data_linear_acceleration_norm_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: imu_data_angular_velocity_norm_p99, direction: lower}]}
