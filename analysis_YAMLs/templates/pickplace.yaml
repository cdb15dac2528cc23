# The nightly check-in of the second shipped example: a fixed-base 7-DOF arm (the Franka Panda's
# published kinematics) picking an object and placing it on a far or a near shelf, logged with
# standard ROS 2 messages (JointState, PoseStamped, String, Float64). The example to copy for a
# robot of your own. Schema reference: docs/template.md; the example: docs/robots.md.
version: 1
experiment: demo_pickplace
title: "Pick-and-place (Panda): nightly check-in"
description: >-
  A fixed-base 7-DOF arm (the Franka Panda's kinematics) picks an object and places it on a far
  shelf, at the edge of its reach, or a near one, which asks joint 7 for a turn close to its
  limit. Each variant is one controller configuration; a claim is judged on the shelf it names.

runs:
  path: logs/demo/pickplace           # relative to the project folder
  metadata: pickplace_run             # the recorder's metadata record
  variant_key: variant
  seed_key: seed
  regime_keys: [shelf]                # far: at the edge of the reach; near: a turn joint 7 cannot make
  incumbent: incumbent
  demo_campaign: analysis_YAMLs/campaigns/pickplace.yaml

alignment:
  # the 100 Hz controller ticks: each controller topic is logged right after the joint state it
  # answered, so at a tick the last joint state logged ("previous") is the one it acted on
  clock: /controller/s_min
  method: previous
  # no tolerance_s: each signal's own is 5 of its topic's typical periods (the 100 Hz topics: 50 ms);
  # the task phase (text) is a state, held until it changes

signals:
  # joints by name (ROS promises no order); the fingers join the message at 3 s: NaN before
  q_arm:       {topic: /joint_states, field: position, names: name, select: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7], unit: rad}
  q7:          {topic: /joint_states, field: position, names: name, select: panda_joint7, unit: rad, description: "joint 7 (limit 2.8973 rad)"}
  finger:      {topic: /joint_states, field: position, names: name, select: panda_finger_joint1, unit: m}
  # the tool centre point (TCP) and its target, as PoseStamped, placed at their header stamps
  # (the measurement time; the recorder writes them 1.2 ms later)
  ee:          {topic: /ee_pose, field: pose.position, unit: m, time: header.stamp}
  ee_ref:      {topic: /ee_target, field: pose.position, unit: m, time: header.stamp}
  pe_vec:      {diff: [ee, ee_ref]}
  pe:          {norm: pe_vec, description: "TCP position error"}
  ee_quat:     {topic: /ee_pose, field: pose.orientation, time: header.stamp}
  ee_ref_quat: {topic: /ee_target, field: pose.orientation, time: header.stamp}
  oe:          {angle_between: [ee_quat, ee_ref_quat], description: "TCP orientation error"}
  # what the controller logged (std_msgs/Float64, right after the joint state it answered)
  s_min_J:     {topic: /controller/s_min, field: data, unit: "1", description: "smallest singular value of the 6x7 TCP Jacobian (the controller's)"}
  # recomputed from the logged joints with the robot's own URDF (witnesses below)
  manipulability: {witness: manipulability, description: "Yoshikawa manipulability of the TCP Jacobian, recomputed"}
  reach:       {witness: reach, description: "distance from joint 1's mount to the TCP, recomputed"}
  damping:     {topic: /controller/damping, field: data, unit: "1"}
  margin:      {topic: /controller/joint_limit_margin, field: data, unit: rad, description: "distance of the nearest arm joint to its limit"}
  effort:      {topic: /controller/effort_norm, field: data, unit: N m}
  phase:       {topic: /task_phase, field: data}   # approach / grasp / place: a state

windows:
  place: {signal: phase, equals: place}
  handling: {signal: phase, in: [grasp, place]}
  whole: {}

