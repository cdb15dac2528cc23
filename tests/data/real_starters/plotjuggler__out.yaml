# A starter check-in template, written by `checkin init` from 1 log(s) (out.mcap).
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
experiment: plotjuggler            # the folder plotjuggler
title: "plotjuggler: nightly check-in"

runs:
  path: <real-recordings>/plotjuggler            # the logs are outside the project: an absolute path
  glob: out.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: out        # the variant every other one is compared with

alignment:
  clock: rosout   # steady, 194 messages, every 0.1 s, 100% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # rosout (rosgraph_msgs/msg/Log; 194 messages, every 0.1 s); stamped: header.stamp; topics: /rosout
  # rosout_level: {topic: rosout, field: level}   # level: a state, values 2, 4
  rosout_name: {topic: rosout, field: name}   # name: text, 2 distinct values
  # rosout_msg: {topic: rosout, field: msg}   # msg: text, 5 distinct values
  # rosout_file: {topic: rosout, field: file}   # file: text, 2 distinct values
  # rosout_function: {topic: rosout, field: function}   # function: text, 4 distinct values
  # rosout_line: {topic: rosout, field: line}   # line: a state, values 14, 16, 211, 394, 662

windows:
  whole: {}

metrics:
  rosout_name_count: {reducer: count, signal: rosout_name}   # samples of the signal

figures: {}

outputs:
  root: logs
  summary: [rosout_name_count]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: rosout_name_count, direction: lower}]}
