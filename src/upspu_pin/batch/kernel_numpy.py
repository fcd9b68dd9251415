r"""The pure-numpy batch kernel: every step vectorized over a chunk of poses.

Arrays are laid out with the pose index last (structure of arrays), so that
each elementary operation runs over one contiguous block of poses. The steps,
each one function below:

1. :func:`forward_kinematics`: the platform pose :math:`P(q), Q(q)`, the joint
   origins :math:`o_j` and world axes :math:`\omega_j`, from the packed
   geometry (:mod:`upspu_pin.batch.geometry`);
2. :func:`platform_jacobian`: the ``LOCAL_WORLD_ALIGNED`` Jacobian
   :math:`J_s`, column :math:`[\omega_j \times (P - o_j); \omega_j]` for a
   revolute joint, :math:`[\omega_j; 0]` for a prismatic one;
3. :func:`rigid_jacobian`: the leg vectors
   :math:`d_i = P + Q r'_i - B_i`, the leg lengths :math:`\rho_i = |d_i|`
   and :math:`J_{rigid}`, row i: :math:`[u_i^T, ((Q r'_i) \times u_i)^T] J_s`
   with :math:`u_i = d_i/\rho_i`;
4. :func:`jacobi_svd`: a one-sided (Hestenes) Jacobi SVD :math:`J V = U \Sigma`,
   vectorized over the poses: singular values to high relative accuracy,
   and :math:`(J^T J)^{-1} = V \Sigma^{-2} V^T`;
5. :func:`joint_models` and :func:`cartesian_model`: TSM
   :math:`C = (J^T K_q J)^{-1}` (the DSM, :math:`C' = C \sum\sigma_i^2`, is
   formed by the result from ``sigma_sq_sum``), KCM
   :math:`J_s (J^T C_q^{-1} J)^{-1} J_s^T`. With one k (or c) for all legs
   the SVD of J serves; with one per leg the kernel takes the SVD of
   :math:`K_q^{1/2} J` (or :math:`C_q^{-1/2} J`).

6. :func:`upspu_pin.kinematics.validity.screen`: parts 1, 2 and 4 of the
   validity rule, and the poses whose U angles part 3 must solve (the sweep
   solves them, :func:`upspu_pin.kinematics.validity.u_limits_at`).

:mod:`upspu_pin.batch.kernel_numba` runs the same algorithm, compiled from
code generated per robot structure (:mod:`upspu_pin.batch.codegen`), in
blocks of 64 poses (one SIMD lane per pose).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from upspu_pin.batch.geometry import REVOLUTE, KernelGeometry
from upspu_pin.batch.kernels import Actuators
from upspu_pin.batch.outputs import Outputs
from upspu_pin.description.geometry import cross_first
from upspu_pin.kinematics.validity import screen

#: Off-diagonal tolerance of the Jacobi sweeps, relative to the column norms.
JACOBI_TOL = 1e-14
#: Sweeps after which the Jacobi iteration stops in any case.
JACOBI_MAX_SWEEPS = 30
#: Stacks of up to this many matrices rotate J's columns and V's rows in one array (see jacobi_svd).
JACOBI_FUSED_POSES = 1024


class Kinematics(NamedTuple):
    """The kinematic quantities of a kernel at N poses (pose index first; for tests and tools).

    Attributes:
        P: (N, 3) platform centre, world frame [m].
        Q: (N, 3, 3) platform rotation.
        Js: (N, 6, n) ``LOCAL_WORLD_ALIGNED`` platform Jacobian at P, [linear; angular].
        J: (N, m, n) J_rigid.
        lengths: (N, m) leg lengths [m].
        leg_vectors: (N, m, 3) d_i = P_i - B_i, world frame [m].
    """

    P: np.ndarray
    Q: np.ndarray
    Js: np.ndarray
    J: np.ndarray
    lengths: np.ndarray
    leg_vectors: np.ndarray


def evaluate(
    geom: KernelGeometry, q: np.ndarray, act: Actuators, out: Outputs, leg_vectors: np.ndarray,
    u_near: np.ndarray,
) -> None:
    """Fill ``out`` (but its ``outside_u_limits``), ``leg_vectors`` and ``u_near`` (B poses) from ``q``.

    Args:
        geom: The packed geometry.
        q: (B, n) passive coordinates [m, rad].
        act: The actuators.
        out: Buffers of B poses, filled in place.
        leg_vectors: (B, m, 3), filled with d_i = P_i - B_i [m].
        u_near: (B,) bool, filled with the screen's ``u_near``: the poses
            with a leg outside its U's safe cone.
    """
    if q.shape[0] == 0:
        return
    if q.shape[0] == 1:
        _evaluate_alone(geom, q, act, out, leg_vectors, u_near)
        return
    P, Q, origins, waxes = forward_kinematics(geom, np.ascontiguousarray(q.T))
    Jl, Ja = platform_jacobian(geom, P, origins, waxes)
    d, lengths, J = rigid_jacobian(geom, P, Q, Jl, Ja)
    out.leg_lengths[:] = lengths.T
    leg_vectors[:] = d.transpose(2, 1, 0)
    sigma, V = jacobi_svd(J)
    sigma_max = sigma.max(axis=0)
    out.sigma_min[:] = sigma.min(axis=0)
    out.sigma_sq_sum[:] = (J * J).sum(axis=(0, 1))  # sum of sigma_i^2 = |J|_F^2, the DSM's scale
    if act.uniform_k:
        wt, Vt = 1.0 / (act.k[0] * sigma * sigma), V
    else:
        sk, Vt = jacobi_svd(J * act.sqrt_k[None, :, None])
        wt = 1.0 / (sk * sk)
    if act.uniform_c:
        wc, Vc = act.c[0] / (sigma * sigma), V
    else:
        sc, Vc = jacobi_svd(J * act.inv_sqrt_c[None, :, None])
        wc = 1.0 / (sc * sc)
    joint_models(J, Vt, wt, act.k, out)
    cartesian_model(np.concatenate((Jl, Ja), axis=0), Vc, wc, out)
    with np.errstate(divide="ignore", invalid="ignore"):
        np.divide(sigma_max, out.sigma_min, out=out.condition)
    parts = screen(geom, q, out.leg_lengths, leg_vectors, out.sigma_min, sigma_max)
    out.outside_joint_limits[:] = parts.outside_joint_limits
    out.outside_strokes[:] = parts.outside_strokes
    out.singular[:] = parts.singular
    u_near[:] = parts.u_near


def _evaluate_alone(
    geom: KernelGeometry, q: np.ndarray, act: Actuators, out: Outputs, leg_vectors: np.ndarray,
    u_near: np.ndarray,
) -> None:
    """:func:`evaluate` of one pose, computed as the first of two copies of it.

    With one pose, numpy drops the pose axis and reduces what is left as one
    contiguous block, summing it pairwise rather than term after term: the
    pose's ``sigma_sq_sum`` (the DSM's scale; with 8 legs or more, other sums
    too) would differ in the last bit from the same pose's in any larger
    chunk. So a lone pose -- a sweep of one pose, a last chunk of one -- gets
    the numbers it gets among others.
    """
    two = Outputs.allocate(2, geom.n, geom.m, full=out.full)
    vectors, near = np.empty((2, geom.m, 3)), np.empty(2, dtype=bool)
    if geom.base_points.ndim == 3:  # attachment points per pose: the copy's too
        geom = geom._replace(base_points=np.repeat(geom.base_points, 2, axis=0),
                             socket_points=np.repeat(geom.socket_points, 2, axis=0))
    evaluate(geom, np.repeat(q, 2, axis=0), act, two, vectors, near)
    for key, value in zip(Outputs._fields, two):
        if key != "outside_u_limits":  # the sweep's, not the kernel's
            getattr(out, key)[:] = value[:1]
    leg_vectors[:] = vectors[:1]
    u_near[:] = near[:1]


def jacobians(geom: KernelGeometry, q: np.ndarray) -> Kinematics:
    """Steps 1 to 3 at (N, n) passive coordinates, pose index first."""
    qT = np.ascontiguousarray(np.asarray(q, dtype=float).T)
    P, Q, origins, waxes = forward_kinematics(geom, qT)
    Jl, Ja = platform_jacobian(geom, P, origins, waxes)
    d, lengths, J = rigid_jacobian(geom, P, Q, Jl, Ja)
    return Kinematics(
        P=np.moveaxis(P, -1, 0),
        Q=np.moveaxis(Q, -1, 0),
        Js=np.moveaxis(np.concatenate((Jl, Ja), axis=0), -1, 0),
        J=J.transpose(2, 1, 0),
        lengths=lengths.T,
        leg_vectors=d.transpose(2, 1, 0),
    )


def forward_kinematics(
    geom: KernelGeometry, qT: np.ndarray
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """Step 1: P (3, B), Q (3, 3, B), and per joint its origin and world axis (3, B or 1)."""
    n, count = qT.shape
    R = np.eye(3)[:, :, None]  # (3, 3, 1) until a revolute joint moves it
    p = np.zeros((3, 1))
    origins: list[np.ndarray] = []
    waxes: list[np.ndarray] = []
    for j in range(n):
        p = p + _mv(R, geom.translations[j])
        R = _mm(R, geom.rotations[j][:, :, None])
        w = _mv(R, geom.axes[j])
        waxes.append(w)
        origins.append(p)
        if geom.kinds[j] == REVOLUTE:
            R = _mm(R, _rodrigues(geom.axes[j], qT[j]))
        else:
            p = p + w * qT[j]
    P = np.broadcast_to(p + _mv(R, geom.platform_translation), (3, count))
    Q = np.broadcast_to(_mm(R, geom.platform_rotation[:, :, None]), (3, 3, count))
    return P, Q, origins, waxes


def platform_jacobian(
    geom: KernelGeometry, P: np.ndarray, origins: list[np.ndarray], waxes: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """Step 2: J_s split in (3, n, B) linear and angular parts."""
    n, count = len(waxes), P.shape[1]
    Jl = np.empty((3, n, count))
    Ja = np.zeros((3, n, count))
    for j in range(n):
        if geom.kinds[j] == REVOLUTE:
            Jl[:, j] = cross_first(waxes[j], P - origins[j])
            Ja[:, j] = waxes[j]
        else:
            Jl[:, j] = waxes[j]
    return Jl, Ja


def rigid_jacobian(
    geom: KernelGeometry, P: np.ndarray, Q: np.ndarray, Jl: np.ndarray, Ja: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step 3: leg vectors d (3, m, B), leg lengths (m, B), J_rigid (n, m, B).

    ``J[j]`` is column j of J_rigid, for all poses: (m, B). The attachment
    points are the robot's (m, 3), or per pose (B, m, 3): each pose's products
    and sums are the same either way, in the same order.
    """
    if geom.socket_points.ndim == 2:
        sockets, bases = geom.socket_points.T[:, :, None], geom.base_points.T[:, :, None]  # (3, m, 1)
    else:  # per pose, (3, m, B) laid out as the rest, poses last: numpy's sums then run in the same order
        sockets = np.ascontiguousarray(geom.socket_points.transpose(2, 1, 0))
        bases = np.ascontiguousarray(geom.base_points.transpose(2, 1, 0))
    r = (Q[:, :, None, :] * sockets[None]).sum(axis=1)  # (3, m, B)
    d = P[:, None, :] + r - bases
    lengths = np.sqrt((d * d).sum(axis=0))  # (m, B)
    u = d / lengths
    rxu = cross_first(r, u)
    J = (u[:, None] * Jl[:, :, None]).sum(axis=0) + (rxu[:, None] * Ja[:, :, None]).sum(axis=0)
    return d, lengths, J


