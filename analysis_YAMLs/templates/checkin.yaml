# The nightly check-in of the demo inspection mission: the example to copy.
# Schema reference: docs/template.md. Every key is validated before any work starts.
version: 1
experiment: demo_inspection
title: "Demo inspection pass: nightly check-in"
description: >-
  A free-flying space robot (a spacecraft base carrying a 7-DOF arm with a camera at the end
  effector) flies the same logged inspection mission every night. Each variant is one
  controller configuration flown on that mission; the question is which variant is better and
  whether a proposed change is safe in the regime it will fly in (camera targeting on or off).

runs:
  path: logs/demo/inspection          # relative to the current directory
  glob: "*.mcap"
  metadata: breve_run                 # MCAP metadata record written by the recorder
  variant_key: variant
  seed_key: seed
  regime_keys: [targeting]
  incumbent: incumbent
  demo_campaign: analysis_YAMLs/campaigns/demo.yaml   # generated into runs.path when it holds no logs

alignment:
  clock: /breve/state                 # the control-rate state is the common time base
  method: previous                    # a value holds until the next sample
  # no tolerance_s: each signal's own is 5 of its topic's typical periods; states (the phase) are
  # held until they change; min_coverage (default 0.95): the fraction of a window's clock samples
  # a metric needs a value at

signals:
  # logged configuration, for recomputing the witnesses with Pinocchio
  q:            {topic: /breve/state, field: q, unit: "rad", description: "[base position, base quaternion xyzw, arm joints]"}
  # centre of mass of the whole system (base + arm): not the base
  p_c:          {topic: /breve/com, field: p_c, unit: m}
  p_c_ref:      {topic: /breve/com, field: p_c_ref, unit: m}
  p_c_err:      {diff: [p_c, p_c_ref], description: "COM position error vector"}
  p_c_err_norm: {norm: p_c_err, description: "COM position error |p_c - p_c_ref|"}
  v_c:          {topic: /breve/com, field: v_c, unit: m/s}
  v_c_ref:      {topic: /breve/com, field: v_c_ref, unit: m/s}
  v_c_err:      {diff: [v_c, v_c_ref]}
  v_c_err_norm: {norm: v_c_err, description: "COM velocity error |v_c - v_c_ref|"}
  # the base (free-flyer body)
  z_b:          {topic: /breve/base, field: z_b, unit: "1", description: "base attitude error versine 1 - cos(angle)"}
  base_angle:   {topic: /breve/base, field: pointing_angle, unit: rad}
  z_b_check:    {versine: base_angle, description: "z_b recomputed from the logged angle"}
  omega_b:      {topic: /breve/base, field: omega_b, unit: rad/s}
  omega_b_norm: {norm: omega_b}
  # end effector (camera)
  ee:           {topic: /breve/ee, field: position, unit: m}
  ee_ref:       {topic: /breve/ee, field: position_ref, unit: m}
  pe_vec:       {diff: [ee, ee_ref]}
  pe:           {norm: pe_vec, description: "EE position error"}
  reach:        {topic: /breve/ee, field: reach, unit: m, description: "shoulder to EE distance"}
  camera_angle: {topic: /breve/ee, field: camera_angle, unit: rad}
  in_fov:       {topic: /breve/ee, field: target_in_fov, unit: bool}
  # witnesses (undamped maps) and what the damped sites did
  s_min_J:      {topic: /breve/witness, field: s_min_j, unit: "1"}
  s_min_G:      {topic: /breve/witness, field: s_min_g, unit: "1"}
  cond_J:       {topic: /breve/witness, field: cond_j, unit: "1"}
  lambda_J:     {topic: /breve/witness, field: lambda_j, unit: "1"}
  lambda_G:     {topic: /breve/witness, field: lambda_g, unit: "1"}
  tier:         {topic: /breve/witness, field: tier, unit: "1"}
  # the mission phase (an enum, uint8) is published at 10 Hz and on change: a state, held until it changes
  phase:        {topic: /breve/mission/phase, field: phase, unit: "1"}

windows:
  operational: {signal: phase, equals: 1}
  whole: {}

