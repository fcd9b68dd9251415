r"""J_rigid on the fast path: one Pinocchio frame Jacobian and small-array numpy.

This computes the same :math:`J_{rigid} = B^{-1} A J_s` as
:func:`upspu_pin.kinematics.jacobians.parallel_jacobians` (the definition),
with the fewest numpy calls: the quadratic forms of
:attr:`upspu_pin.description.geometry.RobotGeometry.forms` are read from the
model once, when the robot is built, and a pose costs one Pinocchio frame
Jacobian, one frame placement and a handful of small products. The tests
check that both routes agree.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def rigid_jacobian(
    robot: Robot, q_passive: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """J_rigid, J_s, the leg lengths and the leg vectors at checked passive coordinates.

    Args:
        robot: The robot.
        q_passive: Passive coordinates [m, rad], already checked.

    Returns:
        ``(J, Js, lengths, vectors)``: J_rigid (m, n); J_s (6, n) in
        ``LOCAL_WORLD_ALIGNED`` at the platform centre, [linear; angular];
        leg lengths (m,) [m]; leg vectors d_i = P_i - B_i (m, 3) [m], world frame.
    """
    geom = robot.geometry
    passive = robot.passive
    with robot.scratch() as ws:
        q = ws.q
        q[passive.q_index] = q_passive
        J6 = pin.computeFrameJacobian(ws.model, ws.data, q, passive.platform_frame, _LWA)
        Js = J6[:, passive.v_index]
        g = pin.updateFramePlacement(ws.model, ws.data, passive.platform_frame).homogeneous.ravel()
    values = (geom.forms @ (g[:, None] * g).ravel()).reshape(-1, 7)  # vec(g g^T): the same products
    lengths = np.sqrt(values[:, 6])
    J = values[:, :6] @ Js
    J /= lengths[:, None]  # B^-1 A Js, eqs. 5 and 7 (in place: the numbers of (A Js) / rho)
    return J, Js, lengths, values[:, :3]
