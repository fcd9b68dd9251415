"""The checked pose that the per-pose models start from: the pose, k per leg, the Jacobians, sigma.

The TSM, the DSM and the KSM each read the same things first, in the same order: the
passive coordinates (their shape), the actuator stiffness per leg, the paper's Jacobians,
the validity rule at the pose (limits, strokes, U limits) and the rank of J_rigid.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.jacobians import ParallelJacobians, parallel_jacobians
from upspu_pin.kinematics.validity import check_pose, check_regular
from upspu_pin.mechanics.actuators import per_leg


class CheckedPose(NamedTuple):
    """A valid, regular pose.

    Attributes:
        q: (n,) passive coordinates [m, rad].
        k: (m,) actuator stiffness per leg [N/m].
        jacobians: The paper's Jacobians at ``q`` (``J_rigid``, ``Js``, ...).
        sigma: Singular values of J_rigid, largest first.
    """

    q: np.ndarray
    k: np.ndarray
    jacobians: ParallelJacobians
    sigma: np.ndarray


def checked_pose(robot: Robot, q: Sequence[float] | np.ndarray, k: float | Sequence[float]) -> CheckedPose:
    """``q`` checked by the validity rule, with k per leg, the Jacobians and sigma of J_rigid.

    Raises:
        ConfigurationError: Malformed coordinates.
        ParameterError: A bad ``k``.
        JointLimitError, UnreachablePoseError: The pose is outside the limits, strokes or U limits.
        SingularConfigurationError: J_rigid loses rank; carries sigma_min.
    """
    qp = check_passive(robot, q, limits=False)  # the limits: check_pose below
    kq = per_leg("k", k, robot.m)
    jac = parallel_jacobians(robot, qp)
    check_pose(robot, qp, lengths=jac.B, leg_vectors=jac.A[:, :3])
    sigma = np.linalg.svd(jac.J_rigid, compute_uv=False)
    check_regular(sigma)
    return CheckedPose(qp, kq, jac, sigma)
