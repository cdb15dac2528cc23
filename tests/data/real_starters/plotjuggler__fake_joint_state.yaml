# A starter check-in template, written by `checkin init` from 1 log(s) (fake_joint_state.mcap).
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
  glob: fake_joint_state.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: fake_joint_state        # the variant every other one is compared with

alignment:
  clock: /fake_joints_state   # steady, 2725 messages, every 0.001 s, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /fake_joints_state (sensor_msgs/msg/JointState; 2725 messages, every 0.001 s); stamped: header.stamp; name: joint_0, joint_1, joint_2, joint_3, joint_4, joint_5
  fake_joints_state_position_joint_0: {topic: /fake_joints_state, field: position, names: name, select: joint_0, unit: rad}   # position of joint_0, by name
  fake_joints_state_position_joint_1: {topic: /fake_joints_state, field: position, names: name, select: joint_1, unit: rad}   # position of joint_1, by name
  fake_joints_state_position_joint_2: {topic: /fake_joints_state, field: position, names: name, select: joint_2, unit: rad}   # position of joint_2, by name
  fake_joints_state_position_joint_3: {topic: /fake_joints_state, field: position, names: name, select: joint_3, unit: rad}   # position of joint_3, by name
  fake_joints_state_position_joint_4: {topic: /fake_joints_state, field: position, names: name, select: joint_4, unit: rad}   # position of joint_4, by name
  fake_joints_state_position_joint_5: {topic: /fake_joints_state, field: position, names: name, select: joint_5, unit: rad}   # position of joint_5, by name
  # fake_joints_state_velocity_joint_0: {topic: /fake_joints_state, field: velocity, names: name, select: joint_0, unit: rad/s}   # velocity of joint_0, by name
  # fake_joints_state_velocity_joint_1: {topic: /fake_joints_state, field: velocity, names: name, select: joint_1, unit: rad/s}   # velocity of joint_1, by name
  # fake_joints_state_velocity_joint_2: {topic: /fake_joints_state, field: velocity, names: name, select: joint_2, unit: rad/s}   # velocity of joint_2, by name
  # fake_joints_state_velocity_joint_3: {topic: /fake_joints_state, field: velocity, names: name, select: joint_3, unit: rad/s}   # velocity of joint_3, by name
  # fake_joints_state_velocity_joint_4: {topic: /fake_joints_state, field: velocity, names: name, select: joint_4, unit: rad/s}   # velocity of joint_4, by name
  # fake_joints_state_velocity_joint_5: {topic: /fake_joints_state, field: velocity, names: name, select: joint_5, unit: rad/s}   # velocity of joint_5, by name
  # fake_joints_state_effort_joint_0: {topic: /fake_joints_state, field: effort, names: name, select: joint_0, unit: "N m"}   # effort of joint_0, by name
  # fake_joints_state_effort_joint_1: {topic: /fake_joints_state, field: effort, names: name, select: joint_1, unit: "N m"}   # effort of joint_1, by name
  # fake_joints_state_effort_joint_2: {topic: /fake_joints_state, field: effort, names: name, select: joint_2, unit: "N m"}   # effort of joint_2, by name
  # fake_joints_state_effort_joint_3: {topic: /fake_joints_state, field: effort, names: name, select: joint_3, unit: "N m"}   # effort of joint_3, by name
  # fake_joints_state_effort_joint_4: {topic: /fake_joints_state, field: effort, names: name, select: joint_4, unit: "N m"}   # effort of joint_4, by name
  # fake_joints_state_effort_joint_5: {topic: /fake_joints_state, field: effort, names: name, select: joint_5, unit: "N m"}   # effort of joint_5, by name

windows:
  whole: {}

metrics:
  fake_joints_state_position_joint_0_p99: {reducer: p99, signal: fake_joints_state_position_joint_0}
  fake_joints_state_position_joint_0_median: {reducer: median, signal: fake_joints_state_position_joint_0}
  fake_joints_state_position_joint_0_max: {reducer: max, signal: fake_joints_state_position_joint_0}
  fake_joints_state_position_joint_1_p99: {reducer: p99, signal: fake_joints_state_position_joint_1}
  fake_joints_state_position_joint_1_median: {reducer: median, signal: fake_joints_state_position_joint_1}
  fake_joints_state_position_joint_1_max: {reducer: max, signal: fake_joints_state_position_joint_1}
  fake_joints_state_position_joint_2_p99: {reducer: p99, signal: fake_joints_state_position_joint_2}
  fake_joints_state_position_joint_2_median: {reducer: median, signal: fake_joints_state_position_joint_2}
  fake_joints_state_position_joint_2_max: {reducer: max, signal: fake_joints_state_position_joint_2}
  fake_joints_state_position_joint_3_p99: {reducer: p99, signal: fake_joints_state_position_joint_3}
  fake_joints_state_position_joint_3_median: {reducer: median, signal: fake_joints_state_position_joint_3}
  fake_joints_state_position_joint_3_max: {reducer: max, signal: fake_joints_state_position_joint_3}
  fake_joints_state_position_joint_4_p99: {reducer: p99, signal: fake_joints_state_position_joint_4}
  fake_joints_state_position_joint_4_median: {reducer: median, signal: fake_joints_state_position_joint_4}
  fake_joints_state_position_joint_4_max: {reducer: max, signal: fake_joints_state_position_joint_4}
  fake_joints_state_position_joint_5_p99: {reducer: p99, signal: fake_joints_state_position_joint_5}
  fake_joints_state_position_joint_5_median: {reducer: median, signal: fake_joints_state_position_joint_5}
  fake_joints_state_position_joint_5_max: {reducer: max, signal: fake_joints_state_position_joint_5}

figures:
  fake_joints_state_position_joint_0: {kind: overlay, signal: fake_joints_state_position_joint_0}
  fake_joints_state_position_joint_1: {kind: overlay, signal: fake_joints_state_position_joint_1}
  fake_joints_state_position_joint_2: {kind: overlay, signal: fake_joints_state_position_joint_2}

outputs:
  root: logs
  summary: [fake_joints_state_position_joint_0_p99, fake_joints_state_position_joint_1_p99, fake_joints_state_position_joint_2_p99, fake_joints_state_position_joint_3_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: fake_joints_state_position_joint_0_p99, direction: lower}]}
