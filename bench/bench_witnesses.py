"""Batched witnesses benchmark: samples/s per core, and the accuracy of SVD vs Gram eigenvalues.

    .venv/bin/python bench/bench_witnesses.py [--n 50000] [--repeats 5] [--scale] [--robot breve|panda|both]

Pinned to one thread (OMP/OPENBLAS/MKL = 1, set before numpy loads) so the figures are per core.
Panda (the fixed-base 7-DOF arm of analysis_YAMLs/robots/panda.urdf, EE panda_hand_tcp, the 7
arm joints by name, fingers locked), on N random configurations (seeded):
  pin per sample  Pinocchio's own per-sample calls (computeJointJacobians, getFrameJacobian,
                  centerOfMass) + np.linalg.svd per sample: the baseline (ratio 1.0), on N/10
  pin loop        batch_witnesses(method="pinocchio"): the loop into stacks + batched SVD
  numpy maps      the vectorized tree kinematics alone
  whole, numpy    batch_witnesses (default): vectorized kinematics + batched SVD
and the largest deviation of the default path from Pinocchio per sample.
Breve (the free flyer), on N random configurations of the breve model (seeded):
  naive       the API path per sample: maps() + witnesses() (two SVDs each), on N/10 samples
  pin loop    the Pinocchio per-sample loop filling (N,12,13) stacks (batch_witnesses' reference)
  numpy maps  the vectorized chain kinematics (analysis.robot.chain) over the batch
  svd         the batched np.linalg.svd(compute_uv=False) of the (N,6,7) and (N,12,13) stacks alone
  gram eigh   the alternative: eigvalsh of the Gram matrices (N,6,6) and (N,12,12)
  whole       batch_witnesses(method="numpy") and batch_witnesses(method="pinocchio")
with --scale, the whole path at N = 20k / 50k / 100k and three chunk sizes;
then the relative error of sqrt(eigvalsh(A A^T)) against the SVD at s_min ~ 1e-2 .. 1e-8 (the
elbow swept toward the reach singularity, wrist bent). Prints medians, ratios against the naive baseline measured in
the same run, and a markdown block for BENCHMARKS.md.
"""
from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import sys  # noqa: E402
from collections.abc import Callable  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from benchutil import median_time  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import pinocchio as pin  # noqa: E402

from analysis.demo.robot import breve  # noqa: E402
from analysis.robot import RobotModel, batch_witnesses, chain_maps, maps, witnesses  # noqa: E402
from analysis.robot.kinematics import BATCH_METHODS, batch_configurations  # noqa: E402

PANDA_URDF = Path(__file__).resolve().parent.parent / "analysis_YAMLs" / "robots" / "panda.urdf"
PANDA_ARM = tuple(f"panda_joint{i}" for i in range(1, 8))


def panda_per_sample(robot: RobotModel, Q: np.ndarray) -> dict[str, np.ndarray]:
    """The baseline: Pinocchio's own calls and one SVD per sample (what a user would write)."""
    model, data = robot.model, robot.data
    fid = robot.ee_frame_id
    out = {k: np.empty((len(Q), 3) if k in ("p_c", "ee_position") else len(Q)) for k in
           ("p_c", "s_min_J", "cond_J", "manipulability", "ee_position")}
    for i, q in enumerate(Q):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
        s = np.linalg.svd(J, compute_uv=False)
        out["s_min_J"][i], out["cond_J"][i], out["manipulability"][i] = s[-1], s[0] / s[-1], np.prod(s)
        out["p_c"][i] = pin.centerOfMass(model, data, q, False)
        out["ee_position"][i] = data.oMf[fid].translation
    return out


