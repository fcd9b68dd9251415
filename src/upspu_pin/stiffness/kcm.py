r"""Zhang's kinetostatic compliance model (KCM), eq. 12 of the paper.

With a rigid passive leg and actuator compliances :math:`C = \mathrm{diag}(c_i)`,
for m = n legs (eq. 12, literally):

.. math:: C_c = J_s (A J_s)^{-1} B C B^T (A J_s)^{-T} J_s^T .

**Redundant actuation (m > n).** :math:`A J_s` is then m × n and has no
inverse. The principle of virtual work still gives the statics,
:math:`(A J_s)^T B^{-T} \tau = J_s^T w`, which no longer fixes the m actuator
forces :math:`\tau`; compatibility does: the leg deflections
:math:`\Delta\rho = C \tau` must come from one passive deflection,
:math:`\Delta\rho = B^{-1} A J_s \Delta\theta`. Eliminating :math:`\tau` gives

.. math:: C_c = J_s \left[(A J_s)^T (B C B^T)^{-1} (A J_s)\right]^{-1} J_s^T,

which equals eq. 12 when m = n. In both cases
:math:`C_c = J_s C_{TSM} J_s^T` with :math:`k_i = 1/c_i`.

The result is expressed in ``LOCAL_WORLD_ALIGNED`` at the platform centre,
in Pinocchio's [linear; angular] order by default. ``order="paper"`` returns
the rows and columns in the order the paper prints them, (theta_y, theta_x,
theta_z, x, y, z); the paper labels them (theta_x, theta_y, theta_z, x, y, z).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import UnknownNameError
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES, parallel_jacobians
from upspu_pin.kinematics.validity import check_pose, check_regular
from upspu_pin.mechanics.actuators import DEFAULT_C, per_leg
from upspu_pin.stiffness.results import CartesianCompliance

#: Permutations of the 6 Cartesian axes, from Pinocchio's order.
AXIS_ORDERS: dict[str, tuple[int, ...]] = {
    "pinocchio": (0, 1, 2, 3, 4, 5),
    "paper": (4, 3, 5, 0, 1, 2),
}


def kinetostatic_compliance(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    c: float | Sequence[float] = DEFAULT_C,
    order: str = "pinocchio",
) -> CartesianCompliance:
    """The KCM at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        c: Actuator compliance [m/N], one value or one per leg.
        order: ``"pinocchio"`` ([linear; angular]) or ``"paper"``.

    Raises:
        SingularConfigurationError: J_rigid loses rank; carries sigma_min.
        UnknownNameError: ``order`` is not a known order.
    """
    perm = axis_permutation(order)
    qp = check_passive(robot, q, limits=False)  # the limits: check_pose below
    cq = per_leg("c", c, robot.m)
    jac = parallel_jacobians(robot, qp)
    check_pose(robot, qp, lengths=jac.B, leg_vectors=jac.A[:, :3])
    check_regular(np.linalg.svd(jac.J_rigid, compute_uv=False))
    AJs = jac.A @ jac.Js
    BCBt = np.diag(jac.B * cq * jac.B)
    if robot.m == robot.n:
        AJs_inv = np.linalg.inv(AJs)
        Cc = jac.Js @ AJs_inv @ BCBt @ AJs_inv.T @ jac.Js.T
    else:
        inner = AJs.T @ np.linalg.solve(BCBt, AJs)
        Cc = jac.Js @ np.linalg.solve(inner, jac.Js.T)
    Cc = (Cc + Cc.T) / 2
    return reorder(CartesianCompliance(Cc, TWIST_AXES, CARTESIAN_FRAME, "pinocchio", cq), order, perm)


def axis_permutation(order: str) -> tuple[int, ...]:
    """The permutation of Pinocchio's axes for ``order``.

    Raises:
        UnknownNameError: ``order`` is not in :data:`AXIS_ORDERS`.
    """
    try:
        return AXIS_ORDERS[order]
    except KeyError:
        raise UnknownNameError("axis order", order, tuple(AXIS_ORDERS)) from None


def reorder(kcm: CartesianCompliance, order: str, perm: tuple[int, ...]) -> CartesianCompliance:
    """Return ``kcm`` (in Pinocchio order) with its axes permuted by ``perm``."""
    if order == "pinocchio":
        return kcm
    p = list(perm)
    return CartesianCompliance(
        kcm.C[np.ix_(p, p)], tuple(TWIST_AXES[i] for i in p), kcm.frame, order, kcm.c
    )
