r"""The traditional stiffness model (TSM), eqs. 8–9 of the paper.

.. math:: K = J_{rigid}^T K_q J_{rigid}, \qquad K_q = \mathrm{diag}(k_i),

in passive coordinates (n × n); :math:`C = K^{-1}`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.small_linalg import spd_inverse_from_factor
from upspu_pin.stiffness.checked_pose import checked_pose
from upspu_pin.stiffness.results import JointStiffness


def traditional_stiffness(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
) -> JointStiffness:
    """The TSM at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        k: Actuator stiffness [N/m], one value or one per leg.

    Raises:
        SingularConfigurationError: J_rigid loses rank; carries sigma_min.
    """
    pose = checked_pose(robot, q, k)
    kq, J = pose.k, pose.jacobians.J_rigid
    K = J.T @ (kq[:, None] * J)
    K = (K + K.T) / 2
    C = spd_inverse_from_factor(np.sqrt(kq)[:, None] * J)  # = K^-1, without squaring cond(J)
    return JointStiffness("TSM", K, C, robot.passive_joints, robot.passive.units, kq)
