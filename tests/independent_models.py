"""The paper's equations from scratch for an mUPS-PU, for the tests (no Pinocchio, no package code)."""

from __future__ import annotations

import math

import numpy as np


def rx(a: float) -> np.ndarray:
    """The rotation about x by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def ry(a: float) -> np.ndarray:
    """The rotation about y by ``a`` [rad]."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def independent_pu_models(
    q: tuple[float, float, float], *, m: int = 3, rb: float = 0.16, rp: float = 0.07,
    base_angle: float = 30.0, platform_angle: float = 90.0, k: float = 1000.0, c: float = 0.001,
    flip_angular_A: bool = False,
) -> dict[str, np.ndarray]:
    """Leg lengths, J, the TSM, the KCM ([linear; angular], world axes) and the DSM at ``q`` = (z, θ2, θ3).

    The defaults are the paper's geometry (the documented fit, README): base points at 30, 150,
    270 deg on Rb = 0.16 m, platform points at 90, 210, 330 deg on Rp = 0.07 m, Q = Rx(θ2) Ry(θ3),
    k = 1000, c = 0.001. ``flip_angular_A`` plants the bug of issue 9: the angular part of A,
    ``(Q r_i) x d_i``, with the wrong sign.
    """
    z, t2, t3 = q
    step = 360.0 / m
    b = np.array([[rb * math.cos(math.radians(base_angle + i * step)),
                   rb * math.sin(math.radians(base_angle + i * step)), 0.0] for i in range(m)])
    r = np.array([[rp * math.cos(math.radians(platform_angle + i * step)),
                   rp * math.sin(math.radians(platform_angle + i * step)), 0.0] for i in range(m)])
    Qr = r @ (rx(t2) @ ry(t3)).T
    d = np.array([0.0, 0.0, z]) + Qr - b
    rho = np.linalg.norm(d, axis=1)
    A = np.hstack([d, (-1.0 if flip_angular_A else 1.0) * np.cross(Qr, d)])
    Js = np.zeros((6, 3))
    Js[2, 0] = 1.0
    Js[3:, 1] = (1.0, 0.0, 0.0)
    Js[3:, 2] = rx(t2) @ (0.0, 1.0, 0.0)
    J = (A / rho[:, None]) @ Js
    K = k * J.T @ J
    C = np.linalg.inv(K)
    Cc = Js @ np.linalg.inv(J.T @ J / c) @ Js.T
    s2 = float(np.sum(np.linalg.svd(J, compute_uv=False) ** 2))
    return {"leg_lengths": rho, "J": J, "tsm_K": K, "tsm_C": C, "kcm_C": Cc,
            "dsm_K": K / s2, "dsm_C": C * s2}
