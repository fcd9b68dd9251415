r"""Nonlinear statics of the whole hybrid chain: springs at the actuators and the arm joints.

**Model.** Coordinates :math:`x = (q, \theta)` (passive, then arm). Each
actuated leg is a linear spring :math:`k_i` about its unloaded length
:math:`\rho_i^0`; each arm joint a linear spring :math:`k_{a,j}` about its
unloaded value :math:`\theta_j^0`; the passive leg and every link are rigid.
The load is a *dead* wrench :math:`w = (F, M)` at the tool tip T, constant in
world axes (the moment a pure couple), with virtual work
:math:`F\cdot\delta T + M\cdot\delta\phi` (:math:`\delta\phi` the tool's
rotation increment in world axes), so the generalised load is
:math:`J_T(x)^T w`. For a force alone the potential energy is

.. math::
    U(x) = \tfrac12 \sum_i k_i(\rho_i(q) - \rho_i^0)^2
         + \tfrac12 \sum_j k_{a,j}(\theta_j - \theta_j^0)^2 - F\cdot T(x).

**Equilibrium and tangent.** With :math:`\tau_i = k_i(\rho_i - \rho_i^0)`
(positive in tension) and :math:`J_\rho = \partial\rho/\partial q`:

.. math::
    r(x) = \begin{bmatrix} J_\rho^T \tau \\ K_a(\theta - \theta^0)\end{bmatrix}
           - J_T^T w = 0, \qquad
    K_t = \frac{\partial r}{\partial x} =
      \begin{bmatrix} J_\rho^T K_q J_\rho + \sum_i \tau_i \nabla^2\rho_i & 0 \\
                      0 & K_a \end{bmatrix}
      - \sum_c w_c \frac{\partial J_{T,c}}{\partial x}.

The last term is the serial arm's classical CCT term (the tool point moves
non-linearly with x); for a force, :math:`r = \nabla U` and
:math:`K_t = \nabla^2 U`. :func:`tangent_stiffness` is the one home of
:math:`K_t`: the CCT of :mod:`upspu_pin.hybrid.stiffness` is it, with the
actuator forces that balance the load.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.errors import LoadCapacityError, UpspuError
from upspu_pin.hybrid.kinematics import TOOL_FRAME, ToolKinematics, check_arm, tool_kinematics
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.kinematics.inverse import inverse_kinematics
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.mechanics.chain_kinematics import ChainKinematics, chain_kinematics
from upspu_pin.mechanics.loads import applied_wrench
from upspu_pin.mechanics.small_linalg import contract
from upspu_pin.statics.equilibrium import capacity_error

_EPS = float(np.finfo(float).eps)
_STEP_ITERATIONS = 40
#: How the load is defined, for results and JSON.
TOOL_LOAD_DEFINITION = (
    "dead load: wrench (F, M) constant in world axes; F acts at the tool tip T "
    "(potential -F.T), M is a pure couple with world-fixed axes (virtual work M.dphi, not conservative)"
)


@dataclass(frozen=True)
class LegKinematics:
    """Leg lengths and their derivatives with respect to the passive coordinates.

    Attributes:
        lengths: (m,) rho_i [m].
        vectors: (m, 3) leg vectors [m], world frame.
        J: (m, n_passive) d rho / d q.
        H: (m, n_passive, n_passive) second derivatives.
    """

    lengths: np.ndarray
    vectors: np.ndarray
    J: np.ndarray
    H: np.ndarray


def leg_kinematics(hybrid: HybridRobot, q_passive: np.ndarray, *, hessians: bool = True) -> LegKinematics:
    """The legs at passive coordinates q (no validity check), from the parallel module's chain."""
    chain = hybrid.parallel.chain()
    kin: ChainKinematics = chain_kinematics(chain, chain.coordinates_from(q_passive), hessians=hessians)
    real = chain.real
    return LegKinematics(kin.lengths, kin.vectors, kin.J[:, real], kin.H[:, real][:, :, real])


