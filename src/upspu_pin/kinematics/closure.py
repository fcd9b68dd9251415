"""Loop-closure residuals, from Pinocchio's point-anchor constraint models."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot


def closure_residuals(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Position errors of every loop closure at the full configuration ``q``.

    Args:
        robot: The robot.
        q: A full Pinocchio configuration (``ClosedChainPose.q``).

    Returns:
        (m, 3) array: for each leg, Pinocchio's constraint position error
        between ``closing_<leg>_1`` and ``closing_<leg>_2`` [m].
    """
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    out = np.empty((robot.m, 3))
    for i, (cm, cd) in enumerate(zip(robot.constraint_models, robot.constraint_datas)):
        cm.calc(model, data, cd)
        out[i] = cd.constraint_position_error
    return out


def closure_residual(robot: Robot, q: np.ndarray) -> float:
    """The largest loop-closure position error at ``q`` [m]."""
    return float(np.linalg.norm(closure_residuals(robot, q), axis=1).max())
