r"""Inverse kinematics of the closed chain, in closed form.

Given the passive coordinates, the platform's pose follows from the passive
chain (Pinocchio forward kinematics). Each leg then has to reach its socket
point :math:`P_i`: its length is :math:`\rho_i = \lVert P_i - B_i \rVert` and
its U angles turn the leg direction onto :math:`(P_i - B_i)/\rho_i`, which is
Paden–Kahan subproblem 2 for the U's two axes.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.validity import check_pose, outside, u_joint_angles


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
    """A new Pinocchio configuration with the passive joints set and the legs at zero."""
    q = robot.neutral_configuration
    q[robot.passive.q_index] = q_passive
    return q


def socket_points(robot: Robot, q_passive: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World positions of the platform centre P, its rotation Q and the sockets P_i.

    Returns:
        ``(P, Q, P_i)``: P [m] (3,), Q (3, 3), and P_i [m] (m, 3).
    """
    P, Q = platform_pose(robot, q_passive)
    return P, Q, P + robot.geometry.socket_points @ Q.T


def platform_pose(robot: Robot, q_passive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P, Q)``: the platform centre [m] (3,) and its rotation (3, 3), world frame."""
    with robot.scratch() as ws:
        q = ws.q
        q[robot.passive.q_index] = q_passive
        pin.forwardKinematics(ws.model, ws.data, q)
        oMp = pin.updateFramePlacement(ws.model, ws.data, robot.passive.platform_frame)
        return oMp.translation.copy(), oMp.rotation.copy()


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
        UnreachablePoseError: A leg would leave its stroke or its U limits
            (the validity rule of :mod:`upspu_pin.kinematics.validity`).
    """
    qp = check_passive(robot, q_passive, limits=False)  # the limits: check_pose below
    _, _, sockets = socket_points(robot, qp)
    vectors = sockets - robot.geometry.base_points
    lengths = np.linalg.norm(vectors, axis=1)
    check_pose(robot, qp, lengths=lengths, leg_vectors=vectors)
    angles = u_angles_within_limits(robot, vectors)
    q = passive_configuration(robot, qp)
    for i, leg in enumerate(robot.legs):
        q[list(leg.idx_q)] = (angles[i, 0], angles[i, 1], lengths[i] - leg.length_offset)
    return ClosedChainPose(qp, q, lengths, robot.passive_joints)


def u_angles_within_limits(robot: Robot, leg_vectors: np.ndarray) -> np.ndarray:
    """(m, 2) U angles [rad] of each leg: the solution within the limits nearest zero.

    The pose must have passed :func:`~upspu_pin.kinematics.validity.check_pose`.
    """
    geom = robot.geometry
    angles, _ = u_joint_angles(geom, leg_vectors)  # (m, 2 solutions, 2 joints)
    inside = np.logical_not(outside(angles, geom.u_lower[:, None, :], geom.u_upper[:, None, :]).any(axis=-1))
    cost = np.where(inside, np.abs(angles).sum(axis=-1), np.inf)
    best = np.argmin(cost, axis=-1)
    out: np.ndarray = angles[np.arange(robot.m), best]
    return out
