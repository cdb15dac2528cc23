"""Witnesses and COM for N logged configurations of any model, batched.

The maps of each chunk of rows go into stacks (the vectorized tree kinematics of
:mod:`analysis.robot.chain` by default, or a per-sample Pinocchio loop, the reference), then
one batched SVD per stack gives s_min, cond and the manipulability.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Literal

import numpy as np
import pinocchio as pin

from analysis.robot.chain import chain_maps, rotation_quaternions
from analysis.robot.configuration import batch_configurations
from analysis.robot.model import RobotError, RobotModel, reach_origin_position

#: Keys of :func:`batch_witnesses`' result for a free-flyer model (breve's, first seven as before).
BATCH_KEYS = ("p_c", "s_min_J", "cond_J", "s_min_G", "cond_G", "reach", "ee_position", "manipulability", "ee_quaternion")
#: Keys for a fixed-root model (no Gamma, so no s_min_G / cond_G).
FIXED_KEYS = tuple(k for k in BATCH_KEYS if k not in ("s_min_G", "cond_G"))
#: Rows of the EE twist the s_min_J matrix keeps: the whole twist, or its linear part.
TASK_ROWS: dict[str, slice] = {"full": slice(0, 6), "position": slice(0, 3)}
_VECTORS = {"p_c": 3, "ee_position": 3, "ee_quaternion": 4}


def witness_keys(robot: RobotModel) -> tuple[str, ...]:
    """The keys :func:`batch_witnesses` returns for ``robot``."""
    return BATCH_KEYS if robot.is_free_flyer else FIXED_KEYS


def batch_svd_witnesses(J_arm: np.ndarray, Gamma: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """Witnesses of stacks of undamped maps by batched SVD (``compute_uv=False``).

    Args:
        J_arm: (N, m, n) task Jacobians (breve: the 6x7 arm block of J_oplus).
        Gamma: (N, 12, nv) coordinated-velocity maps of a free flyer, or None.

    Returns:
        ``s_min_J``, ``cond_J``, ``manipulability`` (the product of the singular values), and
        with ``Gamma`` ``s_min_G``, ``cond_G``, as (N,) arrays (cond inf at s_min 0). Rows with a
        non-finite entry are NaN.
    """
    out: dict[str, np.ndarray] = {}
    stacks = [("J", J_arm)] if Gamma is None else [("J", J_arm), ("G", Gamma)]
    for name, A in stacks:
        s_min = np.full(A.shape[0], np.nan)
        cond = np.full(A.shape[0], np.nan)
        ok = np.all(np.isfinite(A), axis=(1, 2))
        if ok.any():
            s = np.linalg.svd(A[ok], compute_uv=False)
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = s[:, 0] / s[:, -1]
            s_min[ok] = s[:, -1]
            cond[ok] = np.where(s[:, -1] > 0.0, ratio, np.inf)
            if name == "J":
                manip = np.full(A.shape[0], np.nan)
                manip[ok] = np.prod(s, axis=1)
                out["manipulability"] = manip
        elif name == "J":
            out["manipulability"] = np.full(A.shape[0], np.nan)
        out[f"s_min_{name}"], out[f"cond_{name}"] = s_min, cond
    return out


def _batch_maps_pinocchio(robot: RobotModel, Q: np.ndarray) -> dict[str, np.ndarray]:
    """The reference: a per-sample Pinocchio loop (one forward pass per row) into preallocated stacks."""
    model, data = robot.model, robot.data
    n, nv = Q.shape[0], robot.nv
    p_c = np.full((n, 3), np.nan)
    J_com = np.full((n, 3, nv), np.nan)
    J_ee = np.full((n, 6, nv), np.nan)
    ee = np.full((n, 3), np.nan)
    R_e = np.full((n, 3, 3), np.nan)
    origin = np.full((n, 3), np.nan)
    fid, lwa = robot.ee_frame_id, pin.LOCAL_WORLD_ALIGNED
    Gamma = None
    if robot.is_free_flyer:
        Gamma = np.full((n, 12, nv), np.nan)
        Gamma[:, 3:6, :] = 0.0
        Gamma[:, [3, 4, 5], [3, 4, 5]] = 1.0
    for k in np.flatnonzero(np.all(np.isfinite(Q), axis=1)):
        J_com[k] = pin.jacobianCenterOfMass(model, data, Q[k])
        pin.updateFramePlacements(model, data)
        J_ee[k] = pin.getFrameJacobian(model, data, fid, lwa)
        if Gamma is not None:
            G = Gamma[k]
            G[0:3] = J_com[k]
            G[6:12] = J_ee[k]
            G[6:9] -= J_com[k]
        p_c[k] = data.com[0]
        ee[k] = data.oMf[fid].translation
        R_e[k] = data.oMf[fid].rotation
        origin[k] = reach_origin_position(robot, data)
    out = {"p_c": p_c, "J_com": J_com, "J_ee": J_ee, "ee_position": ee, "ee_rotation": R_e, "reach_origin": origin}
    if Gamma is not None:
        out["Gamma"] = Gamma
    return out


def _batch_maps_numpy(robot: RobotModel, Q: np.ndarray) -> dict[str, np.ndarray]:
    """The vectorized tree kinematics (:mod:`analysis.robot.chain`)."""
    return chain_maps(robot.chain, Q)


#: How batch_witnesses computes the maps: "numpy" (vectorized) or "pinocchio" (the reference);
#: "auto" (the default) is "numpy" when the model's joints allow it, else "pinocchio".
BATCH_METHODS: dict[str, Callable[[RobotModel, np.ndarray], dict[str, np.ndarray]]] = {
    "numpy": _batch_maps_numpy,
    "pinocchio": _batch_maps_pinocchio,
}
#: Rows per chunk: bounds the (chunk, 12, 13) stacks to a few MB so they stay in cache.
BATCH_CHUNK = 4096


def batch_witnesses(
    robot: RobotModel,
    Q: np.ndarray,
    method: str = "auto",
    chunk: int = BATCH_CHUNK,
    rows: Literal["full", "position"] = "full",
) -> dict[str, np.ndarray]:
    """Witnesses and COM for N logged configurations.

    The maps of each chunk of rows go into stacks, then one batched SVD per stack
    (``np.linalg.svd(..., compute_uv=False)``) on the task Jacobian and, for a free flyer, on
    Gamma. Not ``eigvalsh`` of the Gram matrices, although it is ~1.6x faster: squaring the
    condition number costs a relative error ~eps * (s_max / s)^2, measured
    (bench/bench_witnesses.py) at ~3e-5 for s_min_J ~ 1e-6, ~5e-3 at 1e-7 and 25% at 1e-8, which
    is where the reach-singularity verdicts are made.

    The task Jacobian (what s_min_J, cond_J and manipulability are of) is the EE Jacobian for
    a fixed root (6 x n, or 3 x n with ``rows="position"``), and for a free flyer the arm
    columns of the undamped J_oplus (breve: 6x7), exactly as :func:`analysis.robot.witnesses`.
    Rows of ``Q`` that are non-finite or have a zero unit block give NaN in every output; unit
    blocks (quaternion, cos/sin pairs) are normalized first.

    Args:
        robot: the model.
        Q: (N, nq) configurations (:func:`analysis.robot.assemble_configuration` builds them
            from logged signals).
        method: ``"auto"`` or a key of :data:`BATCH_METHODS`.
        chunk: rows per chunk (memory bound; does not change the results).
        rows: ``"full"`` (the EE twist) or ``"position"`` (its linear part) for s_min_J.

    Returns:
        :func:`witness_keys` ``(robot)`` -> arrays: ``p_c`` (N,3), ``s_min_J``, ``cond_J``,
        ``manipulability``, ``reach`` (N,) (EE distance from the reach origin),
        ``ee_position`` (N,3), ``ee_quaternion`` (N,4, x y z w, w >= 0), and for a free
        flyer ``s_min_G``, ``cond_G`` (N,).

    Raises:
        RobotError: ``Q`` is not (N, nq); ``method`` or ``rows`` is unknown; ``method="numpy"``
            on a model with a joint the vectorized kinematics lacks.
    """
    if method != "auto" and method not in BATCH_METHODS:
        raise RobotError(f"batch_witnesses: unknown method {method!r}; known: {['auto', *sorted(BATCH_METHODS)]}")
    if rows not in TASK_ROWS:
        raise RobotError(f"batch_witnesses: rows must be one of {sorted(TASK_ROWS)}, got {rows!r}")
    if method == "auto":
        method = "numpy" if robot.chain_supported else "pinocchio"
    Qc, _ = batch_configurations(Q, robot.nq, robot.unit_blocks)
    n = Qc.shape[0]
    keys = witness_keys(robot)
    out = {k: np.full((n, _VECTORS[k]) if k in _VECTORS else (n,), np.nan) for k in keys}
    sel = TASK_ROWS[rows]
    # rows x (joints x 16 + 12 x nv) floats per chunk: fewer rows for a model of many joints, so a
    # model at the DoF bound (analysis.robot.urdf.MAX_URDF_DOF) holds what the demo robot does
    step = max(min(int(chunk), int(chunk) * 16 // max(robot.nv, 1)), 1)
    for lo in range(0, n, step):
        hi = min(lo + step, n)
        m = BATCH_METHODS[method](robot, Qc[lo:hi])
        if robot.is_free_flyer:
            G = m["Gamma"]
            w = batch_svd_witnesses(G[:, 6:12, robot.root_nv :][:, sel], G)
        else:
            w = batch_svd_witnesses(m["J_ee"][:, sel, :])
        for key, value in w.items():
            out[key][lo:hi] = value
        out["p_c"][lo:hi] = m["p_c"]
        out["ee_position"][lo:hi] = m["ee_position"]
        out["reach"][lo:hi] = np.linalg.norm(m["ee_position"] - m["reach_origin"], axis=1)
        R = m["ee_rotation"]
        good = np.all(np.isfinite(R), axis=(1, 2))
        if good.any():
            quat = out["ee_quaternion"][lo:hi]
            quat[good] = rotation_quaternions(R[good])
    return out
