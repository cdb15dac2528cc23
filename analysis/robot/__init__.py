"""Robot model and kinematics: the breve URDF under Pinocchio, p_c, J_oplus, Gamma, witnesses.

See :mod:`analysis.robot.kinematics` for the conventions (q 14 with an x y z w quaternion, v 13
with base velocities in the base frame) and the two damped least-squares sites.
"""
from __future__ import annotations

import functools

from analysis.robot.chain import ChainError, ChainSpec, chain_maps
from analysis.robot.kinematics import (
    BATCH_CHUNK,
    BATCH_KEYS,
    BATCH_METHODS,
    CAMERA_FRAME,
    DEFAULT_URDF,
    SHOULDER_FRAME,
    TIER_EXACT,
    TIER_HOLD,
    TIER_TIKHONOV,
    DampedInverse,
    Maps,
    RobotError,
    RobotModel,
    batch_configurations,
    batch_svd_witnesses,
    batch_witnesses,
    damped_inverse,
    gamma_from,
    maps,
    reconstruct_velocity,
    s_min_and_cond,
    tikhonov_pinv,
    witnesses,
)



@functools.cache
def shared_model() -> RobotModel:
    """The default model, loaded once per process (its Pinocchio data buffer is reused, so
    share it between sequential callers, not threads)."""
    return RobotModel()


__all__ = [
    "shared_model",
    "BATCH_CHUNK",
    "BATCH_KEYS",
    "BATCH_METHODS",
    "ChainError",
    "ChainSpec",
    "chain_maps",
    "CAMERA_FRAME",
    "DEFAULT_URDF",
    "SHOULDER_FRAME",
    "TIER_EXACT",
    "TIER_HOLD",
    "TIER_TIKHONOV",
    "DampedInverse",
    "Maps",
    "RobotError",
    "RobotModel",
    "batch_configurations",
    "batch_svd_witnesses",
    "batch_witnesses",
    "damped_inverse",
    "gamma_from",
    "maps",
    "reconstruct_velocity",
    "s_min_and_cond",
    "tikhonov_pinv",
    "witnesses",
]
