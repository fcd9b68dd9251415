r"""The elastic closed chain under a load: potential energy, residual and tangent stiffness.

**Model.** Each actuated leg is a linear spring of stiffness :math:`k_i` about
its unloaded length :math:`\rho_i^0` (the length at the start pose
:math:`x_0`); the passive leg is rigid, or compliant with springs
:math:`K_s` on its virtual coordinates (see :mod:`upspu_pin.description.chains`).
With chain coordinates :math:`x` and a force :math:`F` at the platform centre
:math:`P`:

.. math::
    U(x) = \tfrac12 \sum_i k_i (\rho_i(x) - \rho_i^0)^2
         + \tfrac12 (x - x_0)^T K_s (x - x_0) - F \cdot P(x).

**The load.** The applied wrench :math:`w = (F, M)` is a *dead load*: constant
in the world frame, the force acting at the platform centre :math:`P`, the
moment a pure couple with world-fixed axes. Its virtual work is
:math:`\delta W = F\cdot\delta P + M\cdot\delta\theta`, with
:math:`\delta\theta` the platform's rotation increment in world axes, so the
generalised load is :math:`J_s(x)^T w`. A force at P is conservative
(potential :math:`-F\cdot P(x)`); a constant moment on a rotating body is not
(:math:`\delta\theta` is not the differential of any coordinate), so a moment
has no potential: equilibrium is defined by virtual work, and the tangent
stiffness is then not symmetric.

**Equilibrium and tangent.** With the actuator forces
:math:`\tau_i = k_i(\rho_i - \rho_i^0)` (positive in tension):

.. math::
    r(x) = J^T \tau + K_s (x - x_0) - J_s^T w = 0, \qquad
    K_t = \frac{\partial r}{\partial x}
        = J^T K_q J + \sum_i \tau_i \nabla^2\rho_i + K_s
          - \sum_c w_c \frac{\partial J_{s,c}}{\partial x},

:math:`J = \partial\rho/\partial x`. For a force alone, :math:`r = \nabla U`
and :math:`K_t = \nabla^2 U`. The last term is :math:`-F\cdot\nabla^2 P` for a
force; it vanishes in this family, whose prismatic passive joints come first
and whose platform centre is the first revolute joint's centre, so that
:math:`P(x)` is linear in :math:`x`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from upspu_pin.description.chains import Chain
from upspu_pin.mechanics.chain_kinematics import ChainKinematics, chain_kinematics
from upspu_pin.mechanics.small_linalg import contract


@dataclass(frozen=True)
class ElasticSystem:
    """The loaded elastic chain: everything the energy, residual and tangent need.

    Attributes:
        chain: The passive chain (rigid or compliant).
        x0: Unloaded chain coordinates [m, rad].
        rest_lengths: Unloaded leg lengths rho_i^0 [m].
        k: Actuator stiffness per leg [N/m].
        springs: Spring stiffness per chain coordinate [N/m, N·m/rad] (0 for
            the real passive coordinates).
        wrench: Applied wrench (F [N]; M [N·m]), world axes, at P, [linear; angular].
    """

    chain: Chain
    x0: np.ndarray
    rest_lengths: np.ndarray
    k: np.ndarray
    springs: np.ndarray
    wrench: np.ndarray

    @property
    def conservative(self) -> bool:
        """True when the load has a potential (no moment)."""
        return not np.any(self.wrench[3:])

    def scaled(self, fraction: float) -> ElasticSystem:
        """The same system with the load scaled by ``fraction``."""
        return ElasticSystem(self.chain, self.x0, self.rest_lengths, self.k, self.springs,
                             fraction * self.wrench)


def actuator_forces(system: ElasticSystem, kin: ChainKinematics) -> np.ndarray:
    """Actuator forces tau_i = k_i (rho_i - rho_i^0) [N], positive in tension."""
    tau: np.ndarray = system.k * (kin.lengths - system.rest_lengths)
    return tau


def potential_energy(system: ElasticSystem, x: np.ndarray) -> float:
    """U(x) [J]: springs minus the force's work. Only for a load without moment.

    Raises:
        ValueError: The load has a moment, which has no potential.
    """
    if not system.conservative:
        raise ValueError("a constant moment has no potential; use residual() and tangent()")
    kin = chain_kinematics(system.chain, x, hessians=False)
    stretch = kin.lengths - system.rest_lengths
    dx = x - system.x0
    return float(0.5 * stretch @ (system.k * stretch) + 0.5 * dx @ (system.springs * dx)
                 - system.wrench[:3] @ kin.position)


def residual(system: ElasticSystem, kin: ChainKinematics) -> np.ndarray:
    """r(x) = J^T tau + K_s (x - x_0) - J_s^T w [N, N·m], chain coordinates."""
    tau = actuator_forces(system, kin)
    r: np.ndarray = kin.J.T @ tau + system.springs * (kin.x - system.x0) - kin.Js.T @ system.wrench
    return r


def geometric_stiffness(system: ElasticSystem, kin: ChainKinematics) -> np.ndarray:
    """sum_i tau_i Hess(rho_i): the derivative of J^T contracted with tau (N, N)."""
    K: np.ndarray = contract(actuator_forces(system, kin), kin.H)
    return K


def load_stiffness(system: ElasticSystem, kin: ChainKinematics) -> np.ndarray:
    """-sum_c w_c dJs_c/dx: the load's own stiffness term (N, N); not symmetric with a moment."""
    K: np.ndarray = -contract(system.wrench, kin.Js_dx)
    return K


def tangent(system: ElasticSystem, kin: ChainKinematics) -> np.ndarray:
    """The tangent stiffness dr/dx (N, N), chain coordinates [N/m, N, N·m/rad]."""
    elastic = kin.J.T @ (system.k[:, None] * kin.J) + np.diag(system.springs)
    K: np.ndarray = elastic + geometric_stiffness(system, kin) + load_stiffness(system, kin)
    return K
