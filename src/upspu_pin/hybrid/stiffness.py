r"""Stiffness at the tool tip: the parallel module and the arm in series.

**Linear compliance.** A wrench w at the tool tip T reaches the platform
unchanged (rigid links); the platform deflects by the parallel module's
Cartesian compliance :math:`C_P` (the KCM, at the platform centre P), which
carries to the tool tip by the adjoint of the lever :math:`r = T - P`,

.. math::
    \mathrm{Ad} = \begin{bmatrix} I & -[r]_\times \\ 0 & I \end{bmatrix}, \qquad
    \begin{bmatrix} v_T \\ \omega \end{bmatrix} = \mathrm{Ad}
    \begin{bmatrix} v_P \\ \omega \end{bmatrix},

and the arm's joints deflect by their compliance mapped through the arm's
Jacobian :math:`J_a` (tool columns of the arm joints). In series:

.. math::
    C_T = \mathrm{Ad}\, C_P\, \mathrm{Ad}^T + J_a K_a^{-1} J_a^T
        = J_T \begin{bmatrix} C_{TSM} & 0 \\ 0 & K_a^{-1}\end{bmatrix} J_T^T,

the second form because :math:`C_P = J_s C_{TSM} J_s^T` and
:math:`\mathrm{Ad}\, J_s` is the passive block of the tool Jacobian
:math:`J_T` (:mod:`upspu_pin.hybrid.kinematics`). All 6 × 6 matrices are
``LOCAL_WORLD_ALIGNED`` at the tool tip, [linear; angular]. :math:`C_T` has
rank at most n (passive + arm coordinates): a 5-axis machine is rigid in one
direction at the tool.

**Flexible links (VJM).** With ``links``, :math:`C_P` is the VJM's Cartesian
compliance (:func:`upspu_pin.virtual_joint_stiffness`, rigid passive leg)
and the passive block of ``K`` its stiffness: each U-P-S leg is a two-force
member, so this is the rigid-link model with the legs' series stiffness
:math:`1/k_{eff} = 1/k + L_h/EA + L_r/EA` (``effective_k``).

**Under load (CCT).** :math:`K_{CCT}` in (passive, arm) coordinates is the
tangent stiffness of :mod:`upspu_pin.hybrid.statics` with the actuator forces
and joint torques that balance the tool load at the given pose; at the loaded
equilibrium, for a force, it is the Hessian of the potential energy.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.hybrid.kinematics import TOOL_FRAME, check_arm, hybrid_configuration, tool_kinematics
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.statics import leg_kinematics, tangent_stiffness
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.kinematics.validity import check_regular
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.mechanics.congruence import check_stable, load_distribution
from upspu_pin.mechanics.loads import applied_wrench
from upspu_pin.mechanics.small_linalg import symmetrize
from upspu_pin.stiffness.models import stiffness_models
from upspu_pin.stiffness.vjm import LinkStiffness, virtual_joint_stiffness


@dataclass(frozen=True)
class ToolCompliance:
    """The linear compliance at the tool tip, and its two parts.

    Attributes:
        C: (6, 6) C_parallel + C_arm [m/N, 1/N, rad/(N·m)], rows ``axes``.
        C_parallel: (6, 6) the parallel module's part, Ad C_platform Ad^T.
        C_arm: (6, 6) the arm joints' part, J_a K_a^-1 J_a^T.
        C_platform: (6, 6) the parallel module's KCM at the platform centre
            (``LOCAL_WORLD_ALIGNED`` at P).
        adjoint: (6, 6) platform-centre twist to tool-tip twist.
        K: (n, n) stiffness in (passive, arm) coordinates: diag(K_TSM, K_a).
        J: (6, n) the tool Jacobian.
        axes: Labels of the Cartesian rows, [linear; angular].
        coordinates: Labels of ``K``'s rows.
        frame: The frame of ``C``.
        k: Actuator stiffness per leg [N/m].
        joint_stiffness: Arm joint stiffness [N·m/rad or N/m].
        links: The legs' link parameters, or None for rigid links.
        effective_k: Each leg's axial stiffness, actuator and links in series [N/m]
            (= ``k`` with rigid links).
        tool_position: The tool tip T in the world [m].
        platform_position: The platform centre P in the world [m].
    """

    C: np.ndarray
    C_parallel: np.ndarray
    C_arm: np.ndarray
    C_platform: np.ndarray
    adjoint: np.ndarray
    K: np.ndarray
    J: np.ndarray
    axes: tuple[str, ...]
    coordinates: tuple[str, ...]
    frame: str
    k: np.ndarray
    joint_stiffness: np.ndarray
    links: LinkStiffness | None
    effective_k: np.ndarray
    tool_position: np.ndarray
    platform_position: np.ndarray

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data (the CLI's ``tool`` block)."""
        return {
            "C": self.C.tolist(), "C_parallel": self.C_parallel.tolist(), "C_arm": self.C_arm.tolist(),
            "C_platform": self.C_platform.tolist(), "axes": list(self.axes), "frame": self.frame,
            "K": self.K.tolist(), "K_axes": list(self.coordinates), "J": self.J.tolist(),
            "k": self.k.tolist(), "effective_k": self.effective_k.tolist(),
            "joint_stiffness": self.joint_stiffness.tolist(),
            "links": None if self.links is None else {"E": self.links.E, "nu": self.links.nu},
            "tool_position": self.tool_position.tolist(),
            "platform_position": self.platform_position.tolist(),
        }

    def deflection(self, wrench: Sequence[float] | np.ndarray) -> np.ndarray:
        """C w: the tool-tip twist [m, rad] under a small wrench [F; M] [N, N·m]."""
        out: np.ndarray = self.C @ np.asarray(wrench, dtype=float)
        return out


