r"""Inverse kinematics of the closed chain, in closed form.

Given the passive coordinates, the platform's pose follows from the passive
chain (Pinocchio forward kinematics). Each leg then has to reach its socket
point :math:`P_i`: its length is :math:`\rho_i = \lVert P_i - B_i \rVert` and
its U angles turn the leg direction onto :math:`(P_i - B_i)/\rho_i`, which is
Paden–Kahan subproblem 2 for the U's two axes.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Leg, Robot
from upspu_pin.errors import UnreachablePoseError
from upspu_pin.kinematics.coordinates import check_passive


@dataclass(frozen=True)
class ClosedChainPose:
    """A full configuration of the closed chain.

    Attributes:
        q_passive: Passive coordinates [m, rad], in ``passive_joints`` order.
        q: Pinocchio configuration of every joint (passive chain and legs).
        leg_lengths: Leg lengths, U centre to S centre, in leg order [m].
        passive_joints: Names of the passive coordinates.
    """

    q_passive: np.ndarray
    q: np.ndarray
    leg_lengths: np.ndarray
    passive_joints: tuple[str, ...]


def passive_configuration(robot: Robot, q_passive: np.ndarray) -> np.ndarray:
    """A Pinocchio configuration with the passive joints set and the legs at zero."""
    q: np.ndarray = pin.neutral(robot.model)
    q[list(robot.passive.idx_q)] = q_passive
    return q


def socket_points(robot: Robot, q_passive: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World positions of the platform centre P, its rotation Q and the sockets P_i.

    Returns:
        ``(P, Q, P_i)``: P [m] (3,), Q (3, 3), and P_i [m] (m, 3).
    """
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, passive_configuration(robot, q_passive))
    oMp = pin.updateFramePlacement(model, data, robot.passive.platform_frame)
    r = np.array([leg.socket_point for leg in robot.legs])
    return oMp.translation.copy(), oMp.rotation.copy(), oMp.translation + r @ oMp.rotation.T


def inverse_kinematics(robot: Robot, q_passive: Sequence[float] | np.ndarray) -> ClosedChainPose:
    """Full configuration and leg lengths from the passive coordinates.

    Args:
        robot: The robot.
        q_passive: Passive coordinates [m, rad], in ``robot.passive_joints`` order.

    Returns:
        The pose; every loop closure holds to rounding.

    Raises:
        ConfigurationError: Malformed coordinates.
        JointLimitError: A passive coordinate is outside its limits.
        UnreachablePoseError: A leg would leave its stroke or its U limits.
    """
    qp = check_passive(robot, q_passive)
    _, _, sockets = socket_points(robot, qp)
    q = passive_configuration(robot, qp)
    lengths = np.empty(robot.m)
    for i, leg in enumerate(robot.legs):
        theta1, theta2, rho = leg_joint_values(leg, sockets[i])
        q[list(leg.idx_q)] = (theta1, theta2, rho - leg.length_offset)
        lengths[i] = rho
    return ClosedChainPose(qp, q, lengths, robot.passive_joints)


def leg_joint_values(leg: Leg, socket: np.ndarray) -> tuple[float, float, float]:
    """U angles [rad] and length [m] that bring ``leg``'s tip onto ``socket``.

    Raises:
        UnreachablePoseError: The length or a U angle is outside its limits.
    """
    d = socket - leg.base_point
    rho = float(np.linalg.norm(d))
    lo, hi = leg.length_limits
    if not lo <= rho <= hi:
        raise UnreachablePoseError(leg.name, "length [m]", rho, lo, hi)
    target = leg.u_frame.T @ (d / rho)
    w1, w2, p = leg.u_axes
    candidates = _subproblem2(w1, w2, p, target)
    inside = [
        (t1, t2) for t1, t2 in candidates
        if _within(t1, leg.u_limits[0]) and _within(t2, leg.u_limits[1])
    ]
    if not candidates:
        raise UnreachablePoseError(leg.name, "direction error (the U cannot point there)", 1.0, 0.0, 0.0)
    if not inside:
        # Report the candidate closest to its limits, and the angle that breaks them.
        t1, t2 = min(
            candidates, key=lambda t: _excess(t[0], leg.u_limits[0]) + _excess(t[1], leg.u_limits[1])
        )
        k, angle = (0, t1) if not _within(t1, leg.u_limits[0]) else (1, t2)
        raise UnreachablePoseError(leg.name, f"{leg.joints[k]} angle [rad]", angle, *leg.u_limits[k])
    theta1, theta2 = min(inside, key=lambda t: abs(t[0]) + abs(t[1]))
    return theta1, theta2, rho


def _within(value: float, limits: tuple[float, float]) -> bool:
    return limits[0] <= value <= limits[1]


def _excess(value: float, limits: tuple[float, float]) -> float:
    return max(limits[0] - value, value - limits[1], 0.0)


def _rotate_onto(w: np.ndarray, p: np.ndarray, q: np.ndarray) -> float:
    """Paden–Kahan subproblem 1: the angle about unit ``w`` that turns ``p`` onto ``q``."""
    pp = p - w * (w @ p)
    qq = q - w * (w @ q)
    return math.atan2(float(w @ np.cross(pp, qq)), float(pp @ qq))


def _subproblem2(
    w1: np.ndarray, w2: np.ndarray, p: np.ndarray, q: np.ndarray
) -> list[tuple[float, float]]:
    r"""Paden–Kahan subproblem 2: every pair of angles that turns p onto q.

    Solves :math:`e^{\hat w_1 \theta_1} e^{\hat w_2 \theta_2} p = q` for unit
    axes through the origin and unit p, q.
    """
    c = float(w1 @ w2)
    denom = c * c - 1.0
    alpha = (c * float(w2 @ p) - float(w1 @ q)) / denom
    beta = (c * float(w1 @ q) - float(w2 @ p)) / denom
    cross = np.cross(w1, w2)
    gamma_sq = (float(p @ p) - alpha**2 - beta**2 - 2 * alpha * beta * c) / float(cross @ cross)
    if gamma_sq < -1e-9:
        return []  # the U's axes cannot turn p onto q
    gamma_sq = max(gamma_sq, 0.0)
    out = []
    for gamma in {math.sqrt(gamma_sq), -math.sqrt(gamma_sq)}:
        z = alpha * w1 + beta * w2 + gamma * cross
        out.append((_rotate_onto(w1, z, q), _rotate_onto(w2, p, z)))
    return out
