# The demo campaign: one inspection pass, nine controller variants (dotted-key overrides of
# `base`), five seeds each. Variant names are stable identifiers used by templates and claims.
# How the geometry and the weights make the damping-onset trade-off: docs/demo_mission.md.
campaign: demo
mission_id: breve_inspection_pass_v2
description: >
  The arm deploys from its stowed pose to a camera station at the edge of its reach while the
  base closes in on a target beside and behind the station; with targeting on the camera must
  look back at it, which the straight arm cannot do. Incumbent Gamma onset floor 0.05 against
  the low-onset 0.020, a floor sweep and a damped low onset, targeting on and off.
seeds: 5
base:
  mission:
    targeting: true
    duration: 60.0
    rate: 50.0
    phases: {approach: 0.2, retreat: 0.2}
    pass_start: [0.0, -1.0, 0.0]
    inspect_start: [0.0, -0.1, 0.0]
    inspect_end: [0.06, -0.09, -0.13]      # the base sinks 13 cm and closes 6 cm on station
    pass_end: [0.0, 1.0, 0.0]
    hold_station: true
    ee_offset: [1.18, 0.0, -0.275]         # the camera station: 0.495 m from the shoulder, 34 deg below the arm face's normal
    target: [0.915, -0.25, -0.305]         # seen from the station 140 deg from the arm's line: the camera looks back
    camera_half_fov_deg: 10.0
    initial_arm: [0.0, -0.03, 0.0, 1.68, 0.0, 0.025, 0.0]   # stowed: elbow folded, shoulder and wrist pitch near zero
  controller:
    com: {gain: 0.5, weight: 1.0}
    base:
      attitude: {gain: 0.08, weight: 0.4}
      gamma_regularization: {floor: 0.05, damping: 1.0e-4}
    ee:
      position: {gain: 1.5, weight: 0.07}
      pointing: {gain: 0.5, weight: 0.5}
    j_oplus: {soft_floor: 0.002, hard_floor: 0.0002, damping: 0.0002}
  plant:
    rate_limits: {base_linear: 0.2, base_angular: 0.1, joint: 1.0}
    disturbance: {linear_std: 0.001, angular_std: 0.0002, tau: 2.0}
    noise: {position_std: 0.0005, attitude_std: 0.0001, joint_std: 0.0001}
variants:
  incumbent: {}
  low_onset:
    controller.base.gamma_regularization.floor: 0.020
  floor_0p035:
    controller.base.gamma_regularization.floor: 0.035
  floor_0p030:
    controller.base.gamma_regularization.floor: 0.030
  floor_0p010:
    controller.base.gamma_regularization.floor: 0.010
  floor_0p070:
    controller.base.gamma_regularization.floor: 0.070
  low_onset_damping_1em3:
    controller.base.gamma_regularization.floor: 0.020
    controller.base.gamma_regularization.damping: 1.0e-3
  incumbent_off:
    mission.targeting: false
  low_onset_off:
    mission.targeting: false
    controller.base.gamma_regularization.floor: 0.020
