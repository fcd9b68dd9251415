r"""The deflection under self-weight and payload: the linear answer and the exact equilibrium.

**Linear.** The actuators carry :math:`\tau` with :math:`J^T \tau = Q`
(:func:`~upspu_pin.dynamics.gravity.gravity_load` at the unloaded pose), and

.. math:: \delta q_{lin} = K_{CCT}^{-1} Q, \qquad K_{CCT} = J^T K_q J + \sum_i \tau_i \nabla^2 \rho_i

(the CCT under the weights' platform wrench, :func:`upspu_pin.congruence_stiffness`).

**Exact.** The weights are dead loads (gravity constant in world axes) at the
bodies' centres of mass, which move with the pose. With the actuators linear
springs about their lengths :math:`\rho_i^0` at the unloaded pose, the loaded
equilibrium makes the total potential stationary,

.. math::
    U(q) = \tfrac12 \sum_i k_i (\rho_i(q) - \rho_i^0)^2 + V_g(q), \qquad
    r(q) = J^T \tau - Q(q) = 0, \qquad
    K_t = J^T K_q J + \sum_i \tau_i \nabla^2 \rho_i - \frac{\partial Q}{\partial q},

:math:`Q(q) = -\partial V_g / \partial q` being ``gravity_load`` at q (every
body and the payload, through the loop closures). :math:`\partial Q/\partial q`
is taken by central differences of Q (step 1e-6); the residual is exact, so the
equilibrium is too, to ``tol`` (1e-12) relative. Newton's method with a
backtracking line search, inside a load continuation (the weights grow from 0
to 1, steps halving on failure), as :func:`upspu_pin.loaded_equilibrium`
does for a wrench. After each load step the equilibrium must be a valid pose
(the inverse kinematics' rule) and stable (:math:`K_t` positive definite);
otherwise :class:`~upspu_pin.errors.LoadCapacityError`.

:func:`self_weight_deflection` always solves the exact equilibrium: it is
what decides whether the structure carries its weight, and it gives the
linear answer's error (``linear_error``). The linear answer neglects terms of
relative order :math:`\lVert \delta q\rVert / L` and the weights' own
stiffness :math:`-\partial Q/\partial q`: at the paper's pose with k = 1000
N/m it is 0.11 % off in z, 5.6 % in theta2 and 1.1 % in theta3
(``docs/dynamics.md``). About 20 ms per call (3ups_pu, one core), against
0.7 ms for the linear answer alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.dynamics.gravity import GravityLoad, gravity_load
from upspu_pin.errors import (
    JointLimitError,
    LoadCapacityError,
    ParameterError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES, platform_jacobian
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.chain_kinematics import ChainKinematics, chain_kinematics
from upspu_pin.statics.energy import ElasticSystem, actuator_forces, residual, tangent
from upspu_pin.statics.equilibrium import elastic_system
from upspu_pin.stiffness.cct import congruence_stiffness

_POSE_ERRORS = (JointLimitError, UnreachablePoseError, SingularConfigurationError)
_EPS = float(np.finfo(float).eps)
_STEP_ITERATIONS = 20
_MAX_STEP = 0.2  # [m, rad]: a larger change in one load step is a jump to another branch
_H = 1e-6  # central-difference step of dQ/dq [m, rad]


@dataclass(frozen=True)
class SelfWeightDeflection:
    """The deflection under self-weight and payload: linear (CCT) and exact.

    Attributes:
        deflection: (n,) passive-coordinate deflection [m, rad], ``axes``
            order: ``linear_deflection``, or ``exact_deflection`` when asked
            for with ``nonlinear=True``.
        platform_deflection: (6,) the platform's [m, rad], [linear; angular],
            world axes at P: ``Js @ deflection`` (linear), or
            [P - P0; log3(R R0^T)] (exact).
        linear_deflection: (n,) K_CCT^-1 Q [m, rad].
        exact_deflection: (n,) q_loaded - q, the equilibrium under the
            configuration-dependent weights [m, rad].
        linear_error: (n,) linear_deflection - exact_deflection [m, rad].
        linear_relative_error: (n,) ``|linear_error| / |exact_deflection|`` per coordinate [1].
        q_loaded: (n,) passive coordinates at the exact equilibrium [m, rad].
        nonlinear: Whether ``deflection`` is the exact one.
        load: The gravity load at the unloaded pose.
        K: (n, n) K_CCT under that load [N/m, N, N·m/rad].
        K_tangent: (n, n) the exact tangent stiffness at q_loaded, gravity's included.
        actuator_forces: (m,) tau [N] at the unloaded pose (J^T tau = Q), positive in tension.
        exact_actuator_forces: (m,) tau [N] at the exact equilibrium.
        residual: ||r||_inf of the exact equilibrium [N, N·m].
        iterations: Newton iterations of the exact equilibrium.
        axes: The passive coordinates' names.
        units: Their units.
        cartesian_axes: Labels of ``platform_deflection``.
        frame: Its frame.
        k: Actuator stiffness per leg [N/m].
    """

    deflection: np.ndarray
    platform_deflection: np.ndarray
    linear_deflection: np.ndarray
    exact_deflection: np.ndarray
    linear_error: np.ndarray
    linear_relative_error: np.ndarray
    q_loaded: np.ndarray
    nonlinear: bool
    load: GravityLoad
    K: np.ndarray
    K_tangent: np.ndarray
    actuator_forces: np.ndarray
    exact_actuator_forces: np.ndarray
    residual: float
    iterations: int
    axes: tuple[str, ...]
    units: tuple[str, ...]
    cartesian_axes: tuple[str, ...]
    frame: str
    k: np.ndarray

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data."""
        return {
            "nonlinear": self.nonlinear,
            "deflection": self.deflection.tolist(),
            "platform_deflection": self.platform_deflection.tolist(),
            "linear_deflection": self.linear_deflection.tolist(),
            "exact_deflection": self.exact_deflection.tolist(),
            "linear_error": self.linear_error.tolist(),
            "linear_relative_error": self.linear_relative_error.tolist(),
            "q": self.load.q.tolist(), "q_loaded": self.q_loaded.tolist(),
            "generalized_force": self.load.generalized_force.tolist(),
            "wrench": self.load.wrench.tolist(), "moving_mass_kg": self.load.moving_mass,
            "actuator_forces": self.actuator_forces.tolist(),
            "exact_actuator_forces": self.exact_actuator_forces.tolist(),
            "K_CCT": self.K.tolist(), "K_tangent": self.K_tangent.tolist(),
            "residual": self.residual, "iterations": self.iterations,
            "axes": list(self.axes), "units": list(self.units),
            "platform_deflection_axes": list(self.cartesian_axes), "frame": self.frame,
            "k": self.k.tolist(),
        }


