# A starter check-in template, written by `checkin init` from 1 log(s) (out.mcap).
# It loads and runs as written. Next: enable the signals you want (the commented ones), name
# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).
# Each signal's tolerance_s is 5 periods of its own topic (longer is a gap); states and one-shot topics
# hold for the whole run.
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
  tolerance_s: 0.5   # the clock topic's; each signal below has its own

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # rosout (rosgraph_msgs/msg/Log; 194 messages, every 0.1 s); stamped: header.stamp; topics: /rosout
  # rosout_level: {topic: rosout, field: level, align: previous, tolerance_s: 9.63}   # level: a state, values 2, 4
  rosout_name: {topic: rosout, field: name, align: previous, tolerance_s: 9.63}   # name: text, 2 distinct values
  # rosout_msg: {topic: rosout, field: msg, align: previous, tolerance_s: 9.63}   # msg: text, 5 distinct values
  # rosout_file: {topic: rosout, field: file, align: previous, tolerance_s: 9.63}   # file: text, 2 distinct values
  # rosout_function: {topic: rosout, field: function, align: previous, tolerance_s: 9.63}   # function: text, 4 distinct values
  # rosout_line: {topic: rosout, field: line, align: previous, tolerance_s: 9.63}   # line: a state, values 14, 16, 211, 394, 662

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
