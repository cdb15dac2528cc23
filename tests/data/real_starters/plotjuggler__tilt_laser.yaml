# A starter check-in template, written by `checkin init` from 1 log(s) (tilt_laser.mcap).
# It loads and runs as written. Next: enable the signals you want (the commented ones), name
# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).
# Alignment: every signal follows the default rule (docs/template.md, alignment), so none writes a
# tolerance: a measurement is sampled within 5 periods of its own topic (a longer silence is a
# gap: no value there), text, flags, small integers and latched topics hold until they change, a
# one-shot topic is a constant. `hold: true` marks a state the rule would sample (a wide integer,
# a topic logged twice); give a signal `tolerance_s` only to override the rule.
version: 1
experiment: plotjuggler            # the folder plotjuggler
title: "plotjuggler: nightly check-in"

runs:
  path: <real-recordings>/plotjuggler            # the logs are outside the project: an absolute path
  glob: tilt_laser.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: tilt_laser        # the variant every other one is compared with

alignment:
  clock: /temperature   # steady, 712 messages, every 0.0996 s, 2 gaps, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /temperature (xsens_mtig/msg/Thermistor; 712 messages, every 0.0996 s, 2 gaps); stamped: header.stamp
  temperature_reading: {topic: /temperature, field: reading}   # reading (float32)
  # temperature_min_reading: {topic: /temperature, field: min_reading}   # min_reading: constant 20.25
  # temperature_max_reading: {topic: /temperature, field: max_reading}   # max_reading (float32)
  # /velocity (geometry_msgs/msg/TwistStamped; 712 messages, every 0.0996 s, 2 gaps); stamped: header.stamp
  velocity_twist_linear: {topic: /velocity, field: twist.linear, unit: m/s}   # twist.linear: (x, y, z)
  velocity_twist_linear_norm: {norm: velocity_twist_linear}
  # velocity_twist_angular: {topic: /velocity, field: twist.angular, unit: rad/s}   # twist.angular: (x, y, z)
  # velocity_twist_angular_norm: {norm: velocity_twist_angular}
  # /gravity_vector (geometry_msgs/msg/Vector3Stamped; 356 messages, every 0.0996 s, 2 gaps); stamped: header.stamp
  gravity_vector_vector: {topic: /gravity_vector, field: vector}   # vector: (x, y, z)
  gravity_vector_vector_norm: {norm: gravity_vector_vector}
  # /magnetic_vector (geometry_msgs/msg/Vector3Stamped; 356 messages, every 0.0996 s, 2 gaps); stamped: header.stamp
  magnetic_vector_vector: {topic: /magnetic_vector, field: vector}   # vector: (x, y, z)
  magnetic_vector_vector_norm: {norm: magnetic_vector_vector}
  # /imu_data (sensor_msgs/msg/Imu; 356 messages, every 0.0996 s, 2 gaps); stamped: header.stamp
  # imu_data_orientation: {topic: /imu_data, field: orientation}   # orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  # imu_data_orientation_angle: {angle_from_first: imu_data_orientation}
  imu_data_angular_velocity: {topic: /imu_data, field: angular_velocity, unit: rad/s}   # angular_velocity: (x, y, z)
  imu_data_angular_velocity_norm: {norm: imu_data_angular_velocity}
  # imu_data_linear_acceleration: {topic: /imu_data, field: linear_acceleration, unit: "m/s^2"}   # linear_acceleration: (x, y, z)
  # imu_data_linear_acceleration_norm: {norm: imu_data_linear_acceleration}
  # /info_gps (xsens_mtig/msg/GPSInfoStatus2; 356 messages, every 0.0996 s, 2 gaps); stamped: header.stamp
  # info_gps_m_nb_sat: {topic: /info_gps, field: m_nb_sat, hold: true}   # m_nb_sat: a state, values 1, 4, 5
  # info_gps_satellites_locked: {topic: /info_gps, field: satellites_locked}   # satellites_locked: constant 5
  # info_gps_valid_data: {topic: /info_gps, field: valid_data}   # valid_data: flag
  # /position_gps (sensor_msgs/msg/NavSatFix; 356 messages, every 0.0996 s, 2 gaps); stamped: header.stamp
  # position_gps_status: {topic: /position_gps, field: status.status}   # status.status: constant 0
  # position_gps_status_service: {topic: /position_gps, field: status.service}   # status.service: constant 1
  position_gps_latitude: {topic: /position_gps, field: latitude, unit: deg}   # latitude (float64)
  # position_gps_longitude: {topic: /position_gps, field: longitude, unit: deg}   # longitude (float64)
  # position_gps_altitude: {topic: /position_gps, field: altitude, unit: m}   # altitude (float64)
  # /scan (sensor_msgs/msg/LaserScan; 178 messages, every 0.101 s, 2 gaps); stamped: header.stamp
  # scan_angle_min: {topic: /scan, field: angle_min}   # angle_min: constant -2.35183
  # scan_angle_max: {topic: /scan, field: angle_max}   # angle_max: constant 2.34747
  # scan_angle_increment: {topic: /scan, field: angle_increment}   # angle_increment: constant 0.00436332
  # scan_time_increment: {topic: /scan, field: time_increment}   # time_increment: constant 1.73611e-05
  # scan_scan_time: {topic: /scan, field: scan_time}   # scan_time: constant 0.1
  # scan_range_min: {topic: /scan, field: range_min}   # range_min: constant 0.023
  # scan_range_max: {topic: /scan, field: range_max}   # range_max: constant 60
  # scan_ranges: {topic: /scan, field: ranges}   # ranges: 1078 numbers per message; its _0: the first
  # scan_ranges_0: {column: [scan_ranges, 0]}

  # Not in this starter: 1 topic(s). The 48 most relevant topics (not infrastructure,
  # spanning most of the log, steady, many messages) are read; these were left out or hold no signal.
  # `checkin info LOG` lists every topic with its fields; add one as
  #   my_signal: {topic: /the/topic, field: the.field}
  #   /tf (tf2_msgs/msg/TFMessage; 711 messages, every 0.0996 s, 2 gaps): ROS infrastructure (transforms, log, parameters): not a measurement