def tangent_stiffness(
    hybrid: HybridRobot, legs: LegKinematics, tool: ToolKinematics, *, k: np.ndarray,
    tau: np.ndarray, wrench: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The tangent stiffness and its parts, (n, n) in (passive, arm) coordinates.

    Returns:
        ``(K_t, K_elastic, K_geometric, K_load)`` with ``K_t`` their sum
        [N/m, N, N·m/rad]: ``K_elastic`` = diag(J^T K_q J, K_a),
        ``K_geometric`` = sum_i tau_i Hess(rho_i) (passive block),
        ``K_load`` = -sum_c w_c dJ_T,c/dx (not symmetric with a moment).
    """
    n_p, n = hybrid.parallel.n, hybrid.n
    K_el = np.zeros((n, n))
    K_el[:n_p, :n_p] = legs.J.T @ (k[:, None] * legs.J)
    K_el[n_p:, n_p:] = np.diag(hybrid.joint_stiffness)
    K_g = np.zeros((n, n))
    K_g[:n_p, :n_p] = contract(tau, legs.H)
    K_load = -contract(wrench, tool.J_dx)
    return K_el + K_g + K_load, K_el, K_g, K_load


@dataclass(frozen=True)
class HybridEquilibrium:
    """The loaded equilibrium of the hybrid machine.

    Attributes:
        x: Unloaded coordinates (passive, arm) [m, rad].
        x_loaded: Coordinates at equilibrium.
        coordinates: Their names.
        deflection: Tool-tip displacement [T - T0; log3(R R0^T)] [m, rad],
            ``LOCAL_WORLD_ALIGNED`` at the tool tip, [linear; angular].
        actuator_forces: tau_i = k_i (rho_i - rho_i^0) [N], positive in tension.
        joint_torques: k_a,j (theta_j - theta_j^0) [N·m or N].
        leg_lengths: Loaded leg lengths [m].
        rest_lengths: Unloaded leg lengths [m].
        K_tangent: (n, n) dr/dx at equilibrium (= the energy Hessian for a force).
        C_tangent_cartesian: (6, 6) J_T K_t^-1 J_T^T, at the tool tip.
        wrench: The wrench [F; M] [N, N·m], world axes, at the tool tip.
        k: Actuator stiffness per leg [N/m].
        residual: Final ||r||_inf [N, N·m].
        iterations: Newton iterations in total.
        load_steps: Accepted load steps.
        axes: Labels of ``deflection``.
        frame: Its frame.
        load_definition: How the load is defined.
    """

    x: np.ndarray
    x_loaded: np.ndarray
    coordinates: tuple[str, ...]
    deflection: np.ndarray
    actuator_forces: np.ndarray
    joint_torques: np.ndarray
    leg_lengths: np.ndarray
    rest_lengths: np.ndarray
    K_tangent: np.ndarray
    C_tangent_cartesian: np.ndarray
    wrench: np.ndarray
    k: np.ndarray
    residual: float
    iterations: int
    load_steps: int
    axes: tuple[str, ...] = TWIST_AXES
    frame: str = TOOL_FRAME
    load_definition: str = TOOL_LOAD_DEFINITION

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data (the CLI's ``tool`` block of ``statics``)."""
        return {
            "x": self.x.tolist(), "x_loaded": self.x_loaded.tolist(), "coordinates": list(self.coordinates),
            "deflection": self.deflection.tolist(), "deflection_axes": list(self.axes), "frame": self.frame,
            "actuator_forces": self.actuator_forces.tolist(), "joint_torques": self.joint_torques.tolist(),
            "leg_lengths": self.leg_lengths.tolist(), "rest_lengths": self.rest_lengths.tolist(),
            "tangent_K": self.K_tangent.tolist(), "tangent_C_cartesian": self.C_tangent_cartesian.tolist(),
            "wrench": self.wrench.tolist(), "k": self.k.tolist(), "residual": self.residual,
            "iterations": self.iterations, "load_steps": self.load_steps,
            "load_definition": self.load_definition,
        }


@dataclass(frozen=True)
class _System:
    hybrid: HybridRobot
    x0: np.ndarray
    rest: np.ndarray
    k: np.ndarray
    wrench: np.ndarray


def _state(s: _System, x: np.ndarray) -> tuple[np.ndarray, LegKinematics, ToolKinematics, np.ndarray]:
    n_p = s.hybrid.parallel.n
    legs = leg_kinematics(s.hybrid, x[:n_p])
    tool = tool_kinematics(s.hybrid, x)
    tau = s.k * (legs.lengths - s.rest)
    r = -tool.J.T @ s.wrench
    r[:n_p] += legs.J.T @ tau
    r[n_p:] += s.hybrid.joint_stiffness * (x[n_p:] - s.x0[n_p:])
    return r, legs, tool, tau


def hybrid_equilibrium(
    hybrid: HybridRobot,
    q_passive: Sequence[float] | np.ndarray,
    arm_q: Sequence[float] | np.ndarray,
    *,
    force: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    moment: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    k: float | Sequence[float] = DEFAULT_K,
    tol: float = 1e-12,
    max_iterations: int = 400,
) -> HybridEquilibrium:
    """Solve the nonlinear statics under a load at the tool tip (Newton, load stepping).

    Args:
        hybrid: The machine.
        q_passive: Unloaded passive coordinates [m, rad]; the actuators rest here.
        arm_q: Unloaded arm joint values [rad or m]; the arm joints' springs rest here.
        force: Force at the tool tip [N], world axes.
        moment: Moment [N·m], world axes (a dead load).
        k: Actuator stiffness [N/m], one value or one per leg.
        tol: Relative convergence threshold on the residual.
        max_iterations: Newton iterations in total.

    Raises:
        LoadCapacityError: No stable equilibrium within the limits (divergence,
            a joint limit, a stroke, or a tangent that is not positive).
        JointLimitError, UnreachablePoseError, ParameterError: Bad unloaded pose or load.
    """
    parallel = hybrid.parallel
    pose = inverse_kinematics(parallel, q_passive)
    theta = check_arm(hybrid, arm_q)
    system = _System(hybrid, np.concatenate([pose.q_passive, theta]), pose.leg_lengths.copy(),
                     per_leg("k", k, parallel.m), applied_wrench(force, moment))
    x, done, step, iterations, steps = system.x0.copy(), 0.0, 1.0, 0, 0
    while done < 1.0:
        target = min(1.0, done + step)
        trial = _System(hybrid, system.x0, system.rest, system.k, target * system.wrench)
        found, norm, used = _newton(trial, x, tol, min(_STEP_ITERATIONS, max_iterations - iterations))
        iterations += used
        if found is None:
            if step < 1e-4 or iterations >= max_iterations:
                raise LoadCapacityError("divergence (a limit point: the structure buckles or snaps through)",
                                        load_fraction=done, residual=norm, iterations=iterations)
            step /= 4
            continue
        _check_capacity(trial, found, done, norm, iterations)
        x, done, steps, step = found, target, steps + 1, min(1.0, 2 * step)
    return _result(system, x, iterations, steps)


def _newton(s: _System, x: np.ndarray, tol: float, budget: int) -> tuple[np.ndarray | None, float, int]:
    r, legs, tool, tau = _state(s, x)
    norm = float(np.abs(r).max())
    for it in range(1, max(budget, 0) + 1):
        scale = max(float(np.abs(tool.J.T @ s.wrench).max()), float(np.abs(legs.J.T @ tau).max()))
        floor = _rounding_floor(s, legs, tool)
        if norm <= tol * scale + floor:
            return _polish(s, x, norm, it - 1)
        K = tangent_stiffness(s.hybrid, legs, tool, k=s.k, tau=tau, wrench=s.wrench)[0]
        try:
            dx = -np.linalg.solve(K, r)
        except np.linalg.LinAlgError:
            return None, norm, it
        alpha = min(1.0, 0.1 / max(float(np.abs(dx).max()), 1e-300))
        for _ in range(30):
            r_t, legs_t, tool_t, tau_t = _state(s, x + alpha * dx)
            norm_t = float(np.abs(r_t).max())
            if np.isfinite(norm_t) and (norm_t < norm or norm_t <= 2 * floor):
                break
            alpha /= 2
        else:
            return (x, norm, it - 1) if norm <= 1e3 * (tol * scale + floor) else (None, norm, it)
        x, r, legs, tool, tau, norm = x + alpha * dx, r_t, legs_t, tool_t, tau_t, norm_t
    return None, norm, max(budget, 0)


def _polish(s: _System, x: np.ndarray, norm: float, iterations: int) -> tuple[np.ndarray, float, int]:
    """Converged: up to 3 more full Newton steps, kept while they lower the residual (rounding floor)."""
    for extra in range(1, 4):
        r, legs, tool, tau = _state(s, x)
        K = tangent_stiffness(s.hybrid, legs, tool, k=s.k, tau=tau, wrench=s.wrench)[0]
        trial = x - np.linalg.solve(K, r)
        norm_t = float(np.abs(_state(s, trial)[0]).max())
        if not norm_t < norm:
            return x, norm, iterations + extra
        x, norm = trial, norm_t
    return x, norm, iterations + 3


def _rounding_floor(s: _System, legs: LegKinematics, tool: ToolKinematics) -> float:
    """The residual's rounding floor: 64 eps times the largest terms that cancel in it."""
    arm = s.hybrid.joint_stiffness * (1 + np.abs(s.x0[s.hybrid.parallel.n:]))
    return 64 * _EPS * (float((s.k * s.rest).max()) * float(np.abs(legs.J).max()) + float(arm.max())
                        + float(np.abs(s.wrench).max()) * (1 + float(np.abs(tool.J).max())))


def _check_capacity(s: _System, x: np.ndarray, fraction: float, norm: float, iterations: int) -> None:
    hybrid, n_p = s.hybrid, s.hybrid.parallel.n
    try:  # the validity rule at the loaded pose: passive limits, strokes, U limits; arm limits
        inverse_kinematics(hybrid.parallel, x[:n_p])
        check_arm(hybrid, x[n_p:])
    except UpspuError as exc:  # the joint at fault and its value, never "= nan"
        raise capacity_error(exc, load_fraction=fraction, residual=norm, iterations=iterations) from exc
    _, legs, tool, tau = _state(s, x)
    K = tangent_stiffness(hybrid, legs, tool, k=s.k, tau=tau, wrench=s.wrench)[0]
    lowest = (float(np.linalg.eigvalsh((K + K.T) / 2)[0]) if not np.any(s.wrench[3:])
              else float(np.linalg.eigvals(K).real.min()))
    if not lowest > 0:
        raise LoadCapacityError("unstable", load_fraction=fraction, residual=norm, iterations=iterations,
                                joint="lowest tangent eigenvalue", value=lowest)


def _result(s: _System, x: np.ndarray, iterations: int, steps: int) -> HybridEquilibrium:
    n_p = s.hybrid.parallel.n
    r, legs, tool, tau = _state(s, x)
    start = tool_kinematics(s.hybrid, s.x0, hessians=False)
    K = tangent_stiffness(s.hybrid, legs, tool, k=s.k, tau=tau, wrench=s.wrench)[0]
    deflection = np.concatenate([tool.position - start.position, pin.log3(tool.rotation @ start.rotation.T)])
    return HybridEquilibrium(
        x=s.x0.copy(), x_loaded=x.copy(), coordinates=s.hybrid.coordinates, deflection=deflection,
        actuator_forces=tau, joint_torques=s.hybrid.joint_stiffness * (x[n_p:] - s.x0[n_p:]),
        leg_lengths=legs.lengths.copy(), rest_lengths=s.rest.copy(), K_tangent=K,
        C_tangent_cartesian=tool.J @ np.linalg.solve(K, tool.J.T), wrench=s.wrench.copy(), k=s.k.copy(),
        residual=float(np.abs(r).max()), iterations=iterations, load_steps=steps,
    )
