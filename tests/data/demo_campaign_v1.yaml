# The demo campaign as it was before issue 22 (mission breve_inspection_pass_v1, one seed), kept
# for tests/checkin/test_contract_equivalence.py: its pre-contract metrics were written on these runs.
# The demo campaign: one inspection pass, nine controller variants (dotted-key overrides of
# `base`). Variant names are stable identifiers used by templates and claims.
campaign: demo
mission_id: breve_inspection_pass_v1
description: >
  Straight pass past a fixed target with the camera held ahead of the base; with targeting on,
  the camera must point at the target and near closest approach the arm is asked for poses at
  or beyond its reach. Incumbent Gamma onset floor 0.05 against the low-onset 0.020 and a sweep.
seeds: 1
base:
  mission:
    targeting: true
    duration: 60.0
    rate: 50.0
    phases: {approach: 0.2, retreat: 0.2}
    pass_start: [0.0, -1.0, 0.0]
    inspect_start: [0.0, -0.1, 0.0]
    inspect_end: [-0.2, 0.1, 0.0]
    pass_end: [0.0, 1.0, 0.0]
    hold_station: true
    ee_offset: [1.05, 0.0, 0.0]
    target: [1.1, 0.0, -0.5]
    camera_half_fov_deg: 10.0
    initial_arm: [0.0, -0.6, 0.0, 1.4, 0.0, -0.8, 0.0]
  controller:
    com: {gain: 0.5, weight: 1.0}
    base:
      attitude: {gain: 0.5, weight: 0.1}
      gamma_regularization: {floor: 0.05, damping: 1.0e-4}
    ee:
      position: {gain: 1.0, weight: 0.2}
      pointing: {gain: 1.0, weight: 0.2}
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