def joint_models(J: np.ndarray, V: np.ndarray, w: np.ndarray, k: np.ndarray, out: Outputs) -> None:
    """Step 5, the TSM, from C = V diag(w) V^T (V (n, n, B), w (n, B)) and J (n, m, B)."""
    diag = (V * V * w[:, None, :]).sum(axis=0)
    out.tsm_C_diag[:] = diag.T
    out.tsm_C_trace[:] = diag.sum(axis=0)
    if out.full:
        kJ = J * k[None, :, None]
        K = (J[:, None, :, :] * kJ[None, :, :, :]).sum(axis=2)  # (n, n, B)
        C = (V[:, :, None, :] * V[:, None, :, :] * w[:, None, None, :]).sum(axis=0)
        out.tsm_K[:] = np.moveaxis(K, -1, 0)
        out.tsm_C[:] = np.moveaxis(C, -1, 0)


def cartesian_model(Js: np.ndarray, V: np.ndarray, w: np.ndarray, out: Outputs) -> None:
    """Step 5, KCM: C_c = M diag(w) M^T with M = J_s V (J_s (6, n, B))."""
    M = (Js[None, :, :, :] * V[:, None, :, :]).sum(axis=2)  # (n, 6, B): Js @ V[:, l]
    diag = (M * M * w[:, None, :]).sum(axis=0)
    out.kcm_C_diag[:] = diag.T
    out.kcm_C_trace[:] = diag.sum(axis=0)
    if out.full:
        Cc = (M[:, :, None, :] * M[:, None, :, :] * w[:, None, None, :]).sum(axis=0)
        out.kcm_C[:] = np.moveaxis(Cc, -1, 0)