metrics:
  pe_p99:              {reducer: p99, signal: pe, window: operational, description: "EE position error, 99th percentile", direction: lower}
  pe_median:           {reducer: median, signal: pe, window: operational, description: "EE position error, median", direction: lower}
  pe_max:              {reducer: max, signal: pe, window: operational}
  s_min_J_min:         {reducer: min, signal: s_min_J, window: operational, description: "closest approach to the J_oplus singularity", direction: higher}
  s_min_J_frac_below:  {reducer: frac_below, signal: s_min_J, window: operational, floor: 0.025, description: "fraction of the window below the 0.025 safety floor", direction: lower}
  s_min_J_longest_below_s: {reducer: longest_below_s, signal: s_min_J, window: operational, floor: 0.025, description: "longest sustained stretch below the safety floor"}
  s_min_G_min:         {reducer: min, signal: s_min_G, window: operational, direction: higher}
  s_min_G_p01:         {reducer: p1, signal: s_min_G, window: operational}
  reach_p99:           {reducer: p99, signal: reach, window: operational, description: "shoulder to EE distance, 99th percentile"}
  reach_max:           {reducer: max, signal: reach, window: operational}
  coverage:            {reducer: coverage, signal: in_fov, window: operational, description: "fraction of the window with the target inside the camera's half field of view", direction: higher}
  camera_angle_p99:    {reducer: p99, signal: camera_angle, window: operational}
  z_b_p99:             {reducer: p99, signal: z_b, window: operational, description: "base attitude versine, 99th percentile", direction: lower}
  z_b_max:             {reducer: max, signal: z_b, window: operational}
  z_b_check_max:       {reducer: max, signal: z_b_check, window: operational, description: "versine of the logged angle, to compare with z_b_max"}
  p_c_err_p99:         {reducer: p99, signal: p_c_err_norm, window: operational, description: "COM position error, 99th percentile"}
  v_c_err_p99:         {reducer: p99, signal: v_c_err_norm, window: operational, description: "COM velocity error, 99th percentile"}
  omega_b_p99:         {reducer: p99, signal: omega_b_norm, window: operational}
  lambda_G_mean:       {reducer: mean, signal: lambda_G, window: operational}
  lambda_J_max:        {reducer: max, signal: lambda_J, window: operational}
  hold_tier_frac:      {reducer: frac_above, signal: tier, window: operational, floor: 1.5, description: "fraction of the window holding the last good J_oplus inverse"}
  operational_s:       {reducer: duration_s, signal: pe, window: operational}

witnesses:
  # the robot's own model: the witnesses recomputed from the logged q with Pinocchio (breve.urdf:
  # a robot the tool ships; your own is a path relative to this file)
  model: {urdf: breve.urdf, root: free_flyer, ee_frame: camera, reach_origin: shoulder}
  q: q                                # the whole configuration: base position, quaternion, 7 arm joints
  compare: {p_c: p_c, s_min_J: s_min_J, s_min_G: s_min_G}
  tolerance: 1.0e-6
  collapse_floor: 0.025
  window: operational

figures:
  com_position_error:
    kind: overlay
    signal: p_c_err_norm
    title: "COM position error |p_c - p_c_ref| (system centre of mass, base + arm)"
    description: "Tracking error of the whole system's centre of mass (base and arm together, not the base) against its reference; the operational window shaded."
    ylabel: "COM position error [m]"
    xlabel: "mission time [s]"
    yscale: linear
    shade: operational
  com_velocity_error:
    kind: overlay
    signal: v_c_err_norm
    title: "COM velocity error |v_c - v_c_ref|"
    description: "COM velocity error: the first block of the coordinated velocity y, where the Gamma damping acts first."
    ylabel: "COM velocity error [m/s]"
    xlabel: "mission time [s]"
    yscale: linear
    shade: operational
  s_min_G:
    kind: overlay
    signal: s_min_G
    title: "Singularity witness s_min(Gamma), undamped"
    description: "Smallest singular value of the undamped coordinated-velocity map Gamma, with the incumbent's and the low onset's Gamma floors."
    ylabel: "s_min(Gamma) [-]"
    xlabel: "mission time [s]"
    yscale: log
    shade: operational
    hlines: [{y: 0.05, label: "Gamma onset floor 0.05 (incumbent)"}, {y: 0.02, label: "onset floor 0.020 (low_onset)"}]
  s_min_J:
    kind: overlay
    signal: s_min_J
    title: "Singularity witness s_min(J_oplus), undamped"
    description: "Distance to the end-effector singularity: the smallest singular value of the undamped J_oplus against the 0.025 safety floor. A variant that dives below the floor in the operational window flies into the reach singularity."
    headline: true
    ylabel: "s_min(J_oplus) [-]"
    xlabel: "mission time [s]"
    yscale: log
    shade: operational
    hlines: [{y: 0.025, label: "safety floor 0.025"}]
  ee_position_error:
    kind: overlay
    signal: pe
    title: "EE position error"
    description: "End-effector (camera) position error |p_e - p_e_ref|, the tracking a lower Gamma floor claims to improve."
    ylabel: "EE position error [m]"
    xlabel: "mission time [s]"
    yscale: linear
    shade: operational
  reach:
    kind: overlay
    signal: reach
    title: "Reach: shoulder to EE distance"
    description: "Shoulder to end-effector distance; the arm's reach is 0.5 m."
    ylabel: "reach [m]"
    xlabel: "mission time [s]"
    yscale: linear
    shade: operational

