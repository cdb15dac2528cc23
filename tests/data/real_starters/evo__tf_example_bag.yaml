# A starter check-in template, written by `checkin init` from 1 log(s) (tf_example_bag.mcap).
# It loads and runs as written. Next: enable the signals you want (the commented ones), name
# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).
# Alignment: every signal follows the default rule (docs/template.md, alignment), so none writes a
# tolerance: a measurement is sampled within 5 periods of its own topic (a longer silence is a
# gap: no value there), text, flags, small integers and latched topics hold until they change, a
# one-shot topic is a constant. `hold: true` marks a state the rule would sample (a wide integer,
# a topic logged twice); give a signal `tolerance_s` only to override the rule.
# The logs hold no number a metric can reduce (text, states, ROS infrastructure only): the metric below
# counts the samples of one field; add signals when the logs hold measurements.
version: 1
experiment: evo            # the folder evo
title: "evo: nightly check-in"

runs:
  path: <real-recordings>/evo            # the logs are outside the project: an absolute path
  glob: tf_example_bag.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: tf_example_bag        # the variant every other one is compared with

alignment:
  clock: /tf   # steady, 517 messages, every 0.101 s, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /tf (tf2_msgs/msg/TFMessage; 517 messages, every 0.101 s); stamped: transforms.header.stamp; transforms.header.frame_id: odom; transforms.child_frame_id: base_footprint
  tf_transforms_transform_translation_x: {topic: /tf, field: transforms.transform.translation.x, unit: m}   # transforms.transform.translation.x: 1 number per message; its _0: the first
  tf_transforms_transform_translation_x_0: {column: [tf_transforms_transform_translation_x, 0]}
  # tf_transforms_transform_translation_y: {topic: /tf, field: transforms.transform.translation.y, unit: m}   # transforms.transform.translation.y: 1 number per message; its _0: the first
  # tf_transforms_transform_translation_y_0: {column: [tf_transforms_transform_translation_y, 0]}
  # tf_transforms_transform_translation_z: {topic: /tf, field: transforms.transform.translation.z, unit: m}   # transforms.transform.translation.z: 1 number per message; its _0: the first
  # tf_transforms_transform_translation_z_0: {column: [tf_transforms_transform_translation_z, 0]}
  # tf_transforms_transform_rotation_x: {topic: /tf, field: transforms.transform.rotation.x}   # transforms.transform.rotation.x: 1 number per message; its _0: the first
  # tf_transforms_transform_rotation_x_0: {column: [tf_transforms_transform_rotation_x, 0]}
  # tf_transforms_transform_rotation_y: {topic: /tf, field: transforms.transform.rotation.y}   # transforms.transform.rotation.y: 1 number per message; its _0: the first
  # tf_transforms_transform_rotation_y_0: {column: [tf_transforms_transform_rotation_y, 0]}
  # tf_transforms_transform_rotation_z: {topic: /tf, field: transforms.transform.rotation.z}   # transforms.transform.rotation.z: 1 number per message; its _0: the first
  # tf_transforms_transform_rotation_z_0: {column: [tf_transforms_transform_rotation_z, 0]}
  # tf_transforms_transform_rotation_w: {topic: /tf, field: transforms.transform.rotation.w}   # transforms.transform.rotation.w: 1 number per message; its _0: the first
  # tf_transforms_transform_rotation_w_0: {column: [tf_transforms_transform_rotation_w, 0]}

  # Not in this starter: 1 topic(s). The 48 most relevant topics (not infrastructure,
  # spanning most of the log, steady, many messages) are read; these were left out or hold no signal.
  # `checkin info LOG` lists every topic with its fields; add one as
  #   my_signal: {topic: /the/topic, field: the.field}
  #   /tf_static (tf2_msgs/msg/TFMessage; 1 message): ROS infrastructure (transforms, log, parameters): not a measurement

windows:
  whole: {}

metrics:
  tf_transforms_transform_translation_x_count: {reducer: count, signal: tf_transforms_transform_translation_x_0}   # samples of the signal

figures: {}

outputs:
  root: logs
  summary: [tf_transforms_transform_translation_x_count]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: tf_transforms_transform_translation_x_count, direction: lower}]}
