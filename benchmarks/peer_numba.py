r"""A hand-written numba peer of the sweep, for 3ups_pu only: what a user who knows numba would write.

Imported by ``benchmarks/bench_sweep.py --peer`` (which times it against
``up.sweep`` in the same run); not part of the package. Written from the
formulas of Zhang & Wei (2014) for the 3-UPS/PU (see ``bench_peer.py``), not
from the package's kernels: of the package it takes only the attachment
points B_i, r'_i (``up.load("3ups_pu").geometry``) and the default actuator
constants.

* one ``prange`` over poses, straight-line closed-form code per pose;
* sin and cos as inline polynomials (a Cody-Waite reduction to
  [-pi/4, pi/4] and fdlibm's kernels), so that the pose loop has no calls;
* :math:`J^{-1} = \operatorname{adj}(J) / \det J` (J is 3 x 3): the TSM
  is :math:`C = J^{-1} J^{-T} / k`, the KCM :math:`C_c = c\, J_s J^{-1} J^{-T} J_s^T`;
* :math:`\sigma^2` are the eigenvalues of :math:`J^T J`, the roots of
  :math:`\lambda^3 - c_2 \lambda^2 + c_1 \lambda - c_0` with
  :math:`c_2 = \|J\|_F^2`, :math:`c_1 = \|\operatorname{adj} J\|_F^2`,
  :math:`c_0 = \det(J)^2`: the largest by Newton from :math:`c_2` (above it,
  so the iterates fall monotonically), then deflation
  (:math:`\lambda_2 + \lambda_3 = (c_1 - c_0/\lambda_1)/\lambda_1`,
  :math:`\lambda_2 \lambda_3 = c_0 / \lambda_1`);
* outputs stored pose-last (one contiguous row per quantity).

Outputs (pose-last): TSM diagonal (3) and trace, KCM diagonal (6) and trace,
:math:`\sum \sigma_i^2` (the DSM's scale: its diagonal and trace are the
TSM's times it, as in ``up.sweep``), :math:`\sigma_{min}` and the condition
number. It does no validity screen, computes no leg lengths and masks
nothing: less work than the sweep does.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_PIO2_1, _PIO2_2 = 1.57079632673412561417e00, 6.07710050650619224932e-11
_TWO_OVER_PI = 6.36619772367581382433e-01
#: Newton steps for the largest eigenvalue of J^T J (from its upper bound trace(J^T J)).
NEWTON_STEPS = 8

_JIT = {"cache": True, "nogil": True, "error_model": "numpy", "fastmath": {"contract"}}


@numba.njit(inline="always", **_JIT)
def _sincos(x: float) -> tuple[float, float]:
    k = math.floor(x * _TWO_OVER_PI + 0.5)
    y = (x - k * _PIO2_1) - k * _PIO2_2
    z = y * y
    s = y + z * y * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    c = 1.0 - 0.5 * z + z * z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    quad = k - 4.0 * math.floor(0.25 * k)
    odd = (quad == 1.0) | (quad == 3.0)
    s0 = c if odd else s
    c0 = s if odd else c
    return (-s0 if quad >= 2.0 else s0), (-c0 if (quad == 1.0) | (quad == 2.0) else c0)


@numba.njit(inline="always", **_JIT)
def _leg_row(q00: float, q02: float, q10: float, q11: float, q12: float, q20: float, q21: float,
             q22: float, s0: float, s1: float, s2: float, b0: float, b1: float, b2: float, z: float,
             ca: float, sa: float) -> tuple[float, float, float]:
    """One leg's row of J_rigid: r = Q r', d = P + r - B, u = d / |d|, and the row
    (u_z, (r x u)_x, (r x u).(0, ca, sa))."""
    rx = q00 * s0 + q02 * s2
    ry = q10 * s0 + q11 * s1 + q12 * s2
    rz = q20 * s0 + q21 * s1 + q22 * s2
    dx, dy, dz = rx - b0, ry - b1, z + rz - b2
    inv = 1.0 / math.sqrt(dx * dx + dy * dy + dz * dz)
    ux, uy, uz = dx * inv, dy * inv, dz * inv
    return uz, ry * uz - rz * uy, ca * (rz * ux - rx * uz) + sa * (rx * uy - ry * ux)


@numba.njit(parallel=True, **_JIT)
def peer(q: np.ndarray, base: np.ndarray, socket: np.ndarray, k: float, c: float,
         out: np.ndarray) -> None:
    """Fill ``out`` (14, N), pose-last, from ``q`` (N, 3) = (z [m], a [rad], b [rad]).

    Rows: TSM diagonal (0-2), KCM diagonal (3-8), TSM trace (9), KCM trace
    (10), sum sigma_i^2 (11), sigma_min (12), condition (13). ``base`` (3, 3):
    B_i, world frame [m]; ``socket`` (3, 3): r'_i, platform frame [m]; ``k``
    [N/m] and ``c`` [m/N]: every leg's.
    """
    b00, b01, b02 = base[0, 0], base[0, 1], base[0, 2]
    b10, b11, b12 = base[1, 0], base[1, 1], base[1, 2]
    b20, b21, b22 = base[2, 0], base[2, 1], base[2, 2]
    s00, s01, s02 = socket[0, 0], socket[0, 1], socket[0, 2]
    s10, s11, s12 = socket[1, 0], socket[1, 1], socket[1, 2]
    s20, s21, s22 = socket[2, 0], socket[2, 1], socket[2, 2]
    ik = 1.0 / k
    for p in numba.prange(q.shape[0]):
        z, a, b = q[p, 0], q[p, 1], q[p, 2]
        sa, ca = _sincos(a)
        sb, cb = _sincos(b)
        # Q = Rx(a) Ry(b)
        q00, q02 = cb, sb
        q10, q11, q12 = sa * sb, ca, -sa * cb
        q20, q21, q22 = -ca * sb, sa, ca * cb
        # the legs' rows of J_rigid
        j00, j01, j02 = _leg_row(q00, q02, q10, q11, q12, q20, q21, q22, s00, s01, s02,
                                    b00, b01, b02, z, ca, sa)
        j10, j11, j12 = _leg_row(q00, q02, q10, q11, q12, q20, q21, q22, s10, s11, s12,
                                    b10, b11, b12, z, ca, sa)
        j20, j21, j22 = _leg_row(q00, q02, q10, q11, q12, q20, q21, q22, s20, s21, s22,
                                    b20, b21, b22, z, ca, sa)
        # adj(J) (the cofactors, transposed) and det J
        a00 = j11 * j22 - j12 * j21
        a01 = j02 * j21 - j01 * j22
        a02 = j01 * j12 - j02 * j11
        a10 = j12 * j20 - j10 * j22
        a11 = j00 * j22 - j02 * j20
        a12 = j02 * j10 - j00 * j12
        a20 = j10 * j21 - j11 * j20
        a21 = j01 * j20 - j00 * j21
        a22 = j00 * j11 - j01 * j10
        det = j00 * a00 + j01 * a10 + j02 * a20
        idet2 = 1.0 / (det * det)
        # diag of (J^T J)^-1 = rows of J^-1 squared; KCM: J_s = [e_z 0 0; 0 e_x Rx(a) e_y]
        d0 = (a00 * a00 + a01 * a01 + a02 * a02) * idet2
        d1 = (a10 * a10 + a11 * a11 + a12 * a12) * idet2
        d2 = (a20 * a20 + a21 * a21 + a22 * a22) * idet2
        out[0, p] = d0 * ik
        out[1, p] = d1 * ik
        out[2, p] = d2 * ik
        out[3, p] = 0.0
        out[4, p] = 0.0
        out[5, p] = c * d0
        out[6, p] = c * d1
        out[7, p] = c * ca * ca * d2
        out[8, p] = c * sa * sa * d2
        out[9, p] = (d0 + d1 + d2) * ik
        out[10, p] = c * (d0 + d1 + d2)
        # sigma^2: the roots of l^3 - c2 l^2 + c1 l - c0
        c2 = (j00 * j00 + j01 * j01 + j02 * j02 + j10 * j10 + j11 * j11 + j12 * j12
              + j20 * j20 + j21 * j21 + j22 * j22)
        c1 = (a00 * a00 + a01 * a01 + a02 * a02 + a10 * a10 + a11 * a11 + a12 * a12
              + a20 * a20 + a21 * a21 + a22 * a22)
        c0 = det * det
        lam = c2
        for _ in range(NEWTON_STEPS):
            f = ((lam - c2) * lam + c1) * lam - c0
            df = (3.0 * lam - 2.0 * c2) * lam + c1
            lam = lam - f / df
        prod = c0 / lam
        total = (c1 - prod) / lam
        disc = max(total * total - 4.0 * prod, 0.0)
        mid = 0.5 * (total + math.sqrt(disc))
        low = prod / mid
        out[11, p] = c2
        out[12, p] = math.sqrt(low)
        out[13, p] = math.sqrt(lam / low)
