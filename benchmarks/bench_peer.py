r"""A closed-form numpy peer of the sweep for 3ups_pu, and the sweep's speed against it.

Run: ``python benchmarks/bench_peer.py [--poses 1000000] [--rounds 5]``.

The peer is plain numpy, written from the formulas of Zhang & Wei (2014) for
the 3-UPS/PU, not from the package's kernels; of the package it uses only
``up.load("3ups_pu").geometry`` (attachment points B_i, r'_i and the limits)
and the default actuator constants. Passive coordinates q = (z, a, b): the PU
leg gives P = (0, 0, z) and Q = R_x(a) R_y(b). With r_i = Q r'_i,
d_i = P + r_i - B_i, u_i = d_i / |d_i| and the platform twist Jacobian

.. math:: J_s = [e_z, 0, 0;\ 0, e_x, R_x(a) e_y],

row i of the 3 × 3 Jacobian is :math:`J_i = [u_{i,z},\ (r_i \times u_i)_x,\
(r_i \times u_i) \cdot R_x(a) e_y]`. With one k and one c for all legs, and
:math:`A = (J^T J)^{-1}` (adjugate over determinant):

* TSM: :math:`C = (J^T k J)^{-1} = A / k`, diagonal :math:`A_{jj} / k`;
* DSM: :math:`C' = C \sum \sigma_i^2 = C \|J\|_F^2`;
* KCM: :math:`C_c = J_s (J^T c^{-1} J)^{-1} J_s^T = c J_s A J_s^T`, diagonal
  :math:`c\,(0, 0, A_{00}, A_{11}, \cos^2 a A_{22}, \sin^2 a A_{22})`.

The script checks that the peer equals ``up.sweep`` to 1e-10 (relative to each
array's largest entry) on a sample of poses, then times the peer, the default
sweep (every core) and ``workers=1`` alternately, round after round, in this
one process, and prints the best rate of each and the ratios. Then the flop and
byte counts per pose (counted by hand, see :func:`budget_per_pose`) and the
fraction of a rough compute and memory limit that the sweep reaches.
Figures are printed, not asserted: the machine may be shared and noisy.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import numpy as np

import upspu_pin as up
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K

#: The pose box of the benchmarks (the 10⁷-pose grid of issue 12).
BOX = ((0.2, 1.2), (-0.3, 0.3), (-0.3, 0.3))


def peer(q: np.ndarray, base: np.ndarray, socket: np.ndarray, k: float, c: float
         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """TSM, DSM (passive coordinates, (N, 3)) and KCM (Cartesian, (N, 6)) compliance diagonals.

    Args:
        q: (N, 3) passive coordinates (z [m], a [rad], b [rad]).
        base: (3, 3) U centres B_i, world frame, one row per leg [m].
        socket: (3, 3) S centres r'_i, platform frame [m].
        k: Actuator stiffness [N/m] (all legs).
        c: Actuator compliance [m/N] (all legs).
    """
    z, a, b = q[:, 0], q[:, 1], q[:, 2]
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    # Q = Rx(a) Ry(b), entries by hand.
    q00, q01, q02 = cb, 0.0, sb
    q10, q11, q12 = sa * sb, ca, -sa * cb
    q20, q21, q22 = -ca * sb, sa, ca * cb
    rows = []
    for i in range(3):
        px, py, pz = socket[i]
        rx = q00 * px + q01 * py + q02 * pz
        ry = q10 * px + q11 * py + q12 * pz
        rz = q20 * px + q21 * py + q22 * pz
        dx, dy, dz = rx - base[i, 0], ry - base[i, 1], z + rz - base[i, 2]
        inv = 1.0 / np.sqrt(dx * dx + dy * dy + dz * dz)
        ux, uy, uz = dx * inv, dy * inv, dz * inv
        # (r x u)_x and (r x u) . Rx(a) e_y, with Rx(a) e_y = (0, ca, sa).
        mx = ry * uz - rz * uy
        my = rz * ux - rx * uz
        mz = rx * uy - ry * ux
        rows.append((uz, mx, ca * my + sa * mz))
    (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = rows
    # N = J^T J (symmetric), A = adj(N) / det(N); only the diagonal of A is needed.
    n00 = j00 * j00 + j10 * j10 + j20 * j20
    n11 = j01 * j01 + j11 * j11 + j21 * j21
    n22 = j02 * j02 + j12 * j12 + j22 * j22
    n01 = j00 * j01 + j10 * j11 + j20 * j21
    n02 = j00 * j02 + j10 * j12 + j20 * j22
    n12 = j01 * j02 + j11 * j12 + j21 * j22
    c00 = n11 * n22 - n12 * n12
    c11 = n00 * n22 - n02 * n02
    c22 = n00 * n11 - n01 * n01
    det = n00 * c00 + n01 * (n12 * n02 - n01 * n22) + n02 * (n01 * n12 - n11 * n02)
    diag = np.stack((c00, c11, c22), axis=1) / det[:, None]
    frob = n00 + n11 + n22  # |J|_F^2 = trace(J^T J) = sum sigma_i^2
    tsm = diag / k
    dsm = tsm * frob[:, None]
    zero = np.zeros_like(z)
    kcm = c * np.stack((zero, zero, diag[:, 0], diag[:, 1], ca * ca * diag[:, 2],
                        sa * sa * diag[:, 2]), axis=1)
    return tsm, dsm, kcm


def poses(count: int, seed: int) -> np.ndarray:
    """``count`` uniform poses in :data:`BOX`."""
    rng = np.random.default_rng(seed)
    low, high = np.array(BOX).T
    return np.asarray(low + rng.uniform(size=(count, 3)) * (high - low))


def check(robot: up.Robot, q: np.ndarray, kernel: str) -> float:
    """The largest difference of peer and sweep (``kernel``) at the valid poses, relative per array.

    Raises:
        AssertionError: Above 1e-10, or no valid pose.
    """
    g = robot.geometry
    res = up.sweep(robot, q, kernel=kernel)
    tsm, dsm, kcm = peer(q, g.base_points, g.socket_points, DEFAULT_K, DEFAULT_C)
    valid = res.valid
    assert valid.sum() > 0.9 * len(q), int(valid.sum())
    worst = 0.0
    for name, ours, theirs in (("tsm", tsm, res.tsm_C_diag), ("dsm", dsm, res.dsm_C_diag),
                               ("kcm", kcm, res.kcm_C_diag)):
        ref = theirs[valid]
        err = float(np.abs(ours[valid] - ref).max() / np.abs(ref).max())
        assert err < 1e-10, (name, err)
        worst = max(worst, err)
    return worst


def budget_per_pose() -> dict[str, float]:
    """Flops and bytes per pose of the sweep of 3ups_pu (numba kernel), counted by hand.

    Flops (one mul/add/compare = 1, sqrt/div = 1, sin/cos = 20 each):

    * forward kinematics: 2 sin/cos pairs (80) + Q (6) + 3 legs x (Q r' 15, d 3,
      |d| 6, u 3, r x u 9, the J row 10) = 235;
    * |J|_F^2 and the Householder QR of the 3 x 3 J (2 reflections): about 80;
    * one-sided Jacobi on R^T (no V to accumulate), 3 pairs a sweep, each
      pair first tested over the block (its dot 5 and the tests 8), and the
      3 column norms (15) a sweep: the first sweep rotates by the exact rule
      with the series beside it for the lanes of small angle (dot 5, series
      about 10 with 1 div, exact about 17 with 2 sqrt and 1 div, selects 4,
      2 columns 18: 54 a pair), the second by the series only (every block
      of 3ups_pu, measured: dot 5, series 10, selects 3, columns 18: 36 a
      pair), the third rotates nothing (the check): 15 + 3 x 67, 15 + 3 x 49
      and 15 + 3 x 13, about 440;
    * models from A = V Sigma: weights (12), the TSM diagonal and trace and
      sum(sigma_i^2) (about 20; the DSM is the result's product, not the kernel's),
      KCM M = J_s A (6 x 3 x 3 x 2 = 108, most of it zeros the general kernel
      still does) + its diagonal (54), sigma min/max (5) = about 200;
    * the validity rule's screen (limits, strokes, the U cones, singular) and
      the condition number: about 40.

    Total about 1000 flops a pose. Bytes moved through memory: q read (24),
    outputs written (leg lengths 3, diagonals 3 + 6, traces 2, sigma_min,
    condition, sigma_sq_sum = 17 doubles, 136 B), 4 masks and the U-near flag
    (5), the invalid mask (1): about 166 B a pose (the leg vectors are written
    only at the poses near a U limit, which the sweep solves). The peer's
    minimal count (the issue's "physical limit") is about 200 flops and 120 B.
    """
    return {"flops": 1000.0, "bytes": 166.0, "peer_flops": 200.0, "peer_bytes": 120.0}


def best_rates(jobs: dict[str, Callable[[], object]], count: int, rounds: int) -> dict[str, float]:
    """Best poses/s of each job, run alternately (one of each per round)."""
    best = dict.fromkeys(jobs, float("inf"))
    for _ in range(rounds):
        for name, job in jobs.items():
            start = time.perf_counter()
            job()
            best[name] = min(best[name], time.perf_counter() - start)
    return {name: count / seconds for name, seconds in best.items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--poses", type=int, default=1_000_000)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--peak-gflops", type=float, default=83.2,
                        help="compute limit per core (default: 2.6 GHz x 2 AVX-512 FMA x 8 x 2)")
    parser.add_argument("--peak-gbs", type=float, default=10.0,
                        help="memory bandwidth per core [GB/s] (a rough figure)")
    args = parser.parse_args()
    robot = up.load("3ups_pu")
    g = robot.geometry
    for name in ("numpy", "numba"):
        worst = check(robot, poses(20_000, seed=3), name)
        print(f"peer == up.sweep(kernel={name!r}) at the valid poses of 20,000 random poses: "
              f"worst relative difference {worst:.1e} (< 1e-10)")
    q = poses(args.poses, seed=1)
    kernel = up.sweep(robot, q, max_poses=len(q)).kernel  # compile / warm up
    up.sweep(robot, q[:20_000], workers=1)
    jobs: dict[str, Callable[[], object]] = {
        "peer": lambda: peer(q, g.base_points, g.socket_points, DEFAULT_K, DEFAULT_C),
        "sweep": lambda: up.sweep(robot, q, max_poses=len(q)),
        "sweep1": lambda: up.sweep(robot, q, workers=1, max_poses=len(q)),
    }
    rates = best_rates(jobs, len(q), args.rounds)
    print(f"{os.cpu_count()} cores (shared, noisy); {len(q):,} poses, best of {args.rounds} "
          f"alternate rounds; sweep kernel (auto) at this size: {kernel}")
    for name, label in (("peer", "numpy peer (1 thread)"), ("sweep", "up.sweep default"),
                        ("sweep1", "up.sweep workers=1")):
        print(f"  {label:24s} {rates[name] / 1e6:7.2f} M poses/s")
    print(f"  ratio default/peer {rates['sweep'] / rates['peer']:.2f}, "
          f"workers=1/peer {rates['sweep1'] / rates['peer']:.2f}")
    cost = budget_per_pose()
    rate = rates["sweep1"]
    gflops, gbs = rate * cost["flops"] / 1e9, rate * cost["bytes"] / 1e9
    print(f"sweep per pose (counted by hand): ~{cost['flops']:.0f} flops, ~{cost['bytes']:.0f} B; "
          f"at workers=1: {gflops:.1f} GFLOP/s = {gflops / args.peak_gflops:.1%} of "
          f"{args.peak_gflops:.0f} GFLOP/s/core, {gbs:.2f} GB/s = {gbs / args.peak_gbs:.1%} "
          f"of {args.peak_gbs:.0f} GB/s/core")
    minimal = rate * cost["peer_flops"] / 1e9
    print(f"against the minimal ~{cost['peer_flops']:.0f} flops/pose: {minimal:.1f} GFLOP/s useful "
          f"= {minimal / args.peak_gflops:.1%} of the compute limit; the compute limit would "
          f"allow ~{args.peak_gflops * 1e9 / cost['flops'] / 1e6:.0f} M poses/s/core for the sweep's "
          f"algorithm, memory ~{args.peak_gbs * 1e9 / cost['bytes'] / 1e6:.0f} M poses/s/core")


if __name__ == "__main__":
    main()
