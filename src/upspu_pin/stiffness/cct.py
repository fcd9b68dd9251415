r"""The conservative congruence transformation (CCT): stiffness under load.

The TSM :math:`J^T K_q J` ignores that the Jacobian turns as the structure
deflects. Under a load the actuators carry forces :math:`\tau` and the
derivative of :math:`J^T` contracted with them adds a geometric stiffness
(Chen and Kao's CCT, in passive coordinates):

.. math::
    K_{CCT} = J^T K_q J + K_g, \qquad
    K_g = \sum_i \tau_i \nabla^2 \rho_i = \frac{\partial J^T}{\partial q}\,\tau,

with :math:`J = \partial\rho/\partial q` (the paper's :math:`J_{rigid}`),
:math:`\nabla^2\rho_i` from Pinocchio's kinematic Hessians
(:func:`upspu_pin.mechanics.chain_kinematics.kinematic_hessian`) and :math:`\tau` (positive in tension)
balancing the applied wrench :math:`w`: :math:`J^T \tau = J_s^T w`.
With m = n legs :math:`\tau` is unique; with m > n (4ups_pu) statics alone do
not fix it, and unless given, :math:`\tau = K_q J (J^T K_q J)^{-1} J_s^T w`
is used: the distribution of a load applied to the unloaded structure.

**Relation to the energy.** For a force F at the platform centre the
Hessian of the potential energy (:mod:`upspu_pin.statics.energy`) is
:math:`K_{CCT} - F\cdot\nabla^2 P`. In this family P(q) is linear in q
(prismatic passive joints first, platform centre at the first revolute
joint's centre), so at the loaded equilibrium, with the actuator forces of
that equilibrium, :math:`K_{CCT}` *equals* the energy Hessian; the load term
is reported as ``K_load`` (zero there, not zero for a moment). At zero load
:math:`K_{CCT}` is the TSM.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.validity import check_pose, check_regular
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.mechanics.chain_kinematics import chain_kinematics
from upspu_pin.mechanics.congruence import check_stable, load_distribution
from upspu_pin.mechanics.loads import applied_wrench
from upspu_pin.mechanics.small_linalg import contract, symmetrize


@dataclass(frozen=True)
class CongruenceStiffness:
    """The CCT stiffness at one pose and load, in passive coordinates.

    Attributes:
        K: (n, n) K_CCT = K_elastic + K_g [N/m, N, N·m/rad], rows ``axes``.
        C: (n, n) its inverse.
        K_elastic: (n, n) J^T K_q J (the TSM at this pose).
        K_g: (n, n) the geometric stiffness sum_i tau_i Hess(rho_i).
        K_load: (n, n) -sum_c w_c dJs_c/dq, the load's own term: K + K_load
            is the full tangent stiffness (zero for a force in this family).
        C_cartesian: (6, 6) Js C Js^T, ``LOCAL_WORLD_ALIGNED`` at the platform centre.
        actuator_forces: tau [N], positive in tension.
        wrench: The applied wrench [N, N·m], [F; M], world axes.
        axes: The passive coordinates' names.
        units: Their units.
        k: Actuator stiffness per leg [N/m].
    """

    K: np.ndarray
    C: np.ndarray
    K_elastic: np.ndarray
    K_g: np.ndarray
    K_load: np.ndarray
    C_cartesian: np.ndarray
    actuator_forces: np.ndarray
    wrench: np.ndarray
    axes: tuple[str, ...]
    units: tuple[str, ...]
    k: np.ndarray

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data: matrices, their axes and the parameters."""
        return {
            "K": self.K.tolist(), "C": self.C.tolist(), "K_g": self.K_g.tolist(),
            "K_load": self.K_load.tolist(), "axes": list(self.axes),
            "C_cartesian": self.C_cartesian.tolist(),
            "actuator_forces": self.actuator_forces.tolist(), "wrench": self.wrench.tolist(),
            "k": self.k.tolist(),
        }


def congruence_stiffness(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    force: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    moment: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    k: float | Sequence[float] = DEFAULT_K,
    actuator_forces: Sequence[float] | np.ndarray | None = None,
) -> CongruenceStiffness:
    """K_CCT at passive coordinates ``q`` under the wrench (force, moment).

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad] (for the comparison with the energy
            Hessian: the loaded equilibrium's ``q_loaded``).
        force: Force at the platform centre [N], world axes.
        moment: Moment [N·m], world axes.
        k: Actuator stiffness [N/m], one value or one per leg.
        actuator_forces: The actuator forces tau [N]; computed from the
            wrench if omitted (see the module for m > n).

    Raises:
        SingularConfigurationError: J loses rank; carries sigma_min.
        ParameterError: ``actuator_forces`` has the wrong size.
        LoadCapacityError: K_CCT is not positive definite under this load
            (``reason="unstable"``; ``value`` is its smallest eigenvalue).
    """
    qp = check_passive(robot, q, limits=False)  # the limits: check_pose below
    kq = per_leg("k", k, robot.m)
    wrench = applied_wrench(force, moment)
    kin = chain_kinematics(robot.chain(), qp)
    check_pose(robot, qp, lengths=kin.lengths, leg_vectors=kin.vectors)
    check_regular(np.linalg.svd(kin.J, compute_uv=False))
    K_el = kin.J.T @ (kq[:, None] * kin.J)
    if actuator_forces is None:
        tau = load_distribution(kin.J, kq, kin.Js.T @ wrench)
    else:
        tau = np.asarray(actuator_forces, dtype=float)
        if tau.shape != (robot.m,) or not np.isfinite(tau).all():
            raise ParameterError("actuator_forces", actuator_forces, f"{robot.m} finite forces [N]")
    K_g = contract(tau, kin.H)
    K_load = -contract(wrench, kin.Js_dx)
    K = symmetrize(K_el + K_g)
    check_stable(K)
    C = symmetrize(np.linalg.inv(K))
    return CongruenceStiffness(
        K=K, C=C, K_elastic=symmetrize(K_el), K_g=symmetrize(K_g), K_load=K_load,
        C_cartesian=symmetrize(kin.Js @ C @ kin.Js.T), actuator_forces=tau, wrench=wrench,
        axes=robot.passive_joints, units=robot.passive.units, k=kq,
    )
