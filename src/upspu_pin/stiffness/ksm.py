r"""The kinetostatic stiffness model (KSM): Zhang's model with a compliant passive leg.

The paper's KCM takes the central passive leg as rigid, so its 6 × 6
Cartesian compliance has rank n. Here the passive leg gets a finite stiffness
in the 6 − n directions it constrains (for PU: lateral translation in x and y
and torsion about z; see :mod:`upspu_pin.description.chains` for the virtual
joints and :class:`~upspu_pin.mechanics.passive_leg.PassiveLegStiffness` for the
parameters and defaults). With the compliant chain's Jacobian
:math:`J_x` (6 × 6, platform twist per chain rate, invertible at regular
poses) and the spring stiffness :math:`K_s` of its virtual coordinates:

.. math::
    K_{KSM} = J_{parallel}^T K_q J_{parallel}
            + \underbrace{J_x^{-T} K_s J_x^{-1}}_{K_{passive}},
    \qquad C_{KSM} = K_{KSM}^{-1},

a full-rank 6 × 6 stiffness in ``LOCAL_WORLD_ALIGNED`` at the platform centre,
[linear; angular], with :math:`J_{parallel} = B^{-1} A` the paper's eq. 5
(m × 6) and :math:`K_q = \mathrm{diag}(k_i)`. As :math:`K_s \to \infty`,
:math:`C_{KSM} \to` the KCM with :math:`c_i = 1/k_i`, the error falling as
:math:`1/K_s`. This is the zero-load linearisation of the nonlinear statics
with the compliant passive leg (:func:`upspu_pin.statics.loaded_equilibrium`
with ``passive=...``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, PrecisionError
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.chain_kinematics import chain_kinematics
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness, spring_stiffness
from upspu_pin.mechanics.small_linalg import symmetrize
from upspu_pin.stiffness.checked_pose import checked_pose

#: The default passive-leg stiffness (1e6 N/m lateral, 1e4 N·m/rad torsion).
DEFAULT_PASSIVE = PassiveLegStiffness()


@dataclass(frozen=True)
class KinetostaticStiffness:
    """The KSM at one pose: a full-rank 6 × 6 Cartesian stiffness and compliance.

    Attributes:
        K: (6, 6) stiffness [N/m, N, N·m/rad], rows and columns ``axes``.
        C: (6, 6) compliance, the inverse of K.
        K_actuators: (6, 6) J_parallel^T K_q J_parallel, the legs' part (rank min(m, 6)).
        K_passive: (6, 6) the passive leg's part (rank 6 - n).
        axes: Row labels, [linear; angular].
        frame: ``LOCAL_WORLD_ALIGNED`` at the platform centre.
        k: Actuator stiffness per leg [N/m].
        passive: The passive leg's stiffness parameters.
        virtual_coordinates: The passive leg's compliant directions (virtual joints).
    """

    K: np.ndarray
    C: np.ndarray
    K_actuators: np.ndarray
    K_passive: np.ndarray
    axes: tuple[str, ...]
    frame: str
    k: np.ndarray
    passive: PassiveLegStiffness
    virtual_coordinates: tuple[str, ...]

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data: matrices, their axes and the parameters."""
        return {
            "K": self.K.tolist(), "C": self.C.tolist(), "K_passive": self.K_passive.tolist(),
            "axes": list(self.axes), "frame": self.frame, "k": self.k.tolist(),
            "passive_stiffness": self.passive.as_dict(),
            "virtual_coordinates": list(self.virtual_coordinates),
        }


def kinetostatic_stiffness(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
    passive: PassiveLegStiffness = DEFAULT_PASSIVE,
) -> KinetostaticStiffness:
    """The KSM at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        k: Actuator stiffness [N/m], one value or one per leg.
        passive: The passive leg's stiffness in its constrained directions.

    Raises:
        JointLimitError: ``q`` is outside the passive joint limits.
        UnreachablePoseError: A leg is outside its stroke.
        SingularConfigurationError: J_rigid loses rank; carries sigma_min.
        ParameterError: The actuator and passive-leg stiffnesses are too far
            apart for K to be resolved in double precision.
        PrecisionError: The pose is regular but so near a singularity that K
            cannot be resolved (it carries the condition number of J).
    """
    qp, kq, jac, sigma = checked_pose(robot, q, k)
    chain = robot.chain(compliant=True)
    kin = chain_kinematics(chain, chain.coordinates_from(qp), hessians=False)
    Jx_inv = np.linalg.inv(kin.Js)
    K_act = jac.J_parallel.T @ (kq[:, None] * jac.J_parallel)
    K_pas = Jx_inv.T @ (spring_stiffness(chain, passive)[:, None] * Jx_inv)
    K = symmetrize(K_act + K_pas)
    eig = np.linalg.eigvalsh(K)
    if not eig[0] > 1e-12 * eig[-1]:
        # K_act + K_pas is positive definite in exact arithmetic once J is
        # regular; numerically it fails when the pose is near a singularity
        # (K_act's spread is cond(J)^2) or when the two stiffness scales differ
        # by more than double precision resolves.
        condition = float(sigma[0] / sigma[-1])
        if condition**2 > 1e10:
            raise PrecisionError("KSM", (float(eig[0]), float(eig[-1])), condition)
        raise ParameterError(
            "k", k, f"actuator and passive-leg stiffnesses within about 1e12 of each other "
            f"(the 6 x 6 KSM stiffness has eigenvalues from {eig[0]:.3e} to {eig[-1]:.3e})",
        )
    return KinetostaticStiffness(
        K=K, C=symmetrize(np.linalg.inv(K)), K_actuators=symmetrize(K_act), K_passive=symmetrize(K_pas),
        axes=TWIST_AXES, frame=CARTESIAN_FRAME, k=kq, passive=passive,
        virtual_coordinates=tuple(chain.coordinates[i] for i in chain.virtual.tolist()),
    )


def ksm_compliance(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
    passive: PassiveLegStiffness = DEFAULT_PASSIVE,
) -> np.ndarray:
    """The KSM's 6 × 6 Cartesian compliance (for ellipsoids).

    Returns:
        (6, 6) C [m/N, rad/(N·m)], ``LOCAL_WORLD_ALIGNED`` at the platform
        centre, [linear; angular]; full rank.
    """
    C: np.ndarray = kinetostatic_stiffness(robot, q, k=k, passive=passive).C
    return C
