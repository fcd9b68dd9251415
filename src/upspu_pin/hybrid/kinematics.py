r"""Kinematics of the hybrid machine in its independent coordinates.

The independent coordinates are :math:`x = (q, \theta)`: the parallel
module's passive coordinates q, then the arm's joint values
:math:`\theta` (:attr:`HybridRobot.coordinates`). The legs follow from q by
the parallel module's inverse kinematics; the tool tip depends on q and
:math:`\theta` only (the arm sits on the platform, which the passive chain
carries), so its frame Jacobian's passive and arm columns are its Jacobian
with respect to x.

Conventions: twists [linear; angular], ``LOCAL_WORLD_ALIGNED`` at the tool
tip (axes of the world, origin at the tool tip).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.axes import resolve_axis
from upspu_pin.errors import ConfigurationError, JointLimitError, ParameterError, UnknownNameError
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.kinematics.coordinates import real_vector
from upspu_pin.kinematics.inverse import inverse_kinematics
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.kinematics.validity import outside
from upspu_pin.mechanics.chain_kinematics import kinematic_hessian

#: Frame of every tool-tip quantity.
TOOL_FRAME = "LOCAL_WORLD_ALIGNED at the tool tip"
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class HybridPose:
    """A full configuration of the hybrid machine.

    Attributes:
        q_passive: Passive coordinates [m, rad].
        arm_q: Arm joint values [rad or m].
        q: The combined model's configuration (legs from inverse kinematics).
        leg_lengths: Leg lengths [m], in leg order.
        coordinates: Names of the independent coordinates.
    """

    q_passive: np.ndarray
    arm_q: np.ndarray
    q: np.ndarray
    leg_lengths: np.ndarray
    coordinates: tuple[str, ...]


@dataclass(frozen=True)
class ToolJacobian:
    """The tool tip's Jacobian with respect to the independent coordinates.

    Attributes:
        J: (6, n) tool twist per coordinate rate, rows ``axes``, columns ``coordinates``.
        J_passive: (6, n_passive) its passive columns.
        J_arm: (6, n_arm) its arm columns.
        tool_position: The tool tip in the world [m].
        platform_position: The platform centre in the world [m].
        axes: Row labels, [linear; angular].
        coordinates: Column labels.
        frame: The frame of the twist.
    """

    J: np.ndarray
    J_passive: np.ndarray
    J_arm: np.ndarray
    tool_position: np.ndarray
    platform_position: np.ndarray
    axes: tuple[str, ...]
    coordinates: tuple[str, ...]
    frame: str = TOOL_FRAME


@dataclass(frozen=True)
class ToolKinematics:
    """Tool-tip kinematics at coordinates x, without the validity checks (for solvers).

    Attributes:
        x: The independent coordinates.
        position: Tool tip [m], world frame.
        rotation: Tool rotation (3, 3), tool to world.
        J: (6, n) Jacobian, ``LOCAL_WORLD_ALIGNED`` at the tool tip.
        J_dx: (6, n, n) its derivative, ``J_dx[:, a, b]`` = d J[:, a] / d x_b (zeros without hessians).
        platform_position: The platform centre [m], world frame.
    """

    x: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    J: np.ndarray
    J_dx: np.ndarray
    platform_position: np.ndarray


def check_arm(hybrid: HybridRobot, arm_q: Sequence[float] | np.ndarray) -> np.ndarray:
    """``arm_q`` as a new float array, checked: count, finiteness, joint limits.

    Raises:
        ConfigurationError: Not one real number per arm joint, or NaN/infinite.
        JointLimitError: The first arm joint value outside its limits.
    """
    names = ", ".join(f"{j} [{u}]" for j, u in zip(hybrid.arm_joints, hybrid.arm_units))
    expected = f"{hybrid.n_arm} real arm joint values ({names}), all finite"
    arr = real_vector(arm_q, hybrid.n_arm, expected)
    if not np.isfinite(arr).all():
        raise ConfigurationError(arm_q, expected)
    bad = outside(arr, hybrid.arm_lower, hybrid.arm_upper)
    if bad.any():
        i = int(np.argmax(bad))
        raise JointLimitError(hybrid.arm_joints[i], float(arr[i]), float(hybrid.arm_lower[i]),
                              float(hybrid.arm_upper[i]))
    return arr


def hybrid_configuration(
    hybrid: HybridRobot, q_passive: Sequence[float] | np.ndarray, arm_q: Sequence[float] | np.ndarray
) -> HybridPose:
    """The full configuration from passive coordinates and arm joint values.

    Args:
        hybrid: The machine.
        q_passive: Passive coordinates [m, rad].
        arm_q: Arm joint values [rad or m], ``hybrid.arm_joints`` order.

    Raises:
        ConfigurationError, JointLimitError: Malformed or out-of-limit values.
        UnreachablePoseError: A leg cannot reach (the parallel module's validity rule).
    """
    pose = inverse_kinematics(hybrid.parallel, q_passive)
    theta = check_arm(hybrid, arm_q)
    q = hybrid.combined_configuration(pose.q, theta)
    return HybridPose(pose.q_passive, theta, q, pose.leg_lengths, hybrid.coordinates)


def tool_pose(
    hybrid: HybridRobot, q_passive: Sequence[float] | np.ndarray, arm_q: Sequence[float] | np.ndarray
) -> pin.SE3:
    """The tool tip's placement in the world (a new ``pinocchio.SE3``).

    Raises:
        The errors of :func:`hybrid_configuration`.
    """
    pose = hybrid_configuration(hybrid, q_passive, arm_q)
    with hybrid.scratch() as ws:
        pin.forwardKinematics(ws.model, ws.data, pose.q)
        return pin.SE3(pin.updateFramePlacement(ws.model, ws.data, hybrid.tool_frame))


def tool_jacobian(
    hybrid: HybridRobot, q_passive: Sequence[float] | np.ndarray, arm_q: Sequence[float] | np.ndarray
) -> ToolJacobian:
    """The tool tip's Jacobian with respect to (passive, arm) coordinates.

    Returns:
        J (6, n), ``LOCAL_WORLD_ALIGNED`` at the tool tip, [linear; angular].

    Raises:
        The errors of :func:`hybrid_configuration`.
    """
    pose = hybrid_configuration(hybrid, q_passive, arm_q)
    platform = hybrid.parallel.passive.platform_frame
    columns = list(hybrid.passive_idx_v) + list(hybrid.arm_idx_v)
    with hybrid.scratch() as ws:
        pin.computeJointJacobians(ws.model, ws.data, pose.q)
        pin.updateFramePlacements(ws.model, ws.data)
        J = pin.getFrameJacobian(ws.model, ws.data, hybrid.tool_frame, _LWA)[:, columns].copy()
        tool = ws.data.oMf[hybrid.tool_frame].translation.copy()
        P = ws.data.oMf[platform].translation.copy()
    n_p = hybrid.parallel.n
    return ToolJacobian(J, J[:, :n_p].copy(), J[:, n_p:].copy(), tool, P, TWIST_AXES, hybrid.coordinates)


def tool_kinematics(hybrid: HybridRobot, x: np.ndarray, *, hessians: bool = True) -> ToolKinematics:
    """Tool-tip placement, Jacobian and (optionally) its derivative at coordinates x.

    No validity check: for solvers that step through x. The legs are left at
    zero, which the tool does not depend on.
    """
    n_p = hybrid.parallel.n
    columns = list(hybrid.passive_idx_v) + list(hybrid.arm_idx_v)
    with hybrid.scratch() as ws:
        q = ws.q
        q[list(hybrid.passive_idx_q)] = x[:n_p]
        q[list(hybrid.arm_idx_q)] = x[n_p:]
        pin.computeJointJacobians(ws.model, ws.data, q)
        pin.updateFramePlacements(ws.model, ws.data)
        J = pin.getFrameJacobian(ws.model, ws.data, hybrid.tool_frame, _LWA)[:, columns].copy()
        if hessians:
            pin.computeJointKinematicHessians(ws.model, ws.data, q)
            H = kinematic_hessian(ws.model, ws.data, hybrid.tool_frame)[:, columns][:, :, columns]
        else:
            H = np.zeros((6, hybrid.n, hybrid.n))
        oMt = ws.data.oMf[hybrid.tool_frame]
        P = ws.data.oMf[hybrid.parallel.passive.platform_frame].translation.copy()
        return ToolKinematics(np.array(x, dtype=float), oMt.translation.copy(), oMt.rotation.copy(), J, H, P)


def resolve_coordinate(hybrid: HybridRobot, name: str) -> str:
    """The coordinate of ``hybrid.coordinates`` that ``name`` means.

    Raises:
        UnknownNameError: Neither a passive joint or alias nor an arm joint (lists the names).
        ParameterError: A name that both a passive alias and an arm joint answer
            to, or an alias of several passive joints.
    """
    arm = {j.lower(): j for j in hybrid.arm_joints}.get(name.strip().lower())
    try:
        passive = resolve_axis(hybrid.parallel, name)
    except UnknownNameError as exc:
        if arm is None:
            raise UnknownNameError("hybrid coordinate", name, (*exc.choices, *hybrid.arm_joints)) from None
        return arm
    if arm is not None:
        raise ParameterError("axis", name, f"one of {passive}, {arm} ({name} names a passive "
                             "coordinate and an arm joint; use the joint name)")
    return passive