def _mv(R: np.ndarray, x: np.ndarray) -> np.ndarray:
    """(3, 3, b) times a constant (3,) vector: (3, b)."""
    return (R * x[None, :, None]).sum(axis=1)  # type: ignore[no-any-return]


def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """(3, 3, a) times (3, 3, b), broadcast over the last axis."""
    return (A[:, :, None, :] * B[None, :, :, :]).sum(axis=1)  # type: ignore[no-any-return]


def _rodrigues(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    r"""(3, 3, B) rotations :math:`\cos\theta I + \sin\theta [a]_\times + (1-\cos\theta) a a^T`."""
    cos, sin = np.cos(angle), np.sin(angle)
    x, y, z = axis.tolist()
    vers = 1.0 - cos
    return np.array(
        [
            [cos + x * x * vers, x * y * vers - z * sin, x * z * vers + y * sin],
            [y * x * vers + z * sin, cos + y * y * vers, y * z * vers - x * sin],
            [z * x * vers - y * sin, z * y * vers + x * sin, cos + z * z * vers],
        ]
    )


def jacobi_svd(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Singular values and right singular vectors of a stack of m × n matrices.

    One-sided (Hestenes) Jacobi: plane rotations of column pairs until every
    pair is orthogonal to :data:`JACOBI_TOL` relative to the columns' norms.
    Unlike the eigenvalues of :math:`A^T A`, the singular values come out to
    high relative accuracy, also the smallest near a singular pose.

    Args:
        A: (n, m, B), ``A[j]`` column j of each of B matrices (m >= n).

    Returns:
        ``(sigma, V)``: sigma (n, B), unsorted; V (n, n, B) with ``V[l]`` the
        right singular vector of ``sigma[l]``.
    """
    n, m, count = A.shape
    # Up to JACOBI_FUSED_POSES poses, each column of A and the matching row of V live in one array,
    # W[j] = [A[j]; V[j]], and are rotated together (one product a pair and term instead of two:
    # most of the time of a small stack is numpy's per-call overhead); larger stacks rotate them
    # apart (smaller temporaries, measured faster there). The products are the same either way,
    # so are the bits (tests/test_sweep.py). A column's squared norm is kept until a rotation
    # changes the column: the same sum over the same numbers as recomputing it.
    rotated_together: tuple[np.ndarray, ...]
    if count <= JACOBI_FUSED_POSES:
        W = np.zeros((n, m + n, count))
        W[:, :m] = A
        X, V, rotated_together = W[:, :m], W[:, m:], (W,)
    else:
        X, V = A.copy(), np.zeros((n, n, count))
        rotated_together = (X, V)
    for j in range(n):
        V[j, j] = 1.0
    norms: list[np.ndarray | None] = [None] * n
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(JACOBI_MAX_SWEEPS):
            rotated = False
            for a in range(n - 1):
                for b in range(a + 1, n):
                    xa, xb = X[a], X[b]
                    known_a, known_b = norms[a], norms[b]
                    alpha = known_a if known_a is not None else (xa * xa).sum(axis=0)
                    beta = known_b if known_b is not None else (xb * xb).sum(axis=0)
                    norms[a], norms[b] = alpha, beta
                    gamma = (xa * xb).sum(axis=0)
                    off = np.abs(gamma) > JACOBI_TOL * np.sqrt(alpha * beta)
                    if not off.any():
                        continue
                    rotated = True
                    zeta = (beta - alpha) / (2.0 * gamma)
                    t = np.sign(zeta) / (np.abs(zeta) + np.hypot(1.0, zeta))
                    t = np.where(off, t, 0.0)
                    cs = 1.0 / np.sqrt(1.0 + t * t)
                    sn = cs * t
                    for Z in rotated_together:
                        za, zb = Z[a], Z[b]
                        Z[a], Z[b] = cs * za - sn * zb, sn * za + cs * zb
                    norms[a] = norms[b] = None
            if not rotated:
                break
    X = np.ascontiguousarray(X)
    return np.sqrt((X * X).sum(axis=1)), np.ascontiguousarray(V)