def lever_adjoint(platform: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """The 6 × 6 map from the platform centre's twist to the tool tip's ([linear; angular], world axes)."""
    Ad = np.eye(6)
    Ad[:3, 3:] = -pin.skew(np.asarray(tool, dtype=float) - np.asarray(platform, dtype=float))
    return Ad


def tool_compliance(
    hybrid: HybridRobot,
    q_passive: Sequence[float] | np.ndarray,
    arm_q: Sequence[float] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
    links: LinkStiffness | None = None,
) -> ToolCompliance:
    """The linear compliance at the tool tip (KCM carried by the adjoint, plus the arm joints).

    Args:
        hybrid: The machine.
        q_passive: Passive coordinates [m, rad].
        arm_q: Arm joint values [rad or m].
        k: Actuator stiffness [N/m], one value or one per leg.
        links: The legs' links' material and section (the VJM); None for rigid links.

    Raises:
        SingularConfigurationError: The parallel module is singular.
        JointLimitError, UnreachablePoseError, ConfigurationError: A bad pose.
    """
    kq = per_leg("k", k, hybrid.parallel.m)
    # The parallel module's models apply its validity rule (and refuse a singular pose); the
    # arm's values are checked by check_arm; the tool then needs no inverse kinematics.
    if links is None:
        models = stiffness_models(hybrid.parallel, q_passive, k=kq.tolist(), c=(1.0 / kq).tolist())
        C_platform, K_passive, effective, q = models.kcm.C, models.tsm.K, kq.copy(), models.q
    else:
        vjm = virtual_joint_stiffness(hybrid.parallel, q_passive, k=kq.tolist(), links=links)
        C_platform, K_passive, effective = vjm.C_cartesian, vjm.K, vjm.effective_k
        q = check_passive(hybrid.parallel, q_passive)
    tool = tool_kinematics(hybrid, np.concatenate([q, check_arm(hybrid, arm_q)]), hessians=False)
    n_p = hybrid.parallel.n
    J_arm = tool.J[:, n_p:]
    Ad = lever_adjoint(tool.platform_position, tool.position)
    C_par = symmetrize(Ad @ C_platform @ Ad.T)
    C_arm = symmetrize(J_arm @ (J_arm.T / hybrid.joint_stiffness[:, None]))
    K = np.zeros((hybrid.n, hybrid.n))
    K[:n_p, :n_p] = K_passive
    K[n_p:, n_p:] = np.diag(hybrid.joint_stiffness)
    return ToolCompliance(
        C=symmetrize(C_par + C_arm), C_parallel=C_par, C_arm=C_arm, C_platform=C_platform, adjoint=Ad,
        K=K, J=tool.J, axes=TWIST_AXES, coordinates=hybrid.coordinates, frame=TOOL_FRAME, k=kq,
        joint_stiffness=hybrid.joint_stiffness.copy(), links=links, effective_k=effective,
        tool_position=tool.position, platform_position=tool.platform_position,
    )


@dataclass(frozen=True)
class ToolCongruenceStiffness:
    """The CCT of the hybrid machine at one pose under a tool load.

    Attributes:
        K: (n, n) K_elastic + K_geometric + K_load [N/m, N, N·m/rad], rows ``coordinates``.
        C: (n, n) its inverse.
        K_elastic: diag(J_rho^T K_q J_rho, K_a).
        K_geometric: sum_i tau_i Hess(rho_i) (passive block).
        K_load: -sum_c w_c dJ_T,c/dx (the serial arm's CCT term).
        C_cartesian: (6, 6) J_T C J_T^T at the tool tip.
        actuator_forces: tau [N], positive in tension, balancing the load.
        joint_torques: Arm joint torques [N·m or N] balancing the load.
        wrench: The wrench [F; M] [N, N·m], world axes, at the tool tip.
        coordinates: Row labels.
        axes: Labels of ``C_cartesian``.
        frame: Its frame.
    """

    K: np.ndarray
    C: np.ndarray
    K_elastic: np.ndarray
    K_geometric: np.ndarray
    K_load: np.ndarray
    C_cartesian: np.ndarray
    actuator_forces: np.ndarray
    joint_torques: np.ndarray
    wrench: np.ndarray
    coordinates: tuple[str, ...]
    axes: tuple[str, ...] = TWIST_AXES
    frame: str = TOOL_FRAME

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data."""
        return {
            "K": self.K.tolist(), "C": self.C.tolist(), "K_elastic": self.K_elastic.tolist(),
            "K_geometric": self.K_geometric.tolist(), "K_load": self.K_load.tolist(),
            "axes": list(self.coordinates), "C_cartesian": self.C_cartesian.tolist(),
            "cartesian_axes": list(self.axes), "frame": self.frame,
            "actuator_forces": self.actuator_forces.tolist(), "joint_torques": self.joint_torques.tolist(),
            "wrench": self.wrench.tolist(),
        }


def tool_congruence_stiffness(
    hybrid: HybridRobot,
    q_passive: Sequence[float] | np.ndarray,
    arm_q: Sequence[float] | np.ndarray,
    *,
    force: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    moment: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    k: float | Sequence[float] = DEFAULT_K,
) -> ToolCongruenceStiffness:
    """K_CCT in (passive, arm) coordinates under a wrench at the tool tip.

    For the comparison with the energy Hessian give the loaded equilibrium's
    coordinates (:func:`upspu_pin.hybrid.statics.hybrid_equilibrium`). With
    m > n legs the actuator forces are the distribution of the load on the
    unloaded structure, tau = K_q J (J^T K_q J)^-1 g (as
    :func:`upspu_pin.congruence_stiffness`).

    Raises:
        SingularConfigurationError: The parallel module is singular.
        LoadCapacityError: K_CCT is not positive definite under this load (``reason="unstable"``).
    """
    pose = hybrid_configuration(hybrid, q_passive, arm_q)
    kq = per_leg("k", k, hybrid.parallel.m)
    wrench = applied_wrench(force, moment)
    x = np.concatenate([pose.q_passive, pose.arm_q])
    legs = leg_kinematics(hybrid, pose.q_passive)
    check_regular(np.linalg.svd(legs.J, compute_uv=False))
    tool = tool_kinematics(hybrid, x)
    n_p = hybrid.parallel.n
    load = tool.J.T @ wrench
    tau = load_distribution(legs.J, kq, load[:n_p])
    K, K_el, K_g, K_load = tangent_stiffness(hybrid, legs, tool, k=kq, tau=tau, wrench=wrench)
    check_stable(symmetrize(K))
    C = np.linalg.inv(K)
    return ToolCongruenceStiffness(
        K=K, C=C, K_elastic=K_el, K_geometric=K_g, K_load=K_load,
        C_cartesian=tool.J @ C @ tool.J.T, actuator_forces=tau, joint_torques=load[n_p:].copy(),
        wrench=wrench, coordinates=hybrid.coordinates,
    )
