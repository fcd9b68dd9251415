r"""The virtual joint method (VJM): flexible links, after Pashkevich and Klimchik.

Each actuated U-P-S leg is a serial chain of rigid bodies joined by
*virtual springs*: the actuator's axial spring :math:`k_i`, and one 6-D spring
per link — the housing (a cantilever from the U centre, length
:math:`L_h`) and the rod (a cantilever ending at the S centre, length
:math:`L_r`) — with the Euler–Bernoulli compliance of a solid round beam of
Young's modulus E, shear modulus G and diameter d (A = πd²/4,
I = πd⁴/64, J = πd⁴/32), at the beam's tip, in the beam's axes (axis 1
along the leg):

.. math::
    C_{beam} = \begin{bmatrix}
      \tfrac{L}{EA} & & & & & \\
      & \tfrac{L^3}{3EI} & & & & \tfrac{L^2}{2EI} \\
      & & \tfrac{L^3}{3EI} & & -\tfrac{L^2}{2EI} & \\
      & & & \tfrac{L}{GJ} & & \\
      & & -\tfrac{L^2}{2EI} & & \tfrac{L}{EI} & \\
      & \tfrac{L^2}{2EI} & & & & \tfrac{L}{EI}
    \end{bmatrix}\ [\text{linear; angular}].

Each spring's deflection is carried rigidly to the S centre (adjoint
:math:`\mathrm{Ad}_j`), which gives the leg's spring compliance
:math:`C_\theta = \sum_j \mathrm{Ad}_j C_j \mathrm{Ad}_j^T` (6 × 6 at S).
The passive joints (the U's two axes and the S's three, Jacobian
:math:`J_\psi`, 6 × 5 at S, from Pinocchio) transmit no load, so the leg's
stiffness at S is the upper-left block of

.. math:: \begin{bmatrix} C_\theta & J_\psi \\ J_\psi^T & 0 \end{bmatrix}^{-1}

(Pashkevich, Chablat, Wenger 2009). The S passes no moment, so only its
3 × 3 point block :math:`K_{S,i}` is non-zero; a straight U-P-S leg is a
two-force member, so :math:`K_{S,i} = k_{eff,i}\, u_i u_i^T` with
:math:`1/k_{eff} = 1/k + L_h/EA + L_r/EA`: bending and torsion of the links
are not loaded. The legs then act in parallel on the platform,
:math:`K_{arms} = \sum_i G_i^T K_{S,i} G_i` with :math:`G_i = [I,\ -[Q r_i]_\times]`
(socket velocity per platform twist), and

* rigid passive leg: :math:`K_{VJM} = J_s^T K_{arms} J_s` (n × n, passive
  coordinates) and :math:`C^{cart}_{VJM} = J_s K_{VJM}^{-1} J_s^T`; with rigid
  links these are exactly the TSM and the KCM;
* compliant passive leg: :math:`K^{cart} = K_{arms} + K_{passive}` (6 × 6,
  the KSM's passive term); with rigid links this is the KSM.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError
from upspu_pin.kinematics.inverse import inverse_kinematics
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES, parallel_jacobians
from upspu_pin.kinematics.validity import check_regular
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness
from upspu_pin.mechanics.small_linalg import symmetrize
from upspu_pin.stiffness.ksm import kinetostatic_stiffness

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


#: Young's modulus of the links must lie in this range [Pa] (or be inf): from
#: soft rubber to well beyond diamond, and far from the under- and overflow of
#: the beam compliances (E I with I ~ d^4).
MODULUS_RANGE = (1e3, 1e13)
#: Link diameters and lengths must lie in this range [m].
LENGTH_RANGE = (1e-4, 100.0)


def _real(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and not math.isnan(value)


@dataclass(frozen=True)
class LinkStiffness:
    """Material and section of the legs' links (solid round bars).

    Attributes:
        E: Young's modulus [Pa] (steel: 210 GPa; ``math.inf`` for rigid links).
        nu: Poisson's ratio [1]; G = E / (2 (1 + nu)).
        diameter: Bar diameter [m]; None: 2 * ``robot.params.leg_radius``
            (0.032 m for the paper's size), or 0.032 m without params.
        housing_length: Housing length [m]; None: ``robot.params.housing_length``
            (0.42 m), or half the current leg length without params.
        rod_length: Rod length [m]; None: ``robot.params.rod_length`` (0.42 m),
            or half the current leg length without params.
    """

    E: float = 210e9
    nu: float = 0.3
    diameter: float | None = None
    housing_length: float | None = None
    rod_length: float | None = None

    def __post_init__(self) -> None:
        lo, hi = MODULUS_RANGE
        if not _real(self.E) or not (lo <= self.E <= hi or math.inf == self.E):
            raise ParameterError("E", self.E, f"a modulus in [{lo:g}, {hi:g}] Pa, or inf for rigid links")
        if not _real(self.nu) or not -1 < self.nu < 0.5:
            raise ParameterError("nu", self.nu, "a Poisson's ratio in (-1, 0.5)")
        lo, hi = LENGTH_RANGE
        for name in ("diameter", "housing_length", "rod_length"):
            value = getattr(self, name)
            if value is not None and not (_real(value) and lo <= value <= hi):
                raise ParameterError(name, value, f"a length in [{lo:g}, {hi:g}] m")

    @property
    def G(self) -> float:
        """Shear modulus [Pa]."""
        return self.E / (2 * (1 + self.nu))

    def resolved(self, robot: Robot, leg_length: float) -> tuple[float, float, float]:
        """(diameter, housing length, rod length) [m] for ``robot`` at ``leg_length``."""
        p = robot.params
        d = self.diameter if self.diameter is not None else (2 * p.leg_radius if p else 0.032)
        lh = self.housing_length if self.housing_length is not None else (
            p.housing_length if p else leg_length / 2)
        lr = self.rod_length if self.rod_length is not None else (
            p.rod_length if p else leg_length / 2)
        return d, lh, lr

    def as_dict(self, robot: Robot) -> dict[str, object]:
        """The parameters used, for JSON [Pa, 1, m]; a length None means half the leg length."""
        d, lh, lr = self.resolved(robot, math.nan)
        return {"E": self.E, "nu": self.nu, "G": self.G, "diameter": d,
                "housing_length": None if math.isnan(lh) else lh,
                "rod_length": None if math.isnan(lr) else lr,
                "section": "solid round bar"}


@dataclass(frozen=True)
class VirtualJointStiffness:
    """The VJM at one pose.

    Attributes:
        K: (n, n) stiffness in passive coordinates (rigid passive leg)
            [N/m, N, N·m/rad], rows ``axes``.
        C: (n, n) its inverse.
        C_cartesian: (6, 6) Cartesian compliance, ``LOCAL_WORLD_ALIGNED`` at
            the platform centre, [linear; angular]: rank n with a rigid
            passive leg, full rank with a compliant one.
        K_cartesian: (6, 6) Cartesian stiffness with a compliant passive leg,
            or None with a rigid one.
        leg_stiffness: (m, 3, 3) each leg's point stiffness at its S centre [N/m], world axes.
        effective_k: (m,) each leg's axial stiffness u^T K_S u [N/m].
        axes: The passive coordinates' names.
        cartesian_axes: Labels of the Cartesian rows, [linear; angular].
        frame: The Cartesian frame.
        k: Actuator stiffness per leg [N/m].
        links: The link parameters, or None for rigid links.
        passive: The passive leg's stiffness, or None for a rigid passive leg.
    """

    K: np.ndarray
    C: np.ndarray
    C_cartesian: np.ndarray
    K_cartesian: np.ndarray | None
    leg_stiffness: np.ndarray
    effective_k: np.ndarray
    axes: tuple[str, ...]
    cartesian_axes: tuple[str, ...]
    frame: str
    k: np.ndarray
    links: LinkStiffness | None
    passive: PassiveLegStiffness | None


def virtual_joint_stiffness(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
    links: LinkStiffness | None = None,
    passive: PassiveLegStiffness | None = None,
) -> VirtualJointStiffness:
    """The VJM at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        k: Actuator stiffness [N/m], one value or one per leg.
        links: The links' material and section; None (or E = inf) for rigid links.
        passive: The passive leg's stiffness; None for a rigid passive leg.

    Raises:
        SingularConfigurationError: J_rigid loses rank; carries sigma_min.
        UnreachablePoseError: A leg is outside its stroke or U limits.
    """
    pose = inverse_kinematics(robot, q)
    kq = per_leg("k", k, robot.m)
    jac = parallel_jacobians(robot, pose.q_passive)
    check_regular(np.linalg.svd(jac.J_rigid, compute_uv=False))
    K_arms = np.zeros((6, 6))
    K_legs = np.empty((robot.m, 3, 3))
    with robot.scratch() as ws:
        model, data = ws.model, ws.data
        pin.computeJointJacobians(model, data, pose.q)
        pin.updateFramePlacements(model, data)
        P = data.oMf[robot.passive.platform_frame].translation.copy()
        for i, leg in enumerate(robot.legs):
            tip = data.oMf[leg.tip_frame].translation.copy()
            J_leg = pin.getFrameJacobian(model, data, leg.tip_frame, _LWA)[:, list(leg.idx_v)]
            K_S = _leg_point_stiffness(robot, J_leg, tip, leg.base_point, float(kq[i]), links)
            K_legs[i] = K_S
            G = np.hstack([np.eye(3), -pin.skew(tip - P)])
            K_arms += G.T @ K_S @ G
    u = (jac.A[:, :3] / jac.B[:, None])
    effective = np.einsum("ij,ijk,ik->i", u, K_legs, u)
    Js = jac.Js
    K = symmetrize(Js.T @ K_arms @ Js)
    C = symmetrize(np.linalg.inv(K))
    if passive is None:
        C_cart, K_cart = symmetrize(Js @ C @ Js.T), None
    else:
        ksm = kinetostatic_stiffness(robot, pose.q_passive, k=kq.tolist(), passive=passive)
        K_cart = symmetrize(K_arms + ksm.K_passive)
        C_cart = symmetrize(np.linalg.inv(K_cart))
    return VirtualJointStiffness(
        K=K, C=C, C_cartesian=C_cart, K_cartesian=K_cart, leg_stiffness=K_legs,
        effective_k=effective, axes=robot.passive_joints, cartesian_axes=TWIST_AXES,
        frame=CARTESIAN_FRAME, k=kq, links=links, passive=passive,
    )


def beam_compliance(length: float, *, E: float, G: float, diameter: float) -> np.ndarray:
    """Tip compliance of a solid round cantilever, beam axes (axis 1 along the beam).

    Returns:
        (6, 6) [linear; angular] compliance [m/N, 1/N, rad/(N·m)].
    """
    area = math.pi * diameter**2 / 4
    inertia = math.pi * diameter**4 / 64
    polar = 2 * inertia
    L = length
    C = np.zeros((6, 6))
    C[0, 0] = L / (E * area)
    C[1, 1] = C[2, 2] = L**3 / (3 * E * inertia)
    C[1, 5] = C[5, 1] = L**2 / (2 * E * inertia)
    C[2, 4] = C[4, 2] = -(L**2) / (2 * E * inertia)
    C[3, 3] = L / (G * polar)
    C[4, 4] = C[5, 5] = L / (E * inertia)
    return C


def _leg_point_stiffness(
    robot: Robot, J_leg: np.ndarray, tip: np.ndarray, base: np.ndarray, k: float,
    links: LinkStiffness | None,
) -> np.ndarray:
    """The leg's 3 × 3 point stiffness at its S centre (world axes) [N/m]."""
    d = tip - base
    rho = float(np.linalg.norm(d))
    u = d / rho
    axial = np.concatenate([u, np.zeros(3)])
    C_theta = np.outer(axial, axial) / k
    if links is not None and math.isfinite(links.E):
        diameter, lh, lr = links.resolved(robot, rho)
        R = _beam_axes(u)
        rot = np.zeros((6, 6))
        rot[:3, :3] = rot[3:, 3:] = R
        for length, end in ((lh, base + lh * u), (lr, tip)):
            local = beam_compliance(length, E=links.E, G=links.G, diameter=diameter)
            Ad = np.eye(6)
            Ad[:3, 3:] = -pin.skew(tip - end)
            world = rot @ local @ rot.T
            C_theta += Ad @ world @ Ad.T
    # Passive joints: the U's two axes (columns 0, 1 of the leg's tip Jacobian)
    # and the S's three rotations about the tip.
    J_psi = np.hstack([J_leg[:, :2], np.vstack([np.zeros((3, 3)), np.eye(3)])])
    bordered = np.block([[C_theta, J_psi], [J_psi.T, np.zeros((5, 5))]])
    K6 = np.linalg.inv(bordered)[:6, :6]
    return symmetrize(K6[:3, :3])


def _beam_axes(u: np.ndarray) -> np.ndarray:
    """A rotation whose first column is ``u``."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(u[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    n1 = np.cross(helper, u)
    n1 /= np.linalg.norm(n1)
    return np.column_stack([u, n1, np.cross(u, n1)])