@dataclass(frozen=True)
class _Weights:
    """The problem: the elastic chain unloaded at q, and the payload."""

    robot: Robot
    system: ElasticSystem
    payload_mass: float
    payload_com: np.ndarray

    def gravity(self, x: np.ndarray) -> GravityLoad:
        return gravity_load(self.robot, x[self.system.chain.real], payload_mass=self.payload_mass,
                            payload_com=self.payload_com)

    def state(self, x: np.ndarray, fraction: float) -> tuple[np.ndarray, ChainKinematics, np.ndarray]:
        """(r, kinematics, Q) at x with the weights scaled by ``fraction``; raises the pose errors."""
        Q = self.gravity(x).generalized_force
        kin = chain_kinematics(self.system.chain, x)
        return residual(self.system, kin) - fraction * Q, kin, Q

    def gravity_stiffness(self, x: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """-dQ/dx (symmetric: the Hessian of V_g) [N/m, N, N·m/rad]; ``Q`` is Q(x).

        Central differences; one-sided on the side that stays a valid pose
        when x is within a step of a limit.

        Raises:
            JointLimitError, UnreachablePoseError, SingularConfigurationError:
                Neither side is a valid pose.
        """
        cols = []
        for e in np.eye(len(x)):
            sides: list[np.ndarray | None] = []
            error: Exception | None = None
            for sign in (1.0, -1.0):
                try:
                    sides.append(self.gravity(x + sign * _H * e).generalized_force)
                except _POSE_ERRORS as exc:
                    sides.append(None)
                    error = exc
            plus, minus = sides
            if plus is not None and minus is not None:
                cols.append((minus - plus) / (2 * _H))
            elif plus is not None:
                cols.append((Q - plus) / _H)
            elif minus is not None:
                cols.append((minus - Q) / _H)
            else:
                assert error is not None
                raise error
        D = np.column_stack(cols)
        out: np.ndarray = (D + D.T) / 2
        return out

    def tolerance(self, kin: ChainKinematics, Q: np.ndarray, fraction: float, tol: float) -> float:
        """The threshold: tol times the load and actuator terms, plus the rounding floor."""
        load = float(np.abs(fraction * Q).max())
        elastic = float(np.abs(kin.J.T @ actuator_forces(self.system, kin)).max())
        floor = 32 * _EPS * (float((self.system.k * self.system.rest_lengths).max())
                             * float(np.abs(kin.J).max()) + load)
        return tol * max(load, elastic) + floor


@dataclass
class _Outcome:
    x: np.ndarray | None
    norm: float
    iterations: int
    error: Exception | None = None


def _newton(problem: _Weights, x: np.ndarray, fraction: float, tol: float, budget: int) -> _Outcome:
    """Newton on r = J^T tau - fraction Q, dQ/dx taken once at the start (the elastic part exact)."""
    try:
        r, kin, Q = problem.state(x, fraction)
        Kg = problem.gravity_stiffness(x, Q)
    except _POSE_ERRORS as exc:
        return _Outcome(None, float("inf"), 0, exc)
    norm = float(np.abs(r).max())
    error: Exception | None = None
    for it in range(budget):
        if norm <= problem.tolerance(kin, Q, fraction, tol):
            return _Outcome(x, norm, it)
        try:
            dx = -np.linalg.solve(tangent(problem.system, kin) + fraction * Kg, r)
        except np.linalg.LinAlgError:
            return _Outcome(None, norm, it)
        alpha = min(1.0, 0.1 / max(float(np.abs(dx).max()), 1e-300))
        for _ in range(12):
            try:
                r_t, kin_t, Q_t = problem.state(x + alpha * dx, fraction)
            except _POSE_ERRORS as exc:
                error, alpha = exc, alpha / 2
                continue
            if float(np.abs(r_t).max()) <= (1 - alpha / 4) * norm:
                break
            alpha /= 2
        else:
            if norm <= 1e3 * problem.tolerance(kin, Q, fraction, tol):
                return _Outcome(x, norm, it)  # stalled at the rounding floor
            return _Outcome(None, norm, it, error)
        x, r, kin, Q = x + alpha * dx, r_t, kin_t, Q_t
        norm = float(np.abs(r).max())
    return _Outcome(None, norm, budget, error)


def _capacity_error(outcome: _Outcome, done: float, iterations: int, lowest: float) -> LoadCapacityError:
    exc = outcome.error
    if isinstance(exc, JointLimitError):
        return LoadCapacityError("joint limit", load_fraction=done, residual=outcome.norm,
                                 iterations=iterations, joint=exc.joint, value=exc.value)
    if isinstance(exc, UnreachablePoseError):
        return LoadCapacityError("stroke", load_fraction=done, residual=outcome.norm, iterations=iterations,
                                 joint=f"{exc.leg} {exc.quantity}", value=exc.value)
    return LoadCapacityError(
        "divergence (a limit point: the structure buckles or snaps through)", load_fraction=done,
        residual=outcome.norm, iterations=iterations,
        joint="lowest tangent eigenvalue at the last equilibrium", value=lowest,
    )


def _weight_equilibrium(
    problem: _Weights, *, tol: float = 1e-12, max_iterations: int = 400
) -> tuple[np.ndarray, np.ndarray, float, int]:
    """The exact equilibrium under the weights, by load continuation (see the module).

    Returns:
        ``(x_loaded, K_tangent, residual, iterations)``.

    Raises:
        LoadCapacityError: No stable, valid equilibrium is reached; carries
            the fraction of the weights carried and the joint at fault.
    """
    system = problem.system
    x = system.x0.copy()
    K = tangent(system, chain_kinematics(system.chain, x))
    done, step, iterations = 0.0, 1.0, 0
    norm = 0.0
    while done < 1.0:
        target = min(1.0, done + step)
        outcome = _newton(problem, x, target, tol, min(_STEP_ITERATIONS, max_iterations - iterations))
        iterations += outcome.iterations
        if outcome.x is None or float(np.abs(outcome.x - x).max()) > _MAX_STEP:
            if step < 1e-4 or iterations >= max_iterations:
                lowest = float(np.linalg.eigvalsh(K)[0])
                raise _capacity_error(outcome, done, iterations, lowest)
            step /= 4
            continue
        x, norm = outcome.x, outcome.norm
        kin = chain_kinematics(system.chain, x)
        try:
            Kg = problem.gravity_stiffness(x, problem.gravity(x).generalized_force)
        except _POSE_ERRORS as exc:
            raise _capacity_error(_Outcome(None, norm, 0, exc), done, iterations, float("nan")) from exc
        K = tangent(system, kin) + target * Kg
        K = (K + K.T) / 2
        lowest = float(np.linalg.eigvalsh(K)[0])
        if not lowest > 0:
            raise LoadCapacityError("unstable", load_fraction=done, residual=norm, iterations=iterations,
                                    joint="lowest tangent eigenvalue", value=lowest)
        done, step = target, min(1.0, 2 * step)
    return x, K, norm, iterations


def self_weight_deflection(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    payload_mass: float = 0.0,
    payload_com: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    k: float | Sequence[float] = DEFAULT_K,
    nonlinear: bool = False,
) -> SelfWeightDeflection:
    """The deflection under self-weight (and a payload) at unloaded passive coordinates ``q``.

    Both answers are computed (see the module); ``nonlinear`` picks which one
    ``deflection`` and ``platform_deflection`` are.

    Args:
        robot: The robot.
        q: Unloaded passive coordinates [m, rad] (the actuators rest here).
        payload_mass: A payload's mass [kg].
        payload_com: Its centre of mass in the platform frame [m].
        k: Actuator stiffness [N/m], one value or one per leg.
        nonlinear: Report the exact equilibrium under the configuration-dependent
            weights rather than the linear (CCT) answer.

    Raises:
        ParameterError: A bad payload, ``k`` or ``nonlinear``.
        JointLimitError, UnreachablePoseError: ``q`` is not a reachable pose.
        SingularConfigurationError: J_rigid loses rank.
        LoadCapacityError: The structure cannot carry the weights (K_CCT not
            positive definite, or the exact equilibrium buckles, leaves a
            limit or a stroke), with the data of the failure.
    """
    if not isinstance(nonlinear, bool):
        raise ParameterError("nonlinear", nonlinear, "True or False")
    load = gravity_load(robot, q, payload_mass=payload_mass, payload_com=payload_com)
    cct = congruence_stiffness(robot, load.q, force=load.wrench[:3], moment=load.wrench[3:], k=k)
    linear = cct.C @ load.generalized_force
    problem = _Weights(robot, elastic_system(robot, load.q, k=k), float(payload_mass),
                       np.asarray(payload_com, dtype=float))
    x, K_t, norm, iterations = _weight_equilibrium(problem)
    chain = problem.system.chain
    q_loaded = x[chain.real]
    exact = q_loaded - load.q
    error = linear - exact
    if nonlinear:
        start, end = chain_kinematics(chain, problem.system.x0, hessians=False), chain_kinematics(chain, x)
        platform = np.concatenate([end.position - start.position,
                                   pin.log3(end.rotation @ start.rotation.T)])
    else:
        platform = platform_jacobian(robot, load.q).Js @ linear
    return SelfWeightDeflection(
        deflection=exact if nonlinear else linear, platform_deflection=platform,
        linear_deflection=linear, exact_deflection=exact, linear_error=error,
        linear_relative_error=np.abs(error) / np.maximum(np.abs(exact), 1e-300),
        q_loaded=q_loaded, nonlinear=nonlinear, load=load, K=cct.K, K_tangent=K_t,
        actuator_forces=cct.actuator_forces,
        exact_actuator_forces=actuator_forces(problem.system, chain_kinematics(chain, x, hessians=False)),
        residual=norm, iterations=iterations, axes=robot.passive_joints, units=robot.passive.units,
        cartesian_axes=TWIST_AXES, frame=CARTESIAN_FRAME, k=cct.k,
    )
