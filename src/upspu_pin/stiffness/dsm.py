r"""The dexterous stiffness model (DSM), eq. 13 of the paper.

.. math:: K'_L = k' J_{rigid}^T J_{rigid}, \qquad
          k' = \frac{k}{\sum_i \sigma_i^2},

with :math:`\sigma_i` the singular values of :math:`J_{rigid}` (the paper's
:math:`\mathrm{svd}(J)^T \mathrm{svd}(J)`). With one k per leg,
:math:`K'_L = J^T K_q J / \sum_i \sigma_i^2`, so that always
:math:`K'_L \sum_i \sigma_i^2 = K_{TSM}`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.small_linalg import spd_inverse_from_factor
from upspu_pin.stiffness.checked_pose import checked_pose
from upspu_pin.stiffness.results import JointStiffness


def dexterous_stiffness(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
) -> JointStiffness:
    """The DSM at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        k: Actuator stiffness [N/m], one value or one per leg.

    Raises:
        SingularConfigurationError: J_rigid loses rank; carries sigma_min.
    """
    pose = checked_pose(robot, q, k)
    kq, J, sigma = pose.k, pose.jacobians.J_rigid, pose.sigma
    scale = 1.0 / float(sigma @ sigma)
    K = scale * (J.T @ (kq[:, None] * J))
    K = (K + K.T) / 2
    C = spd_inverse_from_factor(np.sqrt(kq * scale)[:, None] * J)  # = K'^-1
    return JointStiffness("DSM", K, C, robot.passive_joints, robot.passive.units, kq, scale)