outputs:
  root: logs
  summary: [pe_p99, pe_median, s_min_J_min, s_min_J_frac_below, s_min_G_min, reach_p99, coverage, z_b_p99]

claims:
  # The reference case (DESIGN.md): a lower Gamma onset floor looks like a tracking win, and is one
  # only by flying the arm into the reach singularity (docs/demo_mission.md says why).
  - id: low_onset_beats_incumbent
    description: "Lowering the Gamma onset floor 0.05 -> 0.020 improves EE tracking with camera targeting ON"
    candidate: low_onset
    incumbent: incumbent
    regime: {targeting: "on"}
    improves:
      - {metric: pe_median, direction: lower}
      - {metric: pe_p99, direction: lower}
    gates:
      - {metric: s_min_J_frac_below, op: "<=", value: 0.05}     # at most 5 % of the window below the 0.025 safety floor
      - {metric: s_min_J_min, op: ">=", value: 0.0025}          # never closer than a tenth of the safety floor
      - {metric: s_min_G_min, op: ">=", value: 0.0025}          # the same for the Gamma map
      - {metric: coverage, op: ">=", value: 0.99}
      - {metric: reach_p99, op: "<=", value: 0.35}              # 1 cm inside the 0.36 m the camera reaches straight-armed, wrist at its limit
      - {metric: z_b_p99, op: "<=", relative: 1.5}              # base attitude error at most 1.5x the incumbent's
    evidence: {min_samples: 500}
  # The same change argued for targeting ON from targeting-OFF runs: never judged on a proxy. On the
  # OFF runs it would pass (the proxy evidence beside the verdict): there the low onset tracks better
  # and is the better conditioned one, which is exactly what the ON runs contradict.
  - id: low_onset_on_off_proxy
    description: "The low onset is safe for targeting ON because with targeting OFF it tracks better and is better conditioned"
    candidate: low_onset_off
    incumbent: incumbent_off
    regime: {targeting: "on"}
    improves:
      - {metric: pe_median, direction: lower}
      - {metric: s_min_J_frac_below, direction: lower}
    gates:
      - {metric: s_min_J_frac_below, op: "<=", value: 0.05}
      - {metric: s_min_J_min, op: ">=", value: 0.0025}
    evidence: {min_samples: 500}
  # What the targeting-OFF runs can honestly support: the low onset in the regime they flew.
  - id: low_onset_off_tracking
    description: "With targeting OFF, the low onset improves EE tracking without giving up conditioning"
    candidate: low_onset_off
    incumbent: incumbent_off
    regime: {targeting: "off"}
    improves:
      - {metric: pe_median, direction: lower}
      - {metric: pe_p99, direction: lower}
    gates:
      - {metric: s_min_J_frac_below, op: "<=", value: 0.05}
      - {metric: s_min_J_min, op: ">=", value: 0.0025}
      - {metric: reach_p99, op: "<=", value: 0.49}
      - {metric: z_b_p99, op: "<=", relative: 1.5}
    evidence: {min_samples: 500}
