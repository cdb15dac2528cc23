# A starter check-in template, written by `checkin init` from 1 log(s) (fake_sensors_sample.mcap).
# It loads and runs as written. Next: enable the signals you want (the commented ones), name
# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).
# Alignment: every signal follows the default rule (docs/template.md, alignment), so none writes a
# tolerance: a measurement is sampled within 5 periods of its own topic (a longer silence is a
# gap: no value there), text, flags, small integers and latched topics hold until they change, a
# one-shot topic is a constant. `hold: true` marks a state the rule would sample (a wide integer,
# a topic logged twice); give a signal `tolerance_s` only to override the rule.
# Nothing in these logs varies: the metrics below track constants (they still show a change night to night).
version: 1
experiment: inorbit            # the folder inorbit
title: "inorbit: nightly check-in"

runs:
  path: <real-recordings>/inorbit            # the logs are outside the project: an absolute path
  glob: fake_sensors_sample.mcap
  # no metadata record names a variant (the logs' records: rosbag2): each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: fake_sensors_sample        # the variant every other one is compared with

alignment:
  clock: /my_temperature   # steady, 10 messages, every 2 s, 96% of its log
  method: previous

signals:
  # A stamped topic's signal can be placed at its sensor time: add `time: header.stamp` (the stamp named).
  # /my_magnetic_field (sensor_msgs/msg/MagneticField; 10 messages, every 2 s); stamped: header.stamp
  # my_magnetic_field_magnetic_field: {topic: /my_magnetic_field, field: magnetic_field, unit: T}   # magnetic_field: (x, y, z) constant
  # my_magnetic_field_magnetic_field_0: {column: [my_magnetic_field_magnetic_field, 0]}
  # /my_temperature (sensor_msgs/msg/Temperature; 10 messages, every 2 s); stamped: header.stamp
  my_temperature_temperature: {topic: /my_temperature, field: temperature, unit: degC}   # temperature: constant 41
  my_temperature_variance: {topic: /my_temperature, field: variance}   # variance: constant 0

windows:
  whole: {}

metrics:
  my_temperature_temperature_p99: {reducer: p99, signal: my_temperature_temperature}
  my_temperature_temperature_median: {reducer: median, signal: my_temperature_temperature}
  my_temperature_temperature_max: {reducer: max, signal: my_temperature_temperature}
  my_temperature_variance_p99: {reducer: p99, signal: my_temperature_variance}
  my_temperature_variance_median: {reducer: median, signal: my_temperature_variance}
  my_temperature_variance_max: {reducer: max, signal: my_temperature_variance}

figures:
  my_temperature_temperature: {kind: overlay, signal: my_temperature_temperature}
  my_temperature_variance: {kind: overlay, signal: my_temperature_variance}

outputs:
  root: logs
  summary: [my_temperature_temperature_p99, my_temperature_variance_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: my_temperature_temperature_p99, direction: lower}]}
