"""Loop-closure residuals, from Pinocchio's point-anchor constraint models."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError
from upspu_pin.kinematics.coordinates import real_vector


def closure_residuals(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Position errors of every loop closure at the full configuration ``q``.

    Args:
        robot: The robot.
        q: A full Pinocchio configuration (``ClosedChainPose.q``), finite.

    Returns:
        (m, 3) array: for each leg, Pinocchio's constraint position error
        between ``closing_<leg>_1`` and ``closing_<leg>_2`` [m].

    Raises:
        ConfigurationError: ``q`` is not a finite full configuration.
    """
    nq = robot.neutral_configuration.shape[0]
    expected = (
        f"a full configuration of {nq} finite values (ClosedChainPose.q); "
        f"passive coordinates alone ({robot.n} values) go to inverse_kinematics first"
    )
    qa = real_vector(q, nq, expected)
    if not np.isfinite(qa).all():
        raise ConfigurationError(q, expected)
    out = np.empty((robot.m, 3))
    with robot.scratch() as ws:
        pin.forwardKinematics(ws.model, ws.data, qa)
        for i, (cm, cd) in enumerate(zip(ws.constraint_models, ws.constraint_datas)):
            cm.calc(ws.model, ws.data, cd)
            out[i] = cd.constraint_position_error
    return out


def closure_residual(robot: Robot, q: np.ndarray) -> float:
    """The largest loop-closure position error at ``q`` [m]."""
    return float(np.linalg.norm(closure_residuals(robot, q), axis=1).max())
