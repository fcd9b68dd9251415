r"""The pure-numpy batch kernel: every step vectorized over a chunk of poses.

Arrays are laid out with the pose index last (structure of arrays), so that
each elementary operation runs over one contiguous block of poses. For each
pose:

1. platform pose :math:`P(q), Q(q)` and the ``LOCAL_WORLD_ALIGNED`` Jacobian
   :math:`J_s` from the chain geometry (see :mod:`upspu_pin.batch.geometry`):
   column :math:`[\omega_j \times (P - o_j); \omega_j]` for a revolute joint,
   :math:`[a_j; 0]` for a prismatic one, world coordinates;
2. :math:`J_{rigid}`, row i: :math:`[u_i^T, ((Q r_i) \times u_i)^T] J_s` with
   :math:`u_i = (P + Q r_i - B_i)/\rho_i`;
3. a one-sided (Hestenes) Jacobi SVD :math:`J V = U \Sigma`, vectorized over
   the poses (see :func:`jacobi_svd`): singular values to high relative
   accuracy, and :math:`(J^T J)^{-1} = V \Sigma^{-2} V^T`;
4. TSM :math:`C = (J^T K_q J)^{-1}`, KCM :math:`J_s (J^T C_q^{-1} J)^{-1} J_s^T`,
   DSM :math:`C' = C \sum\sigma_i^2`. With one k (or c) for all legs the SVD
   of J serves; with one per leg the kernel takes the SVD of
   :math:`K_q^{1/2} J` (or :math:`C_q^{-1/2} J`).

:mod:`upspu_pin.batch.kernel_numba` runs the same algorithm pose by pose.
"""

from __future__ import annotations

import numpy as np

from upspu_pin.batch.geometry import REVOLUTE, ChainGeometry
from upspu_pin.batch.outputs import Outputs

#: Off-diagonal tolerance of the Jacobi sweeps, relative to the column norms.
JACOBI_TOL = 1e-14
#: Sweeps after which the Jacobi iteration stops in any case.
JACOBI_MAX_SWEEPS = 30


def evaluate(
    geom: ChainGeometry, q: np.ndarray, k: np.ndarray, c: np.ndarray, out: Outputs
) -> None:
    """Fill ``out`` (B poses) from passive coordinates ``q`` (B, n).

    Args:
        geom: The chain geometry.
        q: (B, n) passive coordinates [m, rad].
        k: (m,) actuator stiffness [N/m].
        c: (m,) actuator compliance [m/N].
        out: Buffers of B poses, filled in place.
    """
    if q.shape[0] == 0:
        return
    qT = np.ascontiguousarray(q.T)
    Jl, Ja, lengths, J = _jacobians(geom, qT)
    out.leg_lengths[:] = lengths.T
    out.outside_joint_limits[:] = outside(q, geom.lower, geom.upper)
    out.outside_strokes[:] = outside(out.leg_lengths, geom.length_lower, geom.length_upper)
    sigma, V = jacobi_svd(J)
    out.sigma_max[:] = sigma.max(axis=0)
    out.sigma_min[:] = sigma.min(axis=0)
    total = (J * J).sum(axis=(0, 1))  # sum of sigma_i^2 = |J|_F^2
    Js = np.concatenate((Jl, Ja), axis=0)  # (6, n, B)

    if np.all(k == k[0]):
        wt, Vt = 1.0 / (k[0] * sigma * sigma), V
    else:
        sk, Vt = jacobi_svd(J * np.sqrt(k)[None, :, None])
        wt = 1.0 / (sk * sk)
    if np.all(c == c[0]):
        wc, Vc = c[0] / (sigma * sigma), V
    else:
        sc, Vc = jacobi_svd(J / np.sqrt(c)[None, :, None])
        wc = 1.0 / (sc * sc)
    M = (Js[None, :, :, :] * Vc[:, None, :, :]).sum(axis=2)  # (n, 6, B): Js @ V[:, l]

    tsm_diag = (Vt * Vt * wt[:, None, :]).sum(axis=0)
    kcm_diag = (M * M * wc[:, None, :]).sum(axis=0)
    out.tsm_C_diag[:] = tsm_diag.T
    out.kcm_C_diag[:] = kcm_diag.T
    out.dsm_C_diag[:] = (tsm_diag * total).T
    out.tsm_C_trace[:] = tsm_diag.sum(axis=0)
    out.kcm_C_trace[:] = kcm_diag.sum(axis=0)
    out.dsm_C_trace[:] = out.tsm_C_trace * total
    if out.full:
        kJ = J * k[None, :, None]
        K = (J[:, None, :, :] * kJ[None, :, :, :]).sum(axis=2)  # (n, n, B)
        C = (Vt[:, :, None, :] * Vt[:, None, :, :] * wt[:, None, None, :]).sum(axis=0)
        Cc = (M[:, :, None, :] * M[:, None, :, :] * wc[:, None, None, :]).sum(axis=0)
        out.tsm_K[:] = np.moveaxis(K, -1, 0)
        out.tsm_C[:] = np.moveaxis(C, -1, 0)
        out.kcm_C[:] = np.moveaxis(Cc, -1, 0)
        out.dsm_K[:] = np.moveaxis(K / total, -1, 0)
        out.dsm_C[:] = np.moveaxis(C * total, -1, 0)


