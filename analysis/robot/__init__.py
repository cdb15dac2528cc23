"""Robot models and kinematics: any URDF under Pinocchio, p_c, EE Jacobian witnesses, J_oplus, Gamma.

- :mod:`analysis.robot.model`: :class:`RobotConfig` (URDF, root ``fixed`` / ``free_flyer``, EE
  frame, joints) and :class:`RobotModel`; a robot is its config (the demo's space robot is
  ``analysis.demo.robot.BREVE``).
- :mod:`analysis.robot.configuration`: q from logged signals (joints by name, base pose).
- :mod:`analysis.robot.kinematics`: per-sample maps and witnesses, the two damped
  least-squares sites of the controller.
- :mod:`analysis.robot.batch` and :mod:`analysis.robot.chain`: the same over N samples at once.

See docs/robots.md for the API and its conventions.
"""
from __future__ import annotations

import functools

from analysis.robot.chain import ChainError, ChainSpec, chain_maps, quaternion_matrices, rotation_quaternions
from analysis.robot.kinematics import (
    BASE_TRANSLATION_BOUND,
    BATCH_CHUNK,
    BATCH_KEYS,
    BATCH_METHODS,
    FIXED_KEYS,
    ROOTS,
    TASK_ROWS,
    TIER_EXACT,
    TIER_HOLD,
    TIER_TIKHONOV,
    DampedInverse,
    EeMaps,
    JointInfo,
    Maps,
    RobotConfig,
    RobotError,
    RobotModel,
    Root,
    assemble_configuration,
    batch_configurations,
    batch_svd_witnesses,
    batch_witnesses,
    damped_inverse,
    ee_maps,
    gamma_from,
    jacobian_witnesses,
    joint_table,
    maps,
    reconstruct_velocity,
    s_min_and_cond,
    task_jacobian,
    tikhonov_pinv,
    witness_keys,
    witnesses,
)


@functools.cache
def shared_model(config: RobotConfig) -> RobotModel:
    """The model of ``config``, loaded once per process
    (its Pinocchio data buffer is reused, so share it between sequential callers, not threads).

    Raises:
        RobotError: see :class:`RobotModel`.
    """
    return RobotModel.from_config(config)


__all__ = [
    "shared_model",
    "BASE_TRANSLATION_BOUND",
    "BATCH_CHUNK",
    "BATCH_KEYS",
    "BATCH_METHODS",
    "ChainError",
    "ChainSpec",
    "FIXED_KEYS",
    "ROOTS",
    "TASK_ROWS",
    "TIER_EXACT",
    "TIER_HOLD",
    "TIER_TIKHONOV",
    "DampedInverse",
    "EeMaps",
    "JointInfo",
    "Maps",
    "RobotConfig",
    "RobotError",
    "RobotModel",
    "Root",
    "assemble_configuration",
    "batch_configurations",
    "batch_svd_witnesses",
    "batch_witnesses",
    "chain_maps",
    "damped_inverse",
    "ee_maps",
    "gamma_from",
    "jacobian_witnesses",
    "joint_table",
    "maps",
    "quaternion_matrices",
    "reconstruct_velocity",
    "rotation_quaternions",
    "s_min_and_cond",
    "task_jacobian",
    "tikhonov_pinv",
    "witness_keys",
    "witnesses",
]
