r"""Jacobians of the closed chain, from Pinocchio frame Jacobians.

Conventions, used everywhere in upspu_pin:

* **Twist order** [linear; angular] (Pinocchio's): ``(x, y, z, theta_x,
  theta_y, theta_z)``, the velocity of the platform centre P [m/s] and the
  platform's angular velocity [rad/s].
* **Frame** ``LOCAL_WORLD_ALIGNED`` at the platform centre P: axes parallel to
  the world (base) frame, origin at P.

The paper's parallel Jacobians (eqs. 3–5) map the platform twist
:math:`t = [v_P; \omega]` to the leg rates:

.. math::
    B \dot\rho = A t, \quad A_i = [d_i^T,\ ((Q r_i) \times d_i)^T],
    \quad B = \mathrm{diag}(\rho_i), \quad d_i = P_i - B_i,

so :math:`J_{parallel} = B^{-1} A` (m × 6) and, with the passive leg's
Jacobian :math:`J_s` (6 × n, eq. 6), :math:`J_{rigid} = J_{parallel} J_s`
(m × n, eq. 7) maps passive rates to actuator rates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.geometry import cross_rows
from upspu_pin.description.robot import Robot
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.inverse import inverse_kinematics, passive_configuration

#: Labels of a twist's or wrench's six components, in Pinocchio's order.
TWIST_AXES: tuple[str, ...] = ("x", "y", "z", "theta_x", "theta_y", "theta_z")
#: Frame in which every Cartesian quantity is expressed.
CARTESIAN_FRAME = "LOCAL_WORLD_ALIGNED at the platform centre P"


@dataclass(frozen=True)
class PlatformJacobian:
    """The passive leg's Jacobian J_s (the paper's J_serial).

    Attributes:
        Js: (6, n) platform twist per passive rate, rows ``axes``, columns ``joints``.
        axes: Row labels, [linear; angular].
        joints: Column labels, the passive joints.
        frame: The frame the twist is expressed in.
    """

    Js: np.ndarray
    axes: tuple[str, ...]
    joints: tuple[str, ...]
    frame: str = CARTESIAN_FRAME


@dataclass(frozen=True)
class ParallelJacobians:
    """The paper's Jacobians at one pose (eqs. 3–7).

    Attributes:
        A: (m, 6) rows ``[d_i^T, ((Q r_i) x d_i)^T]`` [m, m^2].
        B: (m,) the diagonal of B, the leg lengths rho_i [m].
        J_parallel: (m, 6) ``B^-1 A``, leg rate per platform twist.
        Js: (6, n) the passive leg's Jacobian.
        J_rigid: (m, n) ``J_parallel Js``, leg rate per passive rate.
        axes: Labels of the twist components (columns of A).
        joints: Labels of the passive coordinates (columns of J_rigid).
        legs: Labels of the rows (leg names).
    """

    A: np.ndarray
    B: np.ndarray
    J_parallel: np.ndarray
    Js: np.ndarray
    J_rigid: np.ndarray
    axes: tuple[str, ...]
    joints: tuple[str, ...]
    legs: tuple[str, ...]


def platform_jacobian(robot: Robot, q_passive: Sequence[float] | np.ndarray) -> PlatformJacobian:
    """The platform's frame Jacobian with respect to the passive joints.

    Args:
        robot: The robot.
        q_passive: Passive coordinates [m, rad].

    Returns:
        J_s, (6, n), in ``LOCAL_WORLD_ALIGNED`` at the platform centre, [linear; angular].
    """
    qp = check_passive(robot, q_passive, limits=False)
    q = passive_configuration(robot, qp)
    with robot.scratch() as ws:
        J = pin.computeFrameJacobian(
            ws.model, ws.data, q, robot.passive.platform_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
    return PlatformJacobian(J[:, list(robot.passive.idx_v)].copy(), TWIST_AXES, robot.passive_joints)


def parallel_jacobians(robot: Robot, q_passive: Sequence[float] | np.ndarray) -> ParallelJacobians:
    """The paper's A, B, J_parallel and J_rigid, from Pinocchio placements and J_s.

    Args:
        robot: The robot.
        q_passive: Passive coordinates [m, rad].
    """
    qp = check_passive(robot, q_passive, limits=False)
    q = passive_configuration(robot, qp)
    frame = robot.passive.platform_frame
    with robot.scratch() as ws:
        pin.computeJointJacobians(ws.model, ws.data, q)
        pin.updateFramePlacements(ws.model, ws.data)
        J = pin.getFrameJacobian(ws.model, ws.data, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        Js = J[:, robot.passive.v_index].copy()
        oMf = ws.data.oMf
        P = oMf[frame].translation.copy()
        sockets = np.array([oMf[leg.socket_frame].translation for leg in robot.legs])
    d = sockets - robot.geometry.base_points  # the legs' B_i, stacked
    A = np.concatenate((d, cross_rows(sockets - P, d)), axis=1)
    B = np.linalg.norm(d, axis=1)
    J_parallel = A / B[:, None]
    return ParallelJacobians(
        A=A,
        B=B,
        J_parallel=J_parallel,
        Js=Js,
        J_rigid=J_parallel @ Js,
        axes=TWIST_AXES,
        joints=robot.passive_joints,
        legs=tuple(leg.name for leg in robot.legs),
    )


def direct_jacobian(robot: Robot, q_passive: Sequence[float] | np.ndarray) -> np.ndarray:
    r"""J_rigid by the direct route: row i is :math:`u_i^T J_{P_i}`.

    :math:`J_{P_i}` is the linear part of the frame Jacobian of
    ``closing_<leg>_2`` (``LOCAL_WORLD_ALIGNED``) with respect to the passive
    joints and :math:`u_i` the unit leg direction. Returns (m, n) [1 or m/rad].
    """
    qp = check_passive(robot, q_passive, limits=False)
    q = passive_configuration(robot, qp)
    rows = []
    with robot.scratch() as ws:
        pin.computeJointJacobians(ws.model, ws.data, q)
        pin.updateFramePlacements(ws.model, ws.data)
        for leg in robot.legs:
            Jp = pin.getFrameJacobian(
                ws.model, ws.data, leg.socket_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            )
            d = ws.data.oMf[leg.socket_frame].translation - leg.base_point
            rows.append((d / np.linalg.norm(d)) @ Jp[:3, list(robot.passive.idx_v)])
    return np.array(rows)


def constraint_jacobian(robot: Robot, q_passive: Sequence[float] | np.ndarray) -> np.ndarray:
    r"""J_rigid by the constraint route, from the loop-closure constraint Jacobian.

    With G the Jacobian of every point-anchor closure (3m × nv) at the full
    configuration from :func:`inverse_kinematics`, split into its passive
    columns :math:`G_p` and leg columns :math:`G_l`, the closures
    :math:`G_p \dot q_p + G_l \dot q_l = 0` give
    :math:`\dot q_l = -G_l^{-1} G_p \dot q_p`; J_rigid is the rows of the
    actuated joints. Each leg's block of :math:`G_l` is its own tip-frame
    Jacobian. Returns (m, n) [1 or m/rad].
    """
    pose = inverse_kinematics(robot, q_passive)
    blocks = []
    with robot.scratch() as ws:
        pin.computeJointJacobians(ws.model, ws.data, pose.q)
        for cm, cd in zip(ws.constraint_models, ws.constraint_datas):
            cm.calc(ws.model, ws.data, cd)  # the constraint frames at this configuration
            blocks.append(np.array(cm.jacobian(ws.model, ws.data, cd)))
    G = np.vstack(blocks)
    leg_v = [i for leg in robot.legs for i in leg.idx_v]
    dq_legs = -np.linalg.solve(G[:, leg_v], G[:, list(robot.passive.idx_v)])
    return dq_legs[2::3]
