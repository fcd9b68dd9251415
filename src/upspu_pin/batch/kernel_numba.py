r"""The compiled batch kernel (numba, the ``fast`` extra): the numpy kernel's algorithm in lane blocks.

Poses are processed in blocks of :data:`LANES`; every scratch array has the
lane index last, and every step is a loop over the lanes with no branch on
the data, so that LLVM turns it into SIMD instructions. This matters most for
the one-sided Jacobi SVD (see :mod:`upspu_pin.batch.kernel_numpy` for the
maths): pose by pose it is bound by the latency of its divisions and square
roots; across lanes they run vectorized. A lane whose columns are already
orthogonal gets the identity rotation while the other lanes of its block go
on. Sines and cosines come from fdlibm's polynomial kernels with a Cody–Waite
reduction (:func:`_sincos`, 1 ulp; libm beyond 1e5 rad), for the same reason.
Placements that are the identity (all generated URDFs) are skipped.

The steps of a block are the numpy kernel's, one small compiled function
each: :func:`_forward_kinematics`, :func:`_platform_jacobian`,
:func:`_rigid_jacobian`, :func:`_jacobi` (the SVD), then the models
(:func:`_joint_outputs`, :func:`_cartesian_outputs`). The geometry, the
actuators and the outputs come in as named tuples of arrays
(:class:`~upspu_pin.batch.geometry.KernelGeometry`,
:class:`~upspu_pin.batch.kernels.Actuators`,
:class:`~upspu_pin.batch.outputs.Outputs`). The masks are not computed here:
the sweep applies :func:`upspu_pin.kinematics.validity.pose_masks` to the
leg lengths, leg vectors and singular values written.

The kernel runs on one core (no ``parallel=True``) and is compiled on first
use with ``cache=True``, so later processes load it from numba's cache
(``__pycache__`` beside this file, or ``NUMBA_CACHE_DIR``).

Importing this module raises ImportError when numba is not installed.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from upspu_pin.batch.geometry import REVOLUTE, KernelGeometry
from upspu_pin.batch.kernel_numpy import JACOBI_MAX_SWEEPS, JACOBI_TOL, Kinematics
from upspu_pin.batch.kernels import Actuators
from upspu_pin.batch.outputs import Outputs

#: Poses per block (lanes of the vectorized loops). Each lane loop has a fixed cost (set-up,
#: runtime alias checks); 128 amortises it better than 64 and the scratch still fits in L2.
LANES = 128
_TOL2 = JACOBI_TOL * JACOBI_TOL


def evaluate(
    geom: KernelGeometry, q: np.ndarray, act: Actuators, out: Outputs, leg_vectors: np.ndarray
) -> None:
    """Fill ``out`` and ``leg_vectors`` (B poses) from passive coordinates ``q`` (B, n).

    See :func:`upspu_pin.batch.kernel_numpy.evaluate`.
    """
    if q.shape[0] == 0:
        return
    _kernel(np.ascontiguousarray(q, dtype=float), geom, act, out, leg_vectors)


def jacobians(geom: KernelGeometry, q: np.ndarray) -> Kinematics:
    """Steps 1 to 3 (forward kinematics, J_s, J_rigid) at (N, n) passive coordinates, pose index first."""
    qa = np.ascontiguousarray(q, dtype=float)
    count, n, m = qa.shape[0], geom.n, geom.m
    kin = Kinematics(
        P=np.empty((count, 3)),
        Q=np.empty((count, 3, 3)),
        Js=np.empty((count, 6, n)),
        J=np.empty((count, m, n)),
        lengths=np.empty((count, m)),
        leg_vectors=np.empty((count, m, 3)),
    )
    if count:
        _kinematics(qa, geom, kin)
    return kin


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"}, inline="always")  # type: ignore[misc]
def _load(q, start, width, th):  # type: ignore[no-untyped-def]
    """Th (n, L) <- poses start:start+width of q, the last repeated into the spare lanes."""
    n, L = th.shape
    for jj in range(n):
        for lane in range(L):
            th[jj, lane] = q[start + min(lane, width - 1), jj]


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"}, inline="always")  # type: ignore[misc]
def _forward_kinematics(  # type: ignore[no-untyped-def]
    geom, th, R, Rn, Rot, p, sines, cosines, origins, waxes, P, Q
):
    """Step 1 for one block: P (3, L), Q (3, 3, L), joint origins and world axes (n, 3, L).

    R, Rn, Rot (3, 3, L), p (3, L), sines, cosines (L,) are scratch.
    """
    n, L = th.shape
    kinds, axes, rotations, translations = geom.kinds, geom.axes, geom.rotations, geom.translations
    for i in range(3):
        for lane in range(L):
            p[i, lane] = 0.0
        for j in range(3):
            for lane in range(L):
                R[i, j, lane] = 1.0 if i == j else 0.0
    for jj in range(n):
        if geom.shifted[jj]:
            for i in range(3):
                t0, t1, t2 = translations[jj, 0], translations[jj, 1], translations[jj, 2]
                for lane in range(L):
                    p[i, lane] += R[i, 0, lane] * t0 + R[i, 1, lane] * t1 + R[i, 2, lane] * t2
        # R <- R rotations[jj] into the scratch Rn, then swap the two: no copies.
        if geom.turned[jj]:
            for i in range(3):
                for j in range(3):
                    b0, b1, b2 = rotations[jj, 0, j], rotations[jj, 1, j], rotations[jj, 2, j]
                    for lane in range(L):
                        Rn[i, j, lane] = (R[i, 0, lane] * b0 + R[i, 1, lane] * b1
                                          + R[i, 2, lane] * b2)
            R, Rn = Rn, R
        ax, ay, az = axes[jj, 0], axes[jj, 1], axes[jj, 2]
        for i in range(3):
            for lane in range(L):
                waxes[jj, i, lane] = R[i, 0, lane] * ax + R[i, 1, lane] * ay + R[i, 2, lane] * az
                origins[jj, i, lane] = p[i, lane]
        if kinds[jj] == REVOLUTE:
            _sincos(th[jj], sines, cosines)
            for lane in range(L):
                co = cosines[lane]
                si = sines[lane]
                ve = 1.0 - co
                Rot[0, 0, lane] = co + ax * ax * ve
                Rot[0, 1, lane] = ax * ay * ve - az * si
                Rot[0, 2, lane] = ax * az * ve + ay * si
                Rot[1, 0, lane] = ay * ax * ve + az * si
                Rot[1, 1, lane] = co + ay * ay * ve
                Rot[1, 2, lane] = ay * az * ve - ax * si
                Rot[2, 0, lane] = az * ax * ve - ay * si
                Rot[2, 1, lane] = az * ay * ve + ax * si
                Rot[2, 2, lane] = co + az * az * ve
            for i in range(3):
                for j in range(3):
                    for lane in range(L):
                        Rn[i, j, lane] = (R[i, 0, lane] * Rot[0, j, lane]
                                          + R[i, 1, lane] * Rot[1, j, lane]
                                          + R[i, 2, lane] * Rot[2, j, lane])
            R, Rn = Rn, R
        else:
            for i in range(3):
                for lane in range(L):
                    p[i, lane] += waxes[jj, i, lane] * th[jj, lane]
    ptrans, prot = geom.platform_translation, geom.platform_rotation
    for i in range(3):
        for lane in range(L):
            P[i, lane] = p[i, lane] + R[i, 0, lane] * ptrans[0] + R[i, 1, lane] * ptrans[1] \
                + R[i, 2, lane] * ptrans[2]
        for j in range(3):
            for lane in range(L):
                Q[i, j, lane] = R[i, 0, lane] * prot[0, j] + R[i, 1, lane] * prot[1, j] \
                    + R[i, 2, lane] * prot[2, j]


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"}, inline="always")  # type: ignore[misc]
def _platform_jacobian(geom, P, origins, waxes, Js):  # type: ignore[no-untyped-def]
    """Step 2 for one block: Js (6, n, L), LOCAL_WORLD_ALIGNED at P, [linear; angular]."""
    _, n, L = Js.shape
    for jj in range(n):
        if geom.kinds[jj] == REVOLUTE:
            for lane in range(L):
                wx = waxes[jj, 0, lane]
                wy = waxes[jj, 1, lane]
                wz = waxes[jj, 2, lane]
                dx = P[0, lane] - origins[jj, 0, lane]
                dy = P[1, lane] - origins[jj, 1, lane]
                dz = P[2, lane] - origins[jj, 2, lane]
                Js[0, jj, lane] = wy * dz - wz * dy
                Js[1, jj, lane] = wz * dx - wx * dz
                Js[2, jj, lane] = wx * dy - wy * dx
                Js[3, jj, lane] = wx
                Js[4, jj, lane] = wy
                Js[5, jj, lane] = wz
        else:
            for lane in range(L):
                Js[0, jj, lane] = waxes[jj, 0, lane]
                Js[1, jj, lane] = waxes[jj, 1, lane]
                Js[2, jj, lane] = waxes[jj, 2, lane]
                Js[3, jj, lane] = 0.0
                Js[4, jj, lane] = 0.0
                Js[5, jj, lane] = 0.0


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"}, inline="always")  # type: ignore[misc]
def _rigid_jacobian(geom, P, Q, Js, d, rho, row, J):  # type: ignore[no-untyped-def]
    """Step 3 for one block: leg vectors d (m, 3, L), lengths rho (m, L), J_rigid J (m, n, L).

    Row i of J is [u_i; (Q r'_i) x u_i]^T Js; ``row`` (6, L) is scratch.
    """
    m, n, L = J.shape
    bases, sockets = geom.base_points, geom.socket_points
    for i in range(m):
        sx, sy, sz = sockets[i, 0], sockets[i, 1], sockets[i, 2]
        bx, by, bz = bases[i, 0], bases[i, 1], bases[i, 2]
        for lane in range(L):
            rx = Q[0, 0, lane] * sx + Q[0, 1, lane] * sy + Q[0, 2, lane] * sz
            ry = Q[1, 0, lane] * sx + Q[1, 1, lane] * sy + Q[1, 2, lane] * sz
            rz = Q[2, 0, lane] * sx + Q[2, 1, lane] * sy + Q[2, 2, lane] * sz
            dx = P[0, lane] + rx - bx
            dy = P[1, lane] + ry - by
            dz = P[2, lane] + rz - bz
            d[i, 0, lane] = dx
            d[i, 1, lane] = dy
            d[i, 2, lane] = dz
            r = math.sqrt(dx * dx + dy * dy + dz * dz)
            rho[i, lane] = r
            ux = dx / r
            uy = dy / r
            uz = dz / r
            row[0, lane] = ux
            row[1, lane] = uy
            row[2, lane] = uz
            row[3, lane] = ry * uz - rz * uy
            row[4, lane] = rz * ux - rx * uz
            row[5, lane] = rx * uy - ry * ux
        for jj in range(n):
            for lane in range(L):
                J[i, jj, lane] = (row[0, lane] * Js[0, jj, lane] + row[1, lane] * Js[1, jj, lane]
                                  + row[2, lane] * Js[2, jj, lane] + row[3, lane] * Js[3, jj, lane]
                                  + row[4, lane] * Js[4, jj, lane] + row[5, lane] * Js[5, jj, lane])


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"}, inline="always")  # type: ignore[misc]
def _copy_and_norm(J, A, total):  # type: ignore[no-untyped-def]
    """A <- J (the SVD works in place) and total <- |J|_F^2 = sum of sigma_i^2, per lane."""
    m, n, L = J.shape
    for lane in range(L):
        total[lane] = 0.0
    for i in range(m):
        for jj in range(n):
            for lane in range(L):
                v = J[i, jj, lane]
                A[i, jj, lane] = v
                total[lane] += v * v


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"}, inline="always")  # type: ignore[misc]
def _extremes(sigma, smax, smin):  # type: ignore[no-untyped-def]
    """smax, smin (L,) <- the largest and smallest of sigma (n, L), per lane."""
    n, L = sigma.shape
    for lane in range(L):
        smax[lane] = sigma[0, lane]
        smin[lane] = sigma[0, lane]
    for a in range(1, n):
        for lane in range(L):
            smax[lane] = max(smax[lane], sigma[a, lane])
            smin[lane] = min(smin[lane], sigma[a, lane])


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})  # type: ignore[misc]
def _kinematics(q, geom, kin):  # type: ignore[no-untyped-def]
    """Steps 1 to 3 at every pose of q, into the pose-first arrays of ``kin`` (see :func:`jacobians`)."""
    count, n = q.shape
    m = geom.base_points.shape[0]
    L = LANES
    th = np.empty((n, L))
    R, Rn, Rot = np.empty((3, 3, L)), np.empty((3, 3, L)), np.empty((3, 3, L))
    p, P, Q = np.empty((3, L)), np.empty((3, L)), np.empty((3, 3, L))
    sines, cosines = np.empty(L), np.empty(L)
    origins, waxes = np.empty((n, 3, L)), np.empty((n, 3, L))
    Js, J = np.empty((6, n, L)), np.empty((m, n, L))
    d, rho, row = np.empty((m, 3, L)), np.empty((m, L)), np.empty((6, L))
    for start in range(0, count, L):
        width = min(L, count - start)
        _load(q, start, width, th)
        _forward_kinematics(geom, th, R, Rn, Rot, p, sines, cosines, origins, waxes, P, Q)
        _platform_jacobian(geom, P, origins, waxes, Js)
        _rigid_jacobian(geom, P, Q, Js, d, rho, row, J)
        for lane in range(width):
            b = start + lane
            for i in range(3):
                kin.P[b, i] = P[i, lane]
                for j in range(3):
                    kin.Q[b, i, j] = Q[i, j, lane]
            for i in range(6):
                for jj in range(n):
                    kin.Js[b, i, jj] = Js[i, jj, lane]
            for i in range(m):
                kin.lengths[b, i] = rho[i, lane]
                for j in range(3):
                    kin.leg_vectors[b, i, j] = d[i, j, lane]
                for jj in range(n):
                    kin.J[b, i, jj] = J[i, jj, lane]


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})  # type: ignore[misc]
def _kernel(q, geom, act, out, leg_vectors):  # type: ignore[no-untyped-def]
    """Fill the outputs block by block (see :func:`evaluate` for the arguments)."""
    count, n = q.shape
    m = geom.base_points.shape[0]
    L = LANES
    th = np.empty((n, L))
    R, Rn, Rot = np.empty((3, 3, L)), np.empty((3, 3, L)), np.empty((3, 3, L))
    p, P, Q = np.empty((3, L)), np.empty((3, L)), np.empty((3, 3, L))
    sines, cosines = np.empty(L), np.empty(L)
    origins, waxes = np.empty((n, 3, L)), np.empty((n, 3, L))
    Js, J, A = np.empty((6, n, L)), np.empty((m, n, L)), np.empty((m, n, L))
    d, rho, row = np.empty((m, 3, L)), np.empty((m, L)), np.empty((6, L))
    V, Vw, M = np.empty((n, n, L)), np.empty((n, n, L)), np.empty((6, n, L))
    norms, sigma, sw = np.empty((n, L)), np.empty((n, L)), np.empty((n, L))
    wt, wc = np.empty((n, L)), np.empty((n, L))
    total, gamma, cs, sn, acc = np.empty(L), np.empty(L), np.empty(L), np.empty(L), np.empty(L)
    k, c = act.k, act.c
    for start in range(0, count, L):
        width = min(L, count - start)
        _load(q, start, width, th)
        _forward_kinematics(geom, th, R, Rn, Rot, p, sines, cosines, origins, waxes, P, Q)
        _platform_jacobian(geom, P, origins, waxes, Js)
        _rigid_jacobian(geom, P, Q, Js, d, rho, row, J)
        _copy_and_norm(J, A, total)
        _jacobi(A, V, norms, sigma, gamma, cs, sn)
        _extremes(sigma, acc, gamma)
        out.sigma_max[start : start + width] = acc[:width]
        out.sigma_min[start : start + width] = gamma[:width]
        for lane in range(width):
            b = start + lane
            for i in range(m):
                out.leg_lengths[b, i] = rho[i, lane]
                for j in range(3):
                    leg_vectors[b, i, j] = d[i, j, lane]
        # TSM compliance: V diag(wt) V^T = (J^T K_q J)^-1.
        if act.uniform_k:
            for a in range(n):
                for lane in range(L):
                    wt[a, lane] = 1.0 / (k[0] * sigma[a, lane] * sigma[a, lane])
            _joint_outputs(V, wt, J, k, total, start, width, out, acc, gamma)
        else:
            _scaled_svd_weights(J, act.sqrt_k, A, Vw, norms, sw, gamma, cs, sn, wt)
            _joint_outputs(Vw, wt, J, k, total, start, width, out, acc, gamma)
        # KCM: Js (J^T C_q^-1 J)^-1 Js^T = M diag(wc) M^T with M = Js V.
        if act.uniform_c:
            for a in range(n):
                for lane in range(L):
                    wc[a, lane] = c[0] / (sigma[a, lane] * sigma[a, lane])
            _cartesian_outputs(V, wc, Js, M, start, width, out, acc, gamma)
        else:
            _scaled_svd_weights(J, act.inv_sqrt_c, A, Vw, norms, sw, gamma, cs, sn, wc)
            _cartesian_outputs(Vw, wc, Js, M, start, width, out, acc, gamma)


# fdlibm's kernels of sin and cos on [-pi/4, pi/4], and pi/2 in three parts
# (Cody and Waite), so that the loop over lanes has no call and vectorizes.
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
_TWO_OVER_PI = 6.36619772367581382433e-01
#: Beyond this |angle| [rad] the three-part reduction is not exact: use libm.
_REDUCTION_LIMIT = 1e5


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})  # type: ignore[misc]
def _sincos(x, sines, cosines):  # type: ignore[no-untyped-def]
    """The sine and cosine of every entry of x (L,), to about 1 ulp."""
    large = 0
    for lane in range(x.shape[0]):
        v = x[lane]
        kf = math.floor(v * _TWO_OVER_PI + 0.5)
        y = ((v - kf * _PIO2_1) - kf * _PIO2_2) - kf * _PIO2_3
        z = y * y
        s = y + z * y * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
        hz = 0.5 * z
        w = 1.0 - hz
        r = z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
        co = w + (((1.0 - w) - hz) + r)
        # The quadrant kf mod 4 as a float, and selects instead of an integer switch (vectorizes).
        quadrant = kf - 4.0 * math.floor(0.25 * kf)
        odd = quadrant == 1.0 or quadrant == 3.0
        sin_v = co if odd else s
        cos_v = s if odd else co
        sines[lane] = -sin_v if quadrant >= 2.0 else sin_v
        cosines[lane] = -cos_v if quadrant == 1.0 or quadrant == 2.0 else cos_v
        large += 0 if abs(v) < _REDUCTION_LIMIT else 1
    if large:
        for lane in range(x.shape[0]):
            if not abs(x[lane]) < _REDUCTION_LIMIT:
                sines[lane] = math.sin(x[lane])
                cosines[lane] = math.cos(x[lane])



@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})  # type: ignore[misc]
def _jacobi(  # type: ignore[no-untyped-def]
    A, V, norms, sigma, gamma, cs, sn
):
    """One-sided Jacobi SVD of L matrices A (m, n, L) in place: A <- U Sigma, V (n, n, L), sigma (n, L).

    ``norms`` (n, L) is scratch for the squared column norms; ``gamma``,
    ``cs``, ``sn`` (L,) scratch for one column pair.
    """
    m, n, L = A.shape
    for a in range(n):
        for b in range(n):
            for lane in range(L):
                V[a, b, lane] = 0.0
        for lane in range(L):
            V[a, a, lane] = 1.0
    for _ in range(JACOBI_MAX_SWEEPS):
        for a in range(n):
            for lane in range(L):
                norms[a, lane] = 0.0
            for i in range(m):
                for lane in range(L):
                    norms[a, lane] += A[i, a, lane] * A[i, a, lane]
        rotated = 0
        for a in range(n - 1):
            for b in range(a + 1, n):
                for lane in range(L):
                    gamma[lane] = 0.0
                for i in range(m):
                    for lane in range(L):
                        gamma[lane] += A[i, a, lane] * A[i, b, lane]
                count = 0
                for lane in range(L):
                    g = gamma[lane]
                    count += 1 if g * g > _TOL2 * (norms[a, lane] * norms[b, lane]) else 0
                if count == 0:
                    continue  # a cheap test first: no division or root for a converged pair
                for lane in range(L):
                    alpha = norms[a, lane]
                    beta = norms[b, lane]
                    g = gamma[lane]
                    off = g * g > _TOL2 * (alpha * beta)
                    # t = sign(zeta) / (|zeta| + sqrt(1 + zeta^2)), zeta = (beta - alpha) / (2 gamma),
                    # written with one division and no overflow for a tiny gamma.
                    d = beta - alpha
                    g2 = 2.0 * g
                    t = math.copysign(1.0, d) * g2 / (abs(d) + math.sqrt(d * d + g2 * g2))
                    t = t if off else 0.0
                    co = 1.0 / math.sqrt(1.0 + t * t)
                    cs[lane] = co
                    sn[lane] = co * t
                    norms[a, lane] = alpha - t * g
                    norms[b, lane] = beta + t * g
                rotated += count
                for i in range(m):
                    for lane in range(L):
                        xa = A[i, a, lane]
                        xb = A[i, b, lane]
                        A[i, a, lane] = cs[lane] * xa - sn[lane] * xb
                        A[i, b, lane] = sn[lane] * xa + cs[lane] * xb
                for i in range(n):
                    for lane in range(L):
                        va = V[i, a, lane]
                        vb = V[i, b, lane]
                        V[i, a, lane] = cs[lane] * va - sn[lane] * vb
                        V[i, b, lane] = sn[lane] * va + cs[lane] * vb
        if rotated == 0:
            break
    for a in range(n):
        for lane in range(L):
            sigma[a, lane] = math.sqrt(norms[a, lane])


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})  # type: ignore[misc]
def _scaled_svd_weights(  # type: ignore[no-untyped-def]
    J, scale, A, V, norms, sigma, gamma, cs, sn, w
):
    """SVD of diag(scale) J (A, V, sigma as in :func:`_jacobi`) and w = 1/sigma^2, per lane.

    With scale = sqrt(k) this gives (J^T K_q J)^-1 = V diag(w) V^T; with
    scale = 1/sqrt(c), (J^T C_q^-1 J)^-1.
    """
    m, n, L = J.shape
    for i in range(m):
        for jj in range(n):
            for lane in range(L):
                A[i, jj, lane] = J[i, jj, lane] * scale[i]
    _jacobi(A, V, norms, sigma, gamma, cs, sn)
    for a in range(n):
        for lane in range(L):
            w[a, lane] = 1.0 / (sigma[a, lane] * sigma[a, lane])


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})  # type: ignore[misc]
def _joint_outputs(  # type: ignore[no-untyped-def]
    V, w, J, k, total, start, width, out, acc, col,
):
    """TSM and DSM outputs of one block from C = V diag(w) V^T (``acc``, ``col`` (L,) scratch)."""
    m, n, L = J.shape
    tsm_diag, dsm_diag, tsm_tr, dsm_tr = out.tsm_C_diag, out.dsm_C_diag, out.tsm_C_trace, out.dsm_C_trace
    tsm_K, tsm_C, dsm_K, dsm_C = out.tsm_K, out.tsm_C, out.dsm_K, out.dsm_C
    for lane in range(L):
        acc[lane] = 0.0
    for i in range(n):
        for lane in range(L):
            col[lane] = 0.0
        for a in range(n):
            for lane in range(L):
                col[lane] += V[i, a, lane] * V[i, a, lane] * w[a, lane]
        for lane in range(L):
            acc[lane] += col[lane]
        tsm_diag[start : start + width, i] = col[:width]
        for lane in range(width):
            dsm_diag[start + lane, i] = col[lane] * total[lane]
    tsm_tr[start : start + width] = acc[:width]
    for lane in range(width):
        dsm_tr[start + lane] = acc[lane] * total[lane]
    if tsm_K.shape[0] > 0:
        for lane in range(width):
            b = start + lane
            for i in range(n):
                for j in range(n):
                    s = 0.0
                    for a in range(n):
                        s += V[i, a, lane] * V[j, a, lane] * w[a, lane]
                    tsm_C[b, i, j] = s
                    dsm_C[b, i, j] = s * total[lane]
                    s = 0.0
                    for r in range(m):
                        s += J[r, i, lane] * k[r] * J[r, j, lane]
                    tsm_K[b, i, j] = s
                    dsm_K[b, i, j] = s / total[lane]


@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})  # type: ignore[misc]
def _cartesian_outputs(  # type: ignore[no-untyped-def]
    V, w, Js, M, start, width, out, acc, col,
):
    """KCM outputs of one block from C_c = M diag(w) M^T, M = Js V (``acc``, ``col`` (L,) scratch)."""
    _, n, L = Js.shape
    kcm_diag, kcm_tr, kcm_C = out.kcm_C_diag, out.kcm_C_trace, out.kcm_C
    for i in range(6):
        for a in range(n):
            for lane in range(L):
                M[i, a, lane] = 0.0
            for jj in range(n):
                for lane in range(L):
                    M[i, a, lane] += Js[i, jj, lane] * V[jj, a, lane]
    for lane in range(L):
        acc[lane] = 0.0
    for i in range(6):
        for lane in range(L):
            col[lane] = 0.0
        for a in range(n):
            for lane in range(L):
                col[lane] += M[i, a, lane] * M[i, a, lane] * w[a, lane]
        for lane in range(L):
            acc[lane] += col[lane]
        kcm_diag[start : start + width, i] = col[:width]
    kcm_tr[start : start + width] = acc[:width]
    if kcm_C.shape[0] > 0:
        for lane in range(width):
            b = start + lane
            for i in range(6):
                for j in range(6):
                    s = 0.0
                    for a in range(n):
                        s += M[i, a, lane] * M[j, a, lane] * w[a, lane]
                    kcm_C[b, i, j] = s
