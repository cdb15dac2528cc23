# A starter check-in template, written by `checkin init` from 1 log(s) (rosbag2_test.mcap).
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
  glob: rosbag2_test.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: rosbag2_test        # the variant every other one is compared with

alignment:
  clock: /imu   # steady, 1565 messages, every 0.04 s, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /imu (sensor_msgs/msg/Imu; 1565 messages, every 0.04 s); stamped: header.stamp
  imu_orientation: {topic: /imu, field: orientation}   # orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  imu_orientation_angle: {angle_from_first: imu_orientation}
  # imu_angular_velocity: {topic: /imu, field: angular_velocity, unit: rad/s}   # angular_velocity: (x, y, z) constant
  # imu_angular_velocity_0: {column: [imu_angular_velocity, 0]}
  # imu_linear_acceleration: {topic: /imu, field: linear_acceleration, unit: "m/s^2"}   # linear_acceleration: (x, y, z) constant
  # imu_linear_acceleration_0: {column: [imu_linear_acceleration, 0]}
  # /battery (sensor_msgs/msg/BatteryState; 1565 messages, every 0.0401 s); stamped: header.stamp
  battery_voltage: {topic: /battery, field: voltage, unit: V}   # voltage (float32)
  # battery_temperature: {topic: /battery, field: temperature}   # temperature: constant 2
  # battery_current: {topic: /battery, field: current, unit: A}   # current: constant 3
  # battery_charge: {topic: /battery, field: charge}   # charge: constant 4
  # battery_capacity: {topic: /battery, field: capacity}   # capacity: constant 6
  # battery_design_capacity: {topic: /battery, field: design_capacity}   # design_capacity: constant 7
  # battery_percentage: {topic: /battery, field: percentage}   # percentage: constant 8
  # battery_power_supply_status: {topic: /battery, field: power_supply_status}   # power_supply_status: constant 9
  # battery_power_supply_health: {topic: /battery, field: power_supply_health}   # power_supply_health: constant 0
  # battery_power_supply_technology: {topic: /battery, field: power_supply_technology}   # power_supply_technology: constant 10
  # battery_present: {topic: /battery, field: present}   # present: flag
  battery_cell_voltage: {topic: /battery, field: cell_voltage}   # cell_voltage: 3 numbers
  battery_cell_voltage_norm: {norm: battery_cell_voltage}
  # battery_location: {topic: /battery, field: location}   # location: text, constant noth_pole
  # battery_serial_number: {topic: /battery, field: serial_number}   # serial_number: text, constant 666
  # /pose (geometry_msgs/msg/PoseStamped; 1565 messages, every 0.0401 s); stamped: header.stamp
  pose_pose_position: {topic: /pose, field: pose.position, unit: m}   # pose.position: (x, y, z)
  pose_pose_position_norm: {norm: pose_pose_position}
  pose_pose_orientation: {topic: /pose, field: pose.orientation}   # pose.orientation: quaternion (x, y, z, w); its _angle: how far it turned from the first sample
  pose_pose_orientation_angle: {angle_from_first: pose_pose_orientation}

windows:
  whole: {}

metrics:
  imu_orientation_angle_p99: {reducer: p99, signal: imu_orientation_angle}
  imu_orientation_angle_median: {reducer: median, signal: imu_orientation_angle}
  imu_orientation_angle_max: {reducer: max, signal: imu_orientation_angle}
  battery_cell_voltage_norm_p99: {reducer: p99, signal: battery_cell_voltage_norm}
  battery_cell_voltage_norm_median: {reducer: median, signal: battery_cell_voltage_norm}
  battery_cell_voltage_norm_max: {reducer: max, signal: battery_cell_voltage_norm}
  pose_pose_position_norm_p99: {reducer: p99, signal: pose_pose_position_norm}
  pose_pose_position_norm_median: {reducer: median, signal: pose_pose_position_norm}
  pose_pose_position_norm_max: {reducer: max, signal: pose_pose_position_norm}
  battery_voltage_p99: {reducer: p99, signal: battery_voltage}
  battery_voltage_median: {reducer: median, signal: battery_voltage}
  battery_voltage_max: {reducer: max, signal: battery_voltage}
  pose_pose_orientation_angle_p99: {reducer: p99, signal: pose_pose_orientation_angle}
  pose_pose_orientation_angle_median: {reducer: median, signal: pose_pose_orientation_angle}
  pose_pose_orientation_angle_max: {reducer: max, signal: pose_pose_orientation_angle}

figures:
  imu_orientation_angle: {kind: overlay, signal: imu_orientation_angle}
  battery_cell_voltage_norm: {kind: overlay, signal: battery_cell_voltage_norm}
  pose_pose_position_norm: {kind: overlay, signal: pose_pose_position_norm}

outputs:
  root: logs
  summary: [imu_orientation_angle_p99, battery_cell_voltage_norm_p99, pose_pose_position_norm_p99, battery_voltage_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: imu_orientation_angle_p99, direction: lower}]}