def platform_kinematics(
    geom: ChainGeometry, q: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Platform position, rotation and Jacobian at (N, n) passive coordinates.

    Returns:
        ``(P, Q, Js)``: P (N, 3) [m] and Q (N, 3, 3), the platform frame in
        the world; Js (N, 6, n), ``LOCAL_WORLD_ALIGNED`` at P, rows
        [linear; angular].
    """
    P, Q, Jl, Ja = _chain(geom, np.ascontiguousarray(np.asarray(q, dtype=float).T))
    Js = np.concatenate((Jl, Ja), axis=0)
    return np.moveaxis(P, -1, 0), np.moveaxis(Q, -1, 0), np.moveaxis(Js, -1, 0)


def _chain(
    geom: ChainGeometry, qT: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """P (3, B), Q (3, 3, B) and Js split in (3, n, B) linear and angular parts."""
    n, count = qT.shape
    R = np.eye(3)[:, :, None]  # (3, 3, 1) until a revolute joint moves it
    p = np.zeros((3, 1))
    origins: list[np.ndarray] = []
    axes: list[np.ndarray] = []
    for j in range(n):
        p = p + _mv(R, geom.translations[j])
        R = _mm(R, geom.rotations[j][:, :, None])
        w = _mv(R, geom.axes[j])
        axes.append(w)
        origins.append(p)
        if geom.kinds[j] == REVOLUTE:
            R = _mm(R, _rodrigues(geom.axes[j], qT[j]))
        else:
            p = p + w * qT[j]
    P = np.broadcast_to(p + _mv(R, geom.platform_translation), (3, count))
    Q = np.broadcast_to(_mm(R, geom.platform_rotation[:, :, None]), (3, 3, count))
    Jl = np.empty((3, n, count))
    Ja = np.zeros((3, n, count))
    for j in range(n):
        if geom.kinds[j] == REVOLUTE:
            Jl[:, j] = np.cross(axes[j], P - origins[j], axis=0)
            Ja[:, j] = axes[j]
        else:
            Jl[:, j] = axes[j]
    return P, Q, Jl, Ja


def outside(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(N,) bool: a row of ``values`` (N, k) has an entry outside [lower, upper] (or NaN)."""
    out = np.zeros(values.shape[0], dtype=bool)
    for j in range(values.shape[1]):
        column = values[:, j]
        out |= ~((column >= lower[j]) & (column <= upper[j]))
    return out


def _jacobians(
    geom: ChainGeometry, qT: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Js split in (3, n, B) linear and angular parts, leg lengths (m, B), J (n, m, B).

    ``J[j]`` is column j of J_rigid, for all poses: (m, B).
    """
    P, Q, Jl, Ja = _chain(geom, qT)
    r = (Q[:, :, None, :] * geom.socket_points.T[None, :, :, None]).sum(axis=1)  # (3, m, B)
    d = P[:, None, :] + r - geom.base_points.T[:, :, None]
    lengths = np.sqrt((d * d).sum(axis=0))  # (m, B)
    u = d / lengths
    rxu = np.cross(r, u, axis=0)
    J = (u[:, None] * Jl[:, :, None]).sum(axis=0) + (rxu[:, None] * Ja[:, :, None]).sum(axis=0)
    return Jl, Ja, lengths, J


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
    n, _, count = A.shape
    A = A.copy()
    V = np.zeros((n, n, count))
    for j in range(n):
        V[j, j] = 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(JACOBI_MAX_SWEEPS):
            rotated = False
            for a in range(n - 1):
                for b in range(a + 1, n):
                    xa, xb = A[a], A[b]
                    alpha = (xa * xa).sum(axis=0)
                    beta = (xb * xb).sum(axis=0)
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
                    A[a], A[b] = cs * xa - sn * xb, sn * xa + cs * xb
                    va, vb = V[a], V[b]
                    V[a], V[b] = cs * va - sn * vb, sn * va + cs * vb
            if not rotated:
                break
    return np.sqrt((A * A).sum(axis=1)), V
