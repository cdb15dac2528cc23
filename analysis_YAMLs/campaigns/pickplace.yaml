# The second example: a fixed-base 7-DOF arm (Franka Emika Panda kinematics) picking an object
# off the table and placing it on a shelf, under a damped-least-squares resolved-rate controller.
# Variant names are stable identifiers used by templates and claims. See docs/robots.md.
simulator: pickplace
campaign: pickplace
mission_id: panda_pick_place_v1
description: >
  Pick an object from the table, place it on the far shelf (at the edge of the arm's reach with
  the gripper pointing down) or on the near one. Incumbent: DLS damping onset s_min 0.04, no
  nullspace task; candidates: a low onset (0.005), nullspace joint-limit avoidance.
robot:
  urdf: ../robots/panda.urdf
  root: fixed
  ee_frame: panda_hand_tcp
  joints: [panda_joint1, panda_joint2, panda_joint3, panda_joint4, panda_joint5, panda_joint6, panda_joint7]
  gripper: [panda_finger_joint1, panda_finger_joint2]
regime_keys: [shelf]
seeds: 3   # the fewest runs per side a claim can be accepted on (evidence.min_runs' default)
base:
  task:
    shelf: far
    rate: 500.0
    epoch_unix_s: 1767225600.0        # 2026-01-01T00:00:00Z: log times are UNIX nanoseconds
    initial_arm: [0.0, -0.7853981633974483, 0.0, -2.356194490192345, 0.0, 1.5707963267948966, 0.7853981633974483]
    pick: [0.50, -0.25, 0.08]
    pick_yaw: 0.5
    place_far: [0.7848, 0.1962, 0.14]
    place_near: [0.45, 0.35, 0.10]
    place_yaw: -1.5
    approach_far: [-0.097, -0.024, 0.0]   # slide in from the front of the far shelf (0.1 m)
    approach_near: [0.0, 0.0, 0.12]        # lower from above onto the near table
    approach_height: 0.12
    lift_height: 0.15
    object_width: 0.05
    target_rate: 100.0
    segments: {to_pregrasp: 2.5, descend: 1.0, close: 0.6, lift: 0.8, transport: 2.6, lower: 0.8, release: 0.5, settle: 0.7}
  controller:
    gain_position: 4.0
    gain_orientation: 3.0
    max_linear_speed: 0.5
    max_angular_speed: 2.0
    dls: {lambda_max: 0.15, onset: 0.06}
    nullspace: {joint_limit_gain: 0.0}
  plant:
    velocity_lag_s: 0.01
    disturbance: {std: 0.002, tau: 0.5}
    noise: {position_std: 2.0e-5, velocity_std: 1.0e-3}
    gripper: {speed: 0.05, appears_s: 3.0}
  log:
    ee_pose_rate: 100.0
    controller_rate: 100.0
    phase_rate: 10.0
    delay: {joint_states_s: 0.0004, ee_pose_s: 0.0012, jitter_s: 0.0002}
variants:
  incumbent: {}
  low_onset:
    controller.dls.onset: 0.005
  jl_avoid:
    controller.nullspace.joint_limit_gain: 2.0
  incumbent_near:
    task.shelf: near
  low_onset_near:
    task.shelf: near
    controller.dls.onset: 0.005
  jl_avoid_near:
    task.shelf: near
    controller.nullspace.joint_limit_gain: 2.0