metrics:
  pe_p99:             {reducer: p99, signal: pe, window: place, description: "TCP position error p99 while placing"}
  pe_median:          {reducer: median, signal: pe, window: place}
  oe_p99:             {reducer: p99, signal: oe, window: whole}
  s_min_J_min:        {reducer: min, signal: s_min_J, window: place}
  s_min_J_frac_below: {reducer: frac_below, signal: s_min_J, window: place, floor: 0.02, description: "fraction of the place window below the 0.02 floor"}
  s_min_J_longest_below_s: {reducer: longest_below_s, signal: s_min_J, window: place, floor: 0.02}
  manipulability_min: {reducer: min, signal: manipulability, window: place}
  reach_p99:          {reducer: p99, signal: reach, window: place}
  margin_min:         {reducer: min, signal: margin, window: whole}
  q7_max:             {reducer: max, signal: q7, window: whole}
  effort_p99:         {reducer: p99, signal: effort, window: whole}
  damping_max:        {reducer: max, signal: damping, window: place}
  finger_final:       {reducer: final, signal: finger, window: handling}

witnesses:
  # the robot's own model (a path relative to this file, or a robot the tool ships)
  model:
    urdf: panda.urdf
    root: fixed
    ee_frame: panda_hand_tcp
    joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
  q: q_arm                            # the joints by name, one column each
  joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
  rows: full                          # the 6x7 Jacobian the controller inverts (position rows hide the stretch)
  compare: {s_min_J: s_min_J}         # the controller's belief against the recomputation
  tolerance: 1.0e-9
  collapse_floor: 0.02
  window: place

figures:
  s_min_J:
    {kind: overlay, signal: s_min_J, yscale: log, shade: place, headline: true, ylabel: "s_min(J) [-]",
     title: "smallest singular value of the TCP Jacobian", hlines: [{y: 0.02, label: "floor 0.02"}, {y: 0.06, label: "onset 0.06"}],
     description: "Distance to the TCP Jacobian's singularity (the controller's s_min) against the 0.02 floor and the damping onset; the place window shaded. A variant that stretches to the far shelf collapses here."}
  pe:      {kind: overlay, signal: pe, shade: place, title: "TCP position error", ylabel: "TCP position error [m]",
            description: "TCP position error against its target; the place window shaded."}
  oe:      {kind: overlay, signal: oe, shade: place, title: "TCP orientation error", ylabel: "orientation error [rad]",
            description: "TCP orientation error (the rotation angle between the TCP and its target)."}
  q7:      {kind: overlay, signal: q7, title: "joint 7", ylabel: "joint 7 [rad]", hlines: [{y: 2.8973, label: "joint 7 limit"}],
            description: "Joint 7 against its limit: the near shelf asks for a turn it cannot make without joint-limit avoidance."}

outputs:
  root: logs
  summary: [pe_p99, oe_p99, s_min_J_min, s_min_J_frac_below, manipulability_min, margin_min, effort_p99]

claims:
  - id: low_onset_far_tracking
    description: "A DLS damping onset of 0.005 instead of 0.06 improves placing on the far shelf"
    candidate: low_onset
    regime: {shelf: far}
    improves:
      - {metric: pe_p99, direction: lower}
    gates:
      - {metric: s_min_J_min, op: ">=", value: 0.01}
      - {metric: s_min_J_frac_below, op: "<=", value: 0.05}
      - {metric: effort_p99, op: "<=", relative: 1.1}
    evidence: {min_samples: 300}
  - id: low_onset_far_on_near_proxy
    description: "The low onset is safe on the far shelf because it is on the near one"
    candidate: low_onset_near
    incumbent: incumbent_near
    regime: {shelf: far}
    improves:
      - {metric: pe_p99, direction: lower}
    gates:
      - {metric: s_min_J_min, op: ">=", value: 0.01}
  - id: jl_avoid_near_orientation
    description: "Nullspace joint-limit avoidance keeps joint 7 off its limit and the object aligned on the near shelf"
    candidate: jl_avoid_near
    incumbent: incumbent_near
    regime: {shelf: near}
    improves:
      - {metric: oe_p99, direction: lower}
      - {metric: margin_min, direction: higher, min_effect: 0.01}   # rad: the incumbent's margin is ~0, a percentage of it means nothing
    gates:
      - {metric: s_min_J_min, op: ">=", value: 0.05}
      - {metric: pe_p99, op: "<=", relative: 1.5}
      - {metric: effort_p99, op: "<=", relative: 1.1}
      - {metric: margin_min, op: ">=", value: 0.02}
    evidence: {min_samples: 300}
