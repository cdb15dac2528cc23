# A starter check-in template, written by `checkin init` from 1 log(s) (example.mcap).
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
  glob: example.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: example        # the variant every other one is compared with

alignment:
  clock: /turtle1/pose   # steady, 1344 messages, every 0.0161 s, 99% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /turtle1/color_sensor (turtlesim/msg/Color; 1351 messages, every 0.016 s)
  # turtle1_color_sensor_r: {topic: /turtle1/color_sensor, field: r}   # r: a state, values 69, 179
  # turtle1_color_sensor_g: {topic: /turtle1/color_sensor, field: g}   # g: a state, values 86, 184
  # turtle1_color_sensor_b: {topic: /turtle1/color_sensor, field: b}   # b: constant 255
  # /turtle2/color_sensor (turtlesim/msg/Color; 1344 messages, every 0.016 s)
  # turtle2_color_sensor_r: {topic: /turtle2/color_sensor, field: r}   # r: a state, values 69, 179
  # turtle2_color_sensor_g: {topic: /turtle2/color_sensor, field: g}   # g: a state, values 86, 184
  # turtle2_color_sensor_b: {topic: /turtle2/color_sensor, field: b}   # b: constant 255
  # /turtle1/pose (turtlesim/msg/Pose; 1344 messages, every 0.0161 s)
  turtle1_pose_x: {topic: /turtle1/pose, field: x}   # x (float32)
  turtle1_pose_y: {topic: /turtle1/pose, field: "y"}   # y (float32)
  # turtle1_pose_theta: {topic: /turtle1/pose, field: theta}   # theta (float32)
  # turtle1_pose_linear_velocity: {topic: /turtle1/pose, field: linear_velocity}   # linear_velocity (float32)
  # turtle1_pose_angular_velocity: {topic: /turtle1/pose, field: angular_velocity}   # angular_velocity (float32)
  # /turtle2/pose (turtlesim/msg/Pose; 1344 messages, every 0.0161 s)
  turtle2_pose_x: {topic: /turtle2/pose, field: x}   # x (float32)
  turtle2_pose_y: {topic: /turtle2/pose, field: "y"}   # y (float32)
  # turtle2_pose_theta: {topic: /turtle2/pose, field: theta}   # theta (float32)
  # turtle2_pose_linear_velocity: {topic: /turtle2/pose, field: linear_velocity}   # linear_velocity (float32)
  # turtle2_pose_angular_velocity: {topic: /turtle2/pose, field: angular_velocity}   # angular_velocity (float32)
  # /turtle2/cmd_vel (geometry_msgs/msg/Twist; 208 messages, every 0.101 s)
  turtle2_cmd_vel_linear: {topic: /turtle2/cmd_vel, field: linear, unit: m/s}   # linear: (x, y, z)
  turtle2_cmd_vel_linear_norm: {norm: turtle2_cmd_vel_linear}
  turtle2_cmd_vel_angular: {topic: /turtle2/cmd_vel, field: angular, unit: rad/s}   # angular: (x, y, z)
  turtle2_cmd_vel_angular_norm: {norm: turtle2_cmd_vel_angular}
  # /turtle1/cmd_vel (geometry_msgs/msg/Twist; 357 messages, every 0.031 s, 12 gaps)
  # turtle1_cmd_vel_linear: {topic: /turtle1/cmd_vel, field: linear, unit: m/s}   # linear: (x, y, z)
  # turtle1_cmd_vel_linear_norm: {norm: turtle1_cmd_vel_linear}
  # turtle1_cmd_vel_angular: {topic: /turtle1/cmd_vel, field: angular, unit: rad/s}   # angular: (x, y, z)
  # turtle1_cmd_vel_angular_norm: {norm: turtle1_cmd_vel_angular}

  # Not in this starter: 3 topic(s). The 48 most relevant topics (not infrastructure,
  # spanning most of the log, steady, many messages) are read; these were left out or hold no signal.
  # `checkin info LOG` lists every topic with its fields; add one as
  #   my_signal: {topic: /the/topic, field: the.field}
  #   /tf (tf2_msgs/msg/TFMessage; 2688 messages, every 0.016 s): ROS infrastructure (transforms, log, parameters): not a measurement
  #   /rosout (rosgraph_msgs/msg/Log; 10 messages, every 0.197 s): ROS infrastructure (transforms, log, parameters): not a measurement
  #   /tf_static (tf2_msgs/msg/TFMessage; 1 message): ROS infrastructure (transforms, log, parameters): not a measurement

windows:
  whole: {}

metrics:
  turtle1_pose_x_p99: {reducer: p99, signal: turtle1_pose_x}
  turtle1_pose_x_median: {reducer: median, signal: turtle1_pose_x}
  turtle1_pose_x_max: {reducer: max, signal: turtle1_pose_x}
  turtle2_pose_x_p99: {reducer: p99, signal: turtle2_pose_x}
  turtle2_pose_x_median: {reducer: median, signal: turtle2_pose_x}
  turtle2_pose_x_max: {reducer: max, signal: turtle2_pose_x}
  turtle2_cmd_vel_linear_norm_p99: {reducer: p99, signal: turtle2_cmd_vel_linear_norm}
  turtle2_cmd_vel_linear_norm_median: {reducer: median, signal: turtle2_cmd_vel_linear_norm}
  turtle2_cmd_vel_linear_norm_max: {reducer: max, signal: turtle2_cmd_vel_linear_norm}
  turtle1_pose_y_p99: {reducer: p99, signal: turtle1_pose_y}
  turtle1_pose_y_median: {reducer: median, signal: turtle1_pose_y}
  turtle1_pose_y_max: {reducer: max, signal: turtle1_pose_y}
  turtle2_pose_y_p99: {reducer: p99, signal: turtle2_pose_y}
  turtle2_pose_y_median: {reducer: median, signal: turtle2_pose_y}
  turtle2_pose_y_max: {reducer: max, signal: turtle2_pose_y}
  turtle2_cmd_vel_angular_norm_p99: {reducer: p99, signal: turtle2_cmd_vel_angular_norm}
  turtle2_cmd_vel_angular_norm_median: {reducer: median, signal: turtle2_cmd_vel_angular_norm}
  turtle2_cmd_vel_angular_norm_max: {reducer: max, signal: turtle2_cmd_vel_angular_norm}

figures:
  turtle1_pose_x: {kind: overlay, signal: turtle1_pose_x}
  turtle2_pose_x: {kind: overlay, signal: turtle2_pose_x}
  turtle2_cmd_vel_linear_norm: {kind: overlay, signal: turtle2_cmd_vel_linear_norm}

outputs:
  root: logs
  summary: [turtle1_pose_x_p99, turtle2_pose_x_p99, turtle2_cmd_vel_linear_norm_p99, turtle1_pose_y_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: turtle1_pose_x_p99, direction: lower}]}
