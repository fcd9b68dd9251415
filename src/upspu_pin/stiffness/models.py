r"""All three of the paper's models at one pose, from one Jacobian evaluation.

This is the fast path. From :math:`J_{rigid} = U \Sigma V^T` (thin SVD):

* TSM: :math:`K = J^T K_q J`, :math:`C = K^{-1}`
  (:math:`= V \Sigma^{-2} V^T / k` for one k);
* KCM: :math:`C_c = J_s (J^T C_q^{-1} J)^{-1} J_s^T`, equal to eq. 12 (see
  :mod:`upspu_pin.stiffness.kcm`);
* DSM: :math:`K' = K / \sum \sigma_i^2`, :math:`C' = C \sum \sigma_i^2`.

The single-model functions (:func:`traditional_stiffness`,
:func:`kinetostatic_compliance`, :func:`dexterous_stiffness`) implement each
equation as the paper writes it; the tests check that both routes agree.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES
from upspu_pin.kinematics.rigid import rigid_jacobian
from upspu_pin.kinematics.validity import check_pose, check_regular
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K, per_leg
from upspu_pin.mechanics.small_linalg import spd_inverse_from_factor, thin_svd
from upspu_pin.stiffness.kcm import axis_permutation, reorder
from upspu_pin.stiffness.results import CartesianCompliance, JointStiffness, StiffnessModels

#: The names of the models :func:`stiffness_models` computes (its result's fields).
MODEL_NAMES: tuple[str, ...] = ("tsm", "kcm", "dsm")


def stiffness_models(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
    c: float | Sequence[float] = DEFAULT_C,
    order: str = "pinocchio",
) -> StiffnessModels:
    """TSM, KCM and DSM at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad], in ``robot.passive_joints`` order.
        k: Actuator stiffness for TSM and DSM [N/m], one value or one per leg.
        c: Actuator compliance for KCM [m/N], one value or one per leg.
        order: Axis order of the KCM: ``"pinocchio"`` or ``"paper"``.

    Raises:
        ConfigurationError: Malformed coordinates.
        JointLimitError: A coordinate is outside its joint limits.
        UnreachablePoseError: A leg would leave its stroke or its U limits.
        SingularConfigurationError: J_rigid loses rank; carries sigma_min.
    """
    perm = axis_permutation(order)
    qp = check_passive(robot, q, limits=False)  # the limits: check_pose below
    m = robot.m
    kq = per_leg("k", k, m)
    cq = per_leg("c", c, m)
    J, Js, lengths, vectors = rigid_jacobian(robot, qp)
    check_pose(robot, qp, lengths=lengths, leg_vectors=vectors)
    _, sigma, Vt = thin_svd(J)
    check_regular(sigma)
    # In-place products below are the numbers of the plain expressions, without their temporaries.
    JtJ_inv = (Vt.T / (sigma * sigma)) @ Vt  # (J^T J)^-1 = V Sigma^-2 V^T
    if isinstance(k, (int, float)):
        K = J.T @ J
        K *= float(k)
        C = JtJ_inv / float(k)
    else:
        K = J.T @ (kq[:, None] * J)
        C = spd_inverse_from_factor(np.sqrt(kq)[:, None] * J)
    if isinstance(c, (int, float)):
        C_joint = JtJ_inv
        C_joint *= float(c)  # JtJ_inv is not used after this
    else:
        C_joint = spd_inverse_from_factor(J / np.sqrt(cq)[:, None])
    Cc = Js @ C_joint @ Js.T
    total = float(sigma @ sigma)
    kcm = CartesianCompliance(Cc, TWIST_AXES, CARTESIAN_FRAME, "pinocchio", cq)
    axes, units = robot.passive.joints, robot.passive.units
    return StiffnessModels(
        qp,
        lengths,
        J,
        sigma,
        JointStiffness("TSM", K, C, axes, units, kq),
        kcm if order == "pinocchio" else reorder(kcm, order, perm),
        JointStiffness("DSM", K / total, C * total, axes, units, kq, 1.0 / total),
    )