windows:
  whole: {}

metrics:
  temperature_reading_p99: {reducer: p99, signal: temperature_reading}
  temperature_reading_median: {reducer: median, signal: temperature_reading}
  temperature_reading_max: {reducer: max, signal: temperature_reading}
  velocity_twist_linear_norm_p99: {reducer: p99, signal: velocity_twist_linear_norm}
  velocity_twist_linear_norm_median: {reducer: median, signal: velocity_twist_linear_norm}
  velocity_twist_linear_norm_max: {reducer: max, signal: velocity_twist_linear_norm}
  gravity_vector_vector_norm_p99: {reducer: p99, signal: gravity_vector_vector_norm}
  gravity_vector_vector_norm_median: {reducer: median, signal: gravity_vector_vector_norm}
  gravity_vector_vector_norm_max: {reducer: max, signal: gravity_vector_vector_norm}
  magnetic_vector_vector_norm_p99: {reducer: p99, signal: magnetic_vector_vector_norm}
  magnetic_vector_vector_norm_median: {reducer: median, signal: magnetic_vector_vector_norm}
  magnetic_vector_vector_norm_max: {reducer: max, signal: magnetic_vector_vector_norm}
  imu_data_angular_velocity_norm_p99: {reducer: p99, signal: imu_data_angular_velocity_norm}
  imu_data_angular_velocity_norm_median: {reducer: median, signal: imu_data_angular_velocity_norm}
  imu_data_angular_velocity_norm_max: {reducer: max, signal: imu_data_angular_velocity_norm}
  position_gps_latitude_p99: {reducer: p99, signal: position_gps_latitude}
  position_gps_latitude_median: {reducer: median, signal: position_gps_latitude}
  position_gps_latitude_max: {reducer: max, signal: position_gps_latitude}

figures:
  temperature_reading: {kind: overlay, signal: temperature_reading}
  velocity_twist_linear_norm: {kind: overlay, signal: velocity_twist_linear_norm}
  gravity_vector_vector_norm: {kind: overlay, signal: gravity_vector_vector_norm}

outputs:
  root: logs
  summary: [temperature_reading_p99, velocity_twist_linear_norm_p99, gravity_vector_vector_norm_p99, magnetic_vector_vector_norm_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: temperature_reading_p99, direction: lower}]}
