# A starter check-in template, written by `checkin init` from 1 log(s) (tutorial.mcap).
# It loads and runs as written. Next: enable the signals you want (the commented ones), name
# the windows your task has, choose metrics and the incumbent, and add claims (docs/template.md).
# Alignment: every signal follows the default rule (docs/template.md, alignment), so none writes a
# tolerance: a measurement is sampled within 5 periods of its own topic (a longer silence is a
# gap: no value there), text, flags, small integers and latched topics hold until they change, a
# one-shot topic is a constant. `hold: true` marks a state the rule would sample (a wide integer,
# a topic logged twice); give a signal `tolerance_s` only to override the rule.
version: 1
experiment: foxglove_tutorials            # the folder foxglove-tutorials
title: "foxglove_tutorials: nightly check-in"

runs:
  path: <real-recordings>/foxglove-tutorials            # the logs are outside the project: an absolute path
  glob: tutorial.mcap
  # no metadata record names a variant: each run's variant is its file name
  # without .mcap (no seed); a recorder that writes a record with `variant` and `seed` keys names them
  incumbent: tutorial        # the variant every other one is compared with

alignment:
  clock: battery   # steady, 51 messages, every 1 s, 100% of its log
  method: previous

signals:
  # battery (foxglove.Battery; 51 messages, every 1 s)
  battery_percentage: {topic: battery, field: percentage}   # percentage (float64)
  # speed (foxglove.Vector3; 51 messages, every 1 s)
  speed_x: {topic: speed, field: x}   # x (float64)
  speed_y: {topic: speed, field: "y"}   # y (float64)
  speed_z: {topic: speed, field: z}   # z (float64)
  # location (foxglove.LocationFix; 51 messages, every 1 s)
  location_latitude: {topic: location, field: latitude}   # latitude (float64)
  location_longitude: {topic: location, field: longitude}   # longitude (float64)

windows:
  whole: {}

metrics:
  battery_percentage_p99: {reducer: p99, signal: battery_percentage}
  battery_percentage_median: {reducer: median, signal: battery_percentage}
  battery_percentage_max: {reducer: max, signal: battery_percentage}
  speed_x_p99: {reducer: p99, signal: speed_x}
  speed_x_median: {reducer: median, signal: speed_x}
  speed_x_max: {reducer: max, signal: speed_x}
  location_latitude_p99: {reducer: p99, signal: location_latitude}
  location_latitude_median: {reducer: median, signal: location_latitude}
  location_latitude_max: {reducer: max, signal: location_latitude}
  speed_y_p99: {reducer: p99, signal: speed_y}
  speed_y_median: {reducer: median, signal: speed_y}
  speed_y_max: {reducer: max, signal: speed_y}
  location_longitude_p99: {reducer: p99, signal: location_longitude}
  location_longitude_median: {reducer: median, signal: location_longitude}
  location_longitude_max: {reducer: max, signal: location_longitude}
  speed_z_p99: {reducer: p99, signal: speed_z}
  speed_z_median: {reducer: median, signal: speed_z}
  speed_z_max: {reducer: max, signal: speed_z}

figures:
  battery_percentage: {kind: overlay, signal: battery_percentage}
  speed_x: {kind: overlay, signal: speed_x}
  location_latitude: {kind: overlay, signal: location_latitude}

outputs:
  root: logs
  summary: [battery_percentage_p99, speed_x_p99, location_latitude_p99, speed_y_p99]

# claims:   # what a candidate variant claims over the incumbent (docs/template.md, Claims)
#   - {id: my_claim, candidate: <variant>, improves: [{metric: battery_percentage_p99, direction: lower}]}
