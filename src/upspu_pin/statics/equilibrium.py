r"""The loaded equilibrium of the closed chain, by Newton's method with load continuation.

Ground truth for the linear models: :func:`loaded_equilibrium` solves the
nonlinear statics of :mod:`upspu_pin.statics.energy` exactly (to 1e-12
relative), for a rigid or compliant passive leg.

**Solver.** Newton's method on :math:`r(x) = 0` with the exact tangent
:math:`K_t` (Pinocchio Jacobians and kinematic Hessians), a backtracking line
search on :math:`\lVert r\rVert` and a step cap, inside a load continuation:
the load fraction goes from 0 to 1 in steps that halve when Newton fails and
grow when it succeeds, so the solution found is the equilibrium reached by
loading the structure from its unloaded pose. Converged means
:math:`\lVert r\rVert_\infty \le \mathrm{tol}\cdot\max(\lVert J_s^T w\rVert_\infty,
\lVert J^T\tau\rVert_\infty) + 32\epsilon(\max_i k_i\rho_i^0 \lVert J\rVert_{max} + \dots)`,
tol = 1e-12 by default: relative to the load, plus the rounding floor of
:math:`\tau_i = k_i(\rho_i - \rho_i^0)` (about 1e-13 N with the paper's k),
which only matters for loads below about 1e-3 N.

**Capacity.** After each accepted load step the solver checks the passive
joint limits, the leg strokes and U limits, and stability (the tangent's
symmetric part positive definite for a force; every eigenvalue with a positive
real part with a moment). A load that cannot be carried raises
:class:`~upspu_pin.errors.LoadCapacityError`, with the fraction of the load
that was carried and the joint or leg at fault.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.errors import (
    JointLimitError,
    LoadCapacityError,
    SingularConfigurationError,
    UnreachablePoseError,
    UpspuError,
)
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES
from upspu_pin.kinematics.validity import check_legs, check_passive_limits, check_pose, check_regular
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.mechanics.chain_kinematics import ChainKinematics, chain_kinematics
from upspu_pin.mechanics.loads import applied_wrench
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness, spring_stiffness
from upspu_pin.statics.energy import ElasticSystem, actuator_forces, residual, tangent

_STEP_ITERATIONS = 40
_EPS = float(np.finfo(float).eps)
# Largest change of a chain coordinate in one load step [m, rad]: more means
# Newton jumped to another branch, and the step is cut.
_MAX_STEP = 0.2
#: How the load is defined, for results and JSON.
LOAD_DEFINITION = (
    "dead load: wrench (F, M) constant in world axes; F acts at the platform centre P "
    "(potential -F.P), M is a pure couple with world-fixed axes (virtual work M.dtheta, "
    "not conservative)"
)


@dataclass(frozen=True)
class Equilibrium:
    """The loaded equilibrium.

    Attributes:
        q: Unloaded passive coordinates [m, rad] (the actuators' rest pose).
        q_loaded: Passive coordinates at equilibrium [m, rad].
        x_loaded: All chain coordinates at equilibrium [m, rad], ``coordinates`` order.
        coordinates: Names of the chain coordinates (passive, then virtual ones in chain order).
        units: Their units.
        deflection: Platform displacement (6,) [m, rad]: [P - P0; log3(Q Q0^T)],
            ``LOCAL_WORLD_ALIGNED`` at P, [linear; angular], axes ``axes``.
        actuator_forces: tau_i = k_i (rho_i - rho_i^0) [N], positive in tension.
        passive_forces: Spring forces/moments of the virtual coordinates [N, N·m]
            (empty for a rigid passive leg), ``virtual_coordinates`` order.
        virtual_coordinates: Names of the virtual coordinates.
        leg_lengths: Loaded leg lengths [m].
        rest_lengths: Unloaded leg lengths [m].
        K_tangent: (N, N) tangent stiffness dr/dx at equilibrium, chain
            coordinates [N/m, N, N·m/rad]; symmetric for a force.
        C_tangent_cartesian: (6, 6) incremental Cartesian compliance
            Js K_t^-1 Js^T (twist per wrench increment), ``LOCAL_WORLD_ALIGNED`` at P.
        wrench: The applied wrench [N, N·m], [F; M], world axes.
        passive: The passive leg's stiffness, or None for a rigid leg.
        k: Actuator stiffness per leg [N/m].
        residual: Final ||r||_inf [N, N·m].
        iterations: Newton iterations in total.
        load_steps: Accepted load steps.
        axes: Labels of ``deflection`` and ``C_tangent_cartesian``.
        frame: Their frame.
        load_definition: How the load is defined.
    """

    q: np.ndarray
    q_loaded: np.ndarray
    x_loaded: np.ndarray
    coordinates: tuple[str, ...]
    units: tuple[str, ...]
    deflection: np.ndarray
    actuator_forces: np.ndarray
    passive_forces: np.ndarray
    virtual_coordinates: tuple[str, ...]
    leg_lengths: np.ndarray
    rest_lengths: np.ndarray
    K_tangent: np.ndarray
    C_tangent_cartesian: np.ndarray
    wrench: np.ndarray
    passive: PassiveLegStiffness | None
    k: np.ndarray
    residual: float
    iterations: int
    load_steps: int
    axes: tuple[str, ...] = TWIST_AXES
    frame: str = CARTESIAN_FRAME
    load_definition: str = LOAD_DEFINITION

    def as_dict(self) -> dict[str, object]:
        """The result as JSON-ready data."""
        return {
            "q": self.q.tolist(),
            "q_loaded": self.q_loaded.tolist(),
            "x_loaded": self.x_loaded.tolist(),
            "coordinates": list(self.coordinates),
            "units": list(self.units),
            "deflection": self.deflection.tolist(),
            "deflection_axes": list(self.axes),
            "frame": self.frame,
            "actuator_forces": self.actuator_forces.tolist(),
            "passive_forces": self.passive_forces.tolist(),
            "virtual_coordinates": list(self.virtual_coordinates),
            "leg_lengths": self.leg_lengths.tolist(),
            "rest_lengths": self.rest_lengths.tolist(),
            "tangent_K": self.K_tangent.tolist(),
            "tangent_K_axes": list(self.coordinates),
            "tangent_C_cartesian": self.C_tangent_cartesian.tolist(),
            "wrench": self.wrench.tolist(),
            "k": self.k.tolist(),
            "passive_stiffness": None if self.passive is None else self.passive.as_dict(),
            "residual": self.residual,
            "iterations": self.iterations,
            "load_steps": self.load_steps,
            "load_definition": self.load_definition,
        }


def elastic_system(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    force: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    moment: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    k: float | Sequence[float] = DEFAULT_K,
    passive: PassiveLegStiffness | None = None,
) -> ElasticSystem:
    """The elastic system unloaded at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Unloaded passive coordinates [m, rad]; the actuators rest here.
        force: Force at the platform centre [N], world axes.
        moment: Moment [N·m], world axes (a dead load; see the module).
        k: Actuator stiffness [N/m], one value or one per leg.
        passive: The passive leg's stiffness; None for a rigid passive leg.

    Raises:
        JointLimitError: ``q`` is outside the passive joint limits.
        UnreachablePoseError: A leg is outside its stroke at ``q``.
        ParameterError: ``force`` or ``moment`` is not 3 finite numbers.
    """
    return _elastic_system(robot, q, force=force, moment=moment, k=k, passive=passive, hessians=False)[0]


def _elastic_system(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    force: Sequence[float] | np.ndarray,
    moment: Sequence[float] | np.ndarray,
    k: float | Sequence[float],
    passive: PassiveLegStiffness | None,
    hessians: bool,
) -> tuple[ElasticSystem, ChainKinematics]:
    """:func:`elastic_system`, and the chain's kinematics at the unloaded pose.

    With ``hessians`` they carry the second derivatives too (the first Newton step's); the rest
    of them is the same either way, bit for bit.
    """
    qp = check_passive(robot, q, limits=False)  # the limits: check_pose below
    wrench = applied_wrench(force, moment)
    chain = robot.chain(compliant=passive is not None)
    x0 = chain.coordinates_from(qp)
    kin = chain_kinematics(chain, x0, hessians=hessians)
    check_pose(robot, qp, lengths=kin.lengths, leg_vectors=kin.vectors)
    return ElasticSystem(chain, x0, kin.lengths, per_leg("k", k, robot.m),
                         spring_stiffness(chain, passive), wrench), kin


def loaded_equilibrium(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    force: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    moment: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    k: float | Sequence[float] = DEFAULT_K,
    passive: PassiveLegStiffness | None = None,
    tol: float = 1e-12,
    max_iterations: int = 2000,
) -> Equilibrium:
    """Solve the nonlinear statics: the equilibrium under a load applied at the platform.

    Args:
        robot: The robot.
        q: Unloaded passive coordinates [m, rad].
        force: Force at the platform centre [N], world axes.
        moment: Moment [N·m], world axes, a dead load (see :mod:`upspu_pin.statics.energy`).
        k: Actuator stiffness [N/m], one value or one per leg.
        passive: The passive leg's stiffness; None for a rigid passive leg.
        tol: Relative convergence threshold on the residual.
        max_iterations: Newton iterations in total, over all load steps
            (each load step gets at most 40).

    Raises:
        LoadCapacityError: No stable equilibrium within the limits: carries
            the reason, the load fraction carried and the joint at fault.
        SingularConfigurationError: The unloaded pose is singular.
    """
    # The unloaded pose's kinematics, computed once: the rest lengths, the rank check, the first
    # Newton step and the deflection's origin all read them.
    system, start = _elastic_system(robot, q, force=force, moment=moment, k=k, passive=passive,
                                    hessians=True)
    if passive is None:
        check_regular(np.linalg.svd(start.J, compute_uv=False))
    done, step = 0.0, 1.0
    iterations, steps = 0, 0
    kin = start  # the last equilibrium's kinematics (kin.x its coordinates)
    while done < 1.0:
        target = min(1.0, done + step)
        trial = system.scaled(target)
        result = _newton(trial, kin, tol, min(_STEP_ITERATIONS, max_iterations - iterations))
        iterations += result[2]
        jumped = result[0] is not None and float(np.abs(result[0] - kin.x).max()) > _MAX_STEP
        if result[0] is None or jumped:
            if step < 1e-4 or iterations >= max_iterations:
                raise LoadCapacityError(
                    "divergence (a limit point: the structure buckles or snaps through)",
                    load_fraction=done, residual=result[1], iterations=iterations,
                    joint="lowest tangent eigenvalue at the last equilibrium",
                    value=_lowest_eigenvalue(system.scaled(done), kin),
                )
            step /= 4
            continue
        kin = result[3]
        _check_capacity(robot, trial, kin, done, result[1], iterations)
        done, steps = target, steps + 1
        step = min(1.0, 2 * step)
    return _equilibrium(robot, system, start, kin, passive, iterations, steps)


def _newton(
    system: ElasticSystem, kin: ChainKinematics, tol: float, budget: int
) -> tuple[np.ndarray | None, float, int, ChainKinematics]:
    """Newton with Deuflhard's natural monotonicity test as line search, from ``kin.x``.

    ``kin`` is the chain's kinematics at the start, with their second derivatives: the caller
    has them already (the last load step's end, or the unloaded pose).

    Returns:
        (x, or None when it fails; ||r||_inf; iterations; kinematics at x).
    """
    x = kin.x
    r = residual(system, kin)
    norm = float(np.abs(r).max())
    for it in range(1, max(budget, 0) + 1):
        strict, floor = _thresholds(system, kin, tol)
        if norm <= strict:
            return x, norm, it - 1, kin
        K = tangent(system, kin)
        try:
            dx = -np.linalg.solve(K, r)
        except np.linalg.LinAlgError:
            return None, norm, it, kin
        size = float(np.linalg.norm(dx))
        if norm <= strict + floor:
            return _polish(system, x, kin, norm, dx, it)
        alpha = min(1.0, 0.1 / max(float(np.abs(dx).max()), 1e-300))
        for _ in range(30):
            trial = x + alpha * dx
            kin_t = chain_kinematics(system.chain, trial)
            r_t = residual(system, kin_t)
            if np.isfinite(r_t).all():
                simplified = np.linalg.norm(np.linalg.solve(K, r_t))
                if simplified <= (1 - alpha / 4) * size:
                    break
            alpha /= 2
        else:
            if norm <= 1e3 * (strict + floor):
                return x, norm, it - 1, kin  # stalled at the rounding floor
            return None, norm, it, kin
        x, kin, r, norm = trial, kin_t, r_t, float(np.abs(r_t).max())
    return None, norm, max(budget, 0), kin


def _polish(
    system: ElasticSystem, x: np.ndarray, kin: ChainKinematics, norm: float, dx: np.ndarray, it: int
) -> tuple[np.ndarray, float, int, ChainKinematics]:
    """At the rounding floor: up to 3 more full Newton steps, keeping the smallest residual."""
    best = (x, norm, kin)
    for extra in range(3):
        x = x + dx
        kin = chain_kinematics(system.chain, x)
        r = residual(system, kin)
        norm = float(np.abs(r).max())
        if not norm < best[1]:
            return best[0], best[1], it + extra, best[2]
        best = (x, norm, kin)
        dx = -np.linalg.solve(tangent(system, kin), r)
    return best[0], best[1], it + 3, best[2]


def _thresholds(system: ElasticSystem, kin: ChainKinematics, tol: float) -> tuple[float, float]:
    """(tol times the load and actuator terms, the rounding floor of tau = k (rho - rho0))."""
    load = float(np.abs(kin.Js.T @ system.wrench).max())
    elastic = float(np.abs(kin.J.T @ actuator_forces(system, kin)).max())
    floor = 32 * _EPS * (float((system.k * system.rest_lengths).max()) * float(np.abs(kin.J).max())
                         + float(np.abs(system.springs * (kin.x - system.x0)).max()) + load)
    return tol * max(load, elastic), floor


def _check_capacity(
    robot: Robot, system: ElasticSystem, kin: ChainKinematics, fraction: float,
    norm: float, iterations: int,
) -> None:
    try:  # the validity rule at the loaded pose (parts 1-3; part 4 is the tangent below)
        check_passive_limits(robot, kin.x[system.chain.real])
        check_legs(robot, kin.lengths, kin.vectors)
    except (JointLimitError, UnreachablePoseError) as exc:
        raise capacity_error(exc, load_fraction=fraction, residual=norm, iterations=iterations) from exc
    lowest = _lowest_eigenvalue(system, kin)
    if not lowest > 0:
        raise LoadCapacityError("unstable", load_fraction=fraction, residual=norm,
                                iterations=iterations, joint="lowest tangent eigenvalue",
                                value=lowest)


def capacity_error(
    exc: UpspuError, *, load_fraction: float, residual: float, iterations: int
) -> LoadCapacityError:
    """The :class:`LoadCapacityError` for a loaded pose that the validity rule refuses.

    The joint or leg at fault and the number that shows it come from ``exc``:
    a passive or arm joint's value (``"joint limit"``), a leg's length or U
    angle (``"stroke"``), the smallest singular value of J (``"singular"``).
    Any other error is the reason itself, with no joint and no number (never
    ``= nan``).

    Args:
        exc: The validity rule's error at the loaded pose.
        load_fraction: The fraction of the load carried before it [1].
        residual: The residual there [N, N·m].
        iterations: Newton iterations run.
    """
    if isinstance(exc, JointLimitError):
        reason, joint, value = "joint limit", exc.joint, exc.value
    elif isinstance(exc, UnreachablePoseError):
        reason, joint, value = "stroke", f"{exc.leg} {exc.quantity}", exc.value
    elif isinstance(exc, SingularConfigurationError):
        reason, joint, value = "singular", "smallest singular value of J", exc.sigma_min
    else:
        reason, joint, value = f"invalid loaded pose: {exc}", "", float("nan")
    return LoadCapacityError(reason, load_fraction=load_fraction, residual=residual,
                             iterations=iterations, joint=joint, value=value)


def _lowest_eigenvalue(system: ElasticSystem, kin: ChainKinematics) -> float:
    """Lowest eigenvalue of the tangent's symmetric part (force) or lowest real part (moment)."""
    K = tangent(system, kin)
    if system.conservative:
        return float(np.linalg.eigvalsh((K + K.T) / 2)[0])
    return float(np.linalg.eigvals(K).real.min())


def _equilibrium(
    robot: Robot, system: ElasticSystem, start: ChainKinematics, kin: ChainKinematics,
    passive: PassiveLegStiffness | None, iterations: int, steps: int,
) -> Equilibrium:
    """The result at ``kin`` (the loaded pose's kinematics), ``start`` those of the unloaded pose."""
    chain = system.chain
    K = tangent(system, kin)
    deflection = np.concatenate([kin.position - start.position,
                                 pin.log3(kin.rotation @ start.rotation.T)])
    C_cart = kin.Js @ np.linalg.solve(K, kin.Js.T)
    virtual = chain.virtual
    return Equilibrium(
        q=system.x0[chain.real].copy(),
        q_loaded=kin.x[chain.real].copy(),
        x_loaded=kin.x.copy(),
        coordinates=chain.coordinates,
        units=chain.units,
        deflection=deflection,
        actuator_forces=actuator_forces(system, kin),
        passive_forces=(system.springs * (kin.x - system.x0))[virtual],
        virtual_coordinates=tuple(chain.coordinates[i] for i in virtual.tolist()),
        leg_lengths=kin.lengths.copy(),
        rest_lengths=system.rest_lengths.copy(),
        K_tangent=K,
        C_tangent_cartesian=C_cart,
        wrench=system.wrench.copy(),
        passive=passive,
        k=system.k.copy(),
        residual=float(np.abs(residual(system, kin)).max()),
        iterations=iterations,
        load_steps=steps,
    )