def panda_speeds(robot: RobotModel, Q: np.ndarray, repeats: int) -> tuple[dict[str, float], float]:
    """Samples per second of each stage (median of ``repeats``), and the largest deviation of
    batch_witnesses from the per-sample baseline over all its outputs."""
    n = Q.shape[0]
    n_naive = max(n // 10, 1)
    runs: dict[str, tuple[Callable[[], object], int]] = {
        "pin per sample (baseline)": (lambda: panda_per_sample(robot, Q[:n_naive]), n_naive),
        "pin loop + batched SVD": (lambda: batch_witnesses(robot, Q, method="pinocchio"), n),
        "numpy maps": (lambda: chain_maps(robot.chain, Q), n),
        "whole, numpy (default)": (lambda: batch_witnesses(robot, Q), n),
    }
    rates = {name: count / median_time(fn, repeats) for name, (fn, count) in runs.items()}
    ref, got = panda_per_sample(robot, Q[:n_naive]), batch_witnesses(robot, Q[:n_naive])
    dev = max(float(np.max(np.abs(got[k] - ref[k]))) for k in ("p_c", "s_min_J", "manipulability", "ee_position"))
    return rates, dev




def speeds(robot: RobotModel, Q: np.ndarray, repeats: int) -> dict[str, float]:
    """Samples per second of each stage (median of ``repeats``)."""
    n = Q.shape[0]
    Qc, _ = batch_configurations(Q, robot.nq)
    n_naive = max(n // 10, 1)
    stacks = chain_maps(robot.chain, Qc)
    J, G = np.ascontiguousarray(stacks["Gamma"][:, 6:12, 6:]), stacks["Gamma"]
    runs: dict[str, tuple[Callable[[], object], int]] = {
        "naive maps+witnesses": (lambda: [witnesses(maps(robot, q)) for q in Q[:n_naive]], n_naive),
        "pin loop (maps only)": (lambda: BATCH_METHODS["pinocchio"](robot, Qc), n),
        "numpy maps": (lambda: chain_maps(robot.chain, Qc), n),
        "svd J (6x7)": (lambda: np.linalg.svd(J, compute_uv=False), n),
        "svd Gamma (12x13)": (lambda: np.linalg.svd(G, compute_uv=False), n),
        "svd both": (lambda: (np.linalg.svd(J, compute_uv=False), np.linalg.svd(G, compute_uv=False)), n),
        "gram eigh both": (
            lambda: (np.linalg.eigvalsh(J @ J.transpose(0, 2, 1)), np.linalg.eigvalsh(G @ G.transpose(0, 2, 1))),
            n,
        ),
        "whole, pinocchio": (lambda: batch_witnesses(robot, Q, method="pinocchio"), n),
        "whole, numpy": (lambda: batch_witnesses(robot, Q, method="numpy"), n),
    }
    return {name: count / median_time(fn, repeats) for name, (fn, count) in runs.items()}


def gram_accuracy(robot: RobotModel) -> list[tuple[float, float, float, float, float]]:
    """(elbow angle, s_min_J, rel err of Gram s_min_J, s_min_G, rel err of Gram s_min_G)."""
    rows = []
    for e in (1e-1, 1e-3, 1.26e-5, 1e-6, 1e-7):  # s_min ~ 0.079 * elbow on this pose
        q = robot.neutral()
        q[7:] = [0.3, -0.5, 0.2, e, 0.1, 0.6, 0.4]
        m = chain_maps(robot.chain, q[None, :])
        J, G = m["Gamma"][:, 6:12, 6:], m["Gamma"]
        out = [e]
        for A in (J, G):
            s = np.linalg.svd(A, compute_uv=False)[0, -1]
            lam = np.linalg.eigvalsh(A @ A.transpose(0, 2, 1))[0, 0]
            s_gram = np.sqrt(max(lam, 0.0))
            out += [s, abs(s_gram - s) / s]
        rows.append(tuple(out))
    return rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=50_000, help="configurations (default 50000)")
    ap.add_argument("--repeats", type=int, default=5, help="repeats per measure (median)")
    ap.add_argument("--scale", action="store_true", help="also the whole path at N = 20k, 50k, 100k and chunk sizes")
    ap.add_argument("--robot", choices=("breve", "panda", "both"), default="both")
    args = ap.parse_args()
    print(f"N = {args.n}, repeats = {args.repeats}, one thread, {os.cpu_count()} cores on the machine, "
          f"load average {os.getloadavg()[0]:.2f} at the start\n")
    if args.robot in ("panda", "both"):
        panda = RobotModel(PANDA_URDF, "fixed", "panda_hand_tcp", joints=PANDA_ARM)
        rng = np.random.default_rng(2026)
        Qp = np.array([panda.random_configuration(rng) for _ in range(args.n)])
        rates, dev = panda_speeds(panda, Qp, args.repeats)
        base = rates["pin per sample (baseline)"]
        print("Panda (fixed root, 7 joints, 6x7 EE Jacobian)\n")
        print("| stage | samples/s (median) | x baseline |")
        print("|---|---:|---:|")
        for name, value in rates.items():
            print(f"| {name} | {value:,.0f} | {value / base:.1f} |")
        print(f"\nlargest deviation from Pinocchio per sample (p_c, s_min_J, manipulability, EE position): {dev:.1e}")
        if args.scale:
            print("\n| N | chunk | Panda whole, numpy (samples/s) |")
            print("|---:|---:|---:|")
            for n in (20_000, 50_000, 100_000):
                Qn = np.array([panda.random_configuration(rng) for _ in range(n)])
                for chunk in (1024, 4096, 16384):
                    rate = n / median_time(lambda: batch_witnesses(panda, Qn, chunk=chunk), args.repeats)  # noqa: B023
                    print(f"| {n:,} | {chunk} | {rate:,.0f} |")
        print(f"\nload average {os.getloadavg()[0]:.2f} after the Panda\n")
    if args.robot == "panda":
        return 0
    robot = breve()
    rng = np.random.default_rng(2026)
    Q = np.array([robot.random_configuration(rng) for _ in range(args.n)])
    sp = speeds(robot, Q, args.repeats)
    base = sp["naive maps+witnesses"]
    print("Breve (free flyer, 7-DOF arm: 6x7 arm block of J_oplus and 12x13 Gamma)\n")
    print("| stage | samples/s (median) | x naive |")
    print("|---|---:|---:|")
    for name, value in sp.items():
        print(f"| {name} | {value:,.0f} | {value / base:.1f} |")
    if args.scale:
        print("\n| N | chunk | whole, numpy (samples/s) |")
        print("|---:|---:|---:|")
        for n in (20_000, 50_000, 100_000):
            Qn = np.array([robot.random_configuration(rng) for _ in range(n)])
            for chunk in (1024, 4096, 16384):
                rate = n / median_time(lambda: batch_witnesses(robot, Qn, chunk=chunk), args.repeats)  # noqa: B023
                print(f"| {n:,} | {chunk} | {rate:,.0f} |")
    print("\n| elbow (rad) | s_min_J (SVD) | Gram rel. err | s_min_G (SVD) | Gram rel. err |")
    print("|---:|---:|---:|---:|---:|")
    for e, sj, ej, sg, eg in gram_accuracy(robot):
        print(f"| {e:.0e} | {sj:.3e} | {ej:.1e} | {sg:.3e} | {eg:.1e} |")
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
