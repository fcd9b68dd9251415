r"""Compliance error compensation: the commands that make the *loaded* machine land on the target.

**Problem.** A target is a set of coordinates :math:`x_t` (the passive
coordinates of a parallel robot; the passive and arm coordinates of a hybrid
machine, whose tool pose they fix). Under a dead wrench :math:`w` (world
axes, at the platform centre P or the tool tip T) the machine's equilibrium
is that of :mod:`upspu_pin.statics` and :mod:`upspu_pin.hybrid.statics`. We
want the commands, the unloaded leg lengths :math:`\rho^0` (and arm joint
values :math:`\theta^0`), such that the equilibrium under :math:`w` *is*
:math:`x_t`. At :math:`x_t` the equilibrium equations read

.. math::
    J_\rho(x_t)^T \tau = J_s(x_t)^T w, \qquad
    \tau = K_q (\rho(x_t) - \rho^0), \qquad
    K_a (\theta_t - \theta^0) = J_{T,a}(x_t)^T w,

with :math:`J_s` the platform's (or the tool's passive block) Jacobian. For
m = n legs the first equation fixes :math:`\tau`. A redundant robot
(m > n) leaves m − n internal forces free: :math:`\tau = \tau_p + N\alpha`
with :math:`N` a basis of the null space of :math:`J_\rho^T`, a *preload*
that the legs exert on each other without moving the platform. The statics
of this package start from an unloaded, stress-free pose :math:`q_0`
(:math:`\rho^0 = \rho(q_0)`), so the preload is fixed by asking that the
commanded lengths be those of a pose: Newton's method solves

.. math::
    F(q_0, \tau) = \begin{bmatrix} J_\rho(x_t)^T \tau - J_s(x_t)^T w \\
    \rho(q_0) - \rho(x_t) + K_q^{-1}\tau \end{bmatrix} = 0

(n + m equations, n + m unknowns; for m = n it is forward kinematics of the
compensated lengths). The result states the preload :math:`N^T\tau` [N]
and its directions :math:`N`.

**Check.** Every point is then solved forward with the package's nonlinear
statics (:func:`~upspu_pin.statics.equilibrium.loaded_equilibrium`, or
:func:`~upspu_pin.hybrid.statics.hybrid_equilibrium`) from the commanded
pose, by load continuation: the loaded pose it reaches is compared with the
target, ``residual`` = [P - P_t; log3(Q Q_t^T)] (or at the tool tip). A
point whose residual exceeds ``tol`` is refused (another branch of the
equilibrium), never returned. The same statics from the target itself (the
uncompensated commands :math:`\rho(x_t)`) give ``uncompensated``.

**Refused targets.** A target the machine cannot hold under its load raises
:class:`~upspu_pin.errors.UnholdableTargetError` with the point's index and
its cause, which carries the numbers: the target or the commanded pose is
outside a joint limit, a stroke or a U limit (``JointLimitError``,
``UnreachablePoseError``), singular (``SingularConfigurationError``, with
sigma_min), or the load path from the commands buckles or leaves the limits
(``LoadCapacityError`` with the reason, the joint and its value).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.errors import (
    ConvergenceError,
    JointLimitError,
    LoadCapacityError,
    ParameterError,
    SingularConfigurationError,
    UnholdableTargetError,
    UnreachablePoseError,
    UpspuError,
)
from upspu_pin.hybrid.kinematics import TOOL_FRAME, check_arm, tool_kinematics
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.statics import hybrid_equilibrium, leg_kinematics, tangent_stiffness
from upspu_pin.kinematics.coordinates import real_array
from upspu_pin.kinematics.inverse import inverse_kinematics, socket_points
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES
from upspu_pin.kinematics.rigid import rigid_jacobian
from upspu_pin.kinematics.validity import check_regular, check_strokes
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.mechanics.chain_kinematics import chain_kinematics
from upspu_pin.mechanics.loads import applied_wrench
from upspu_pin.mechanics.passive_leg import spring_stiffness
from upspu_pin.statics.energy import ElasticSystem
from upspu_pin.statics.equilibrium import _lowest_eigenvalue, loaded_equilibrium

#: Default largest pose error accepted at the commanded lengths [m and rad].
COMPENSATION_TOL = 1e-10
_NEWTON_TOL = 1e-14  # on the command equations [m]
_NEWTON_ITERATIONS = 50

Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class Compensation:
    """Compensated commands along a path.

    Attributes:
        targets: (N, n) target coordinates [m, rad], ``coordinates`` order.
        coordinates: Their names (passive joints; then arm joints for a hybrid machine).
        legs: The actuated legs' names.
        commands: (N, m) commanded (unloaded) leg lengths rho^0 [m], ``legs`` order.
        arm_commands: (N, n_arm) commanded arm joint values [rad or m], ``arm_joints``
            order (no columns for a parallel robot).
        arm_joints: The arm joints' names (empty for a parallel robot).
        command_poses: (N, n_passive) the passive coordinates of the unloaded machine
            at the commanded lengths [m, rad].
        target_points: (N, 3) the point (P or T) at each target [m], world frame: where
            the compensated machine lands under its load.
        command_points: (N, 3) the point of the unloaded machine at the commands [m],
            world frame: the path pre-deflected against the load.
        wrench: (N, 6) applied wrench [F; M] [N, N·m], world axes, at ``point``.
        uncompensated: (N, 6) pose error of the loaded machine commanded to the target
            itself, [T - T_t; log3(R R_t^T)] [m, rad], axes ``axes``; None when it was
            not asked for (``uncompensated=False``).
        residual: (N, 6) pose error of the loaded machine at the commanded values, the
            same definition: what is left after compensation [m, rad].
        actuator_forces: (N, m) tau_i at the target [N], positive in tension.
        preload: (N, m - n_passive) internal force N^T tau [N]: the part of the actuator
            forces that the redundancy leaves free (no columns when m = n).
        preload_directions: (N, m, m - n_passive) orthonormal basis N of the null space
            of J_rho^T at each target: forces that the legs exert on each other.
        k: (m,) actuator stiffness [N/m].
        point: Where the pose and the wrench are taken: ``"platform centre P"`` or the tool tip.
        frame: The frame of the 6-vectors.
        axes: Labels of the 6-vectors, [linear; angular].
    """

    targets: np.ndarray
    coordinates: tuple[str, ...]
    legs: tuple[str, ...]
    commands: np.ndarray
    arm_commands: np.ndarray
    arm_joints: tuple[str, ...]
    command_poses: np.ndarray
    target_points: np.ndarray
    command_points: np.ndarray
    wrench: np.ndarray
    uncompensated: np.ndarray | None
    residual: np.ndarray
    actuator_forces: np.ndarray
    preload: np.ndarray
    preload_directions: np.ndarray
    k: np.ndarray
    point: str
    frame: str
    axes: tuple[str, ...] = TWIST_AXES

    @property
    def uncompensated_position(self) -> np.ndarray | None:
        """(N,) norm of the uncompensated position error [m] (None when not computed)."""
        if self.uncompensated is None:
            return None
        out: np.ndarray = np.linalg.norm(self.uncompensated[:, :3], axis=1)
        return out

    @property
    def residual_position(self) -> np.ndarray:
        """(N,) norm of the residual position error [m]."""
        out: np.ndarray = np.linalg.norm(self.residual[:, :3], axis=1)
        return out

    def summary(self) -> dict[str, float | int | None]:
        """The largest errors over the path: uncompensated and residual [m, rad]."""
        def largest(errors: np.ndarray | None, part: slice) -> float | None:
            if errors is None:
                return None
            return float(np.linalg.norm(errors[:, part], axis=1).max(initial=0.0))

        return {
            "points": len(self.targets),
            "uncompensated_position_max": largest(self.uncompensated, slice(0, 3)),
            "uncompensated_rotation_max": largest(self.uncompensated, slice(3, 6)),
            "residual_position_max": largest(self.residual, slice(0, 3)),
            "residual_rotation_max": largest(self.residual, slice(3, 6)),
            "residual_max": float(np.abs(self.residual).max(initial=0.0)),
        }

    def table(self) -> tuple[list[str], np.ndarray]:
        """The commands as a table: ``(header, rows)``, one row per target (COMMANDS.csv).

        Columns: ``index``; the target coordinates [m, rad]; ``command_<leg>``
        [m]; ``command_<arm joint>`` [rad or m]; ``fx..mz`` [N, N·m];
        ``uncompensated_dx..rz`` [m, rad] (when computed); ``residual_dx..rz``
        [m, rad]; ``preload_<i>`` [N] for a redundant robot.
        """
        axes = ("dx", "dy", "dz", "rx", "ry", "rz")
        header = ["index", *self.coordinates, *(f"command_{leg}" for leg in self.legs),
                  *(f"command_{joint}" for joint in self.arm_joints), "fx", "fy", "fz", "mx", "my", "mz"]
        blocks = [np.arange(len(self.targets))[:, None], self.targets, self.commands, self.arm_commands,
                  self.wrench]
        if self.uncompensated is not None:
            header += [f"uncompensated_{a}" for a in axes]
            blocks.append(self.uncompensated)
        header += [f"residual_{a}" for a in axes]
        blocks.append(self.residual)
        header += [f"preload_{i + 1}" for i in range(self.preload.shape[1])]
        blocks.append(self.preload)
        return header, np.hstack(blocks)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data (units in the keys' documentation, docs/compensation.md)."""
        return {
            "coordinates": list(self.coordinates), "legs": list(self.legs),
            "arm_joints": list(self.arm_joints), "point": self.point, "frame": self.frame,
            "axes": list(self.axes), "k": self.k.tolist(),
            "targets": self.targets.tolist(), "commands": self.commands.tolist(),
            "arm_commands": self.arm_commands.tolist(), "command_poses": self.command_poses.tolist(),
            "target_points": self.target_points.tolist(), "command_points": self.command_points.tolist(),
            "wrench": self.wrench.tolist(),
            "uncompensated": None if self.uncompensated is None else self.uncompensated.tolist(),
            "residual": self.residual.tolist(), "actuator_forces": self.actuator_forces.tolist(),
            "preload": self.preload.tolist(), "summary": self.summary(),
        }


@dataclass(frozen=True)
class _Point:
    command: np.ndarray
    arm_command: np.ndarray
    pose: np.ndarray
    target_point: np.ndarray
    command_point: np.ndarray
    uncompensated: np.ndarray | None
    residual: np.ndarray
    tau: np.ndarray
    preload: np.ndarray
    directions: np.ndarray


def path_wrenches(wrench: Sequence[float] | np.ndarray, count: int) -> np.ndarray:
    """``wrench`` as (count, 6) [F; M] [N, N·m]: one 6-vector for every point, or one per point.

    Raises:
        ParameterError: Not 6 finite numbers, nor (count, 6) of them.
    """
    expected = f"a wrench [fx, fy, fz, mx, my, mz] [N, N·m]: 6 finite numbers, or ({count}, 6), one per point"
    try:
        arr = real_array(wrench, ndim=np.ndim(wrench))
    except UpspuError:
        raise ParameterError("wrench", wrench, expected) from None
    if arr.shape == (6,):
        arr = np.broadcast_to(arr, (count, 6)).copy()
    if arr.shape != (count, 6) or not np.isfinite(arr).all():
        raise ParameterError("wrench", f"array of shape {arr.shape}", expected)
    for row in arr:
        applied_wrench(row[:3], row[3:])
    return arr


def path_targets(coordinates: Sequence[str], path: object) -> np.ndarray:
    """``path`` as an (N, n) float array of finite targets, N >= 1.

    Raises:
        ParameterError: Not a non-empty table of n finite numbers a row.
    """
    n = len(coordinates)
    expected = f"a non-empty (N, {n}) table of finite targets ({', '.join(coordinates)}) [m, rad]"
    try:
        arr = real_array(path, ndim=2)
    except UpspuError:
        raise ParameterError("path", "a table that is not (N, n) real numbers", expected) from None
    if arr.shape[0] < 1 or arr.shape[1] != n or not np.isfinite(arr).all():
        raise ParameterError("path", f"array of shape {arr.shape}", expected)
    return arr


def compensate(
    robot: Robot | HybridRobot,
    path: Sequence[Sequence[float]] | np.ndarray,
    *,
    wrench: Sequence[float] | np.ndarray,
    k: float | Sequence[float] = DEFAULT_K,
    tol: float = COMPENSATION_TOL,
    uncompensated: bool = True,
    progress: Progress | None = None,
) -> Compensation:
    """The commands that make the loaded machine land on each target of ``path``.

    Args:
        robot: A parallel robot (targets: passive coordinates; the wrench acts at
            the platform centre P) or a hybrid machine from :func:`upspu_pin.mount`
            (targets: passive then arm coordinates, which fix the tool pose; the
            wrench acts at the tool tip). The passive leg is rigid.
        path: (N, n) targets [m, rad], ``robot.passive_joints`` (then arm joints) order.
        wrench: The dead wrench [fx, fy, fz, mx, my, mz] [N, N·m], world axes: one
            6-vector for the whole path, or (N, 6), one per point.
        k: Actuator stiffness [N/m], one value or one per leg.
        tol: Largest pose error accepted at the commanded values [m and rad].
        uncompensated: Also solve the machine commanded to the targets themselves,
            for the error that compensation removes (a target that the
            uncompensated machine cannot carry is then refused too, with the
            reason ``"uncompensated: ..."``).
        progress: Called as ``progress(done, total)`` after each point.

    Returns:
        The commands, the uncompensated error and the residual per point.

    Raises:
        ParameterError: A malformed path, wrench, k or tol.
        UnholdableTargetError: A target that cannot be held under its load; it
            carries the point's index and the cause with its numbers (stroke, U
            limits, joint limit, singularity, buckling).
    """
    hybrid = robot if isinstance(robot, HybridRobot) else None
    parallel = robot.parallel if isinstance(robot, HybridRobot) else robot
    coordinates = hybrid.coordinates if hybrid is not None else parallel.passive_joints
    targets = path_targets(coordinates, path)
    wrenches = path_wrenches(wrench, len(targets))
    kk = per_leg("k", k, parallel.m)
    if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0 < tol < 1:
        raise ParameterError("tol", tol, "a pose tolerance in (0, 1) [m and rad], for example 1e-10")
    points = []
    for i, (target, w) in enumerate(zip(targets, wrenches)):
        try:
            point = _compensate_point(parallel, hybrid, target, w, kk, float(tol))
        except (LoadCapacityError, JointLimitError, UnreachablePoseError, SingularConfigurationError,
                ConvergenceError) as exc:
            raise UnholdableTargetError(i, coordinates, target.tolist(), _reason(exc), exc) from exc
        if uncompensated:
            try:
                naive = uncompensated_error(parallel, hybrid, target, w, kk)
            except LoadCapacityError as exc:
                raise UnholdableTargetError(i, coordinates, target.tolist(),
                                            f"uncompensated: {_reason(exc)}", exc) from exc
            point = replace(point, uncompensated=naive)
        points.append(point)
        if progress is not None:
            progress(i + 1, len(targets))
    n_arm = 0 if hybrid is None else hybrid.n_arm
    return Compensation(
        targets=targets, coordinates=tuple(coordinates), legs=tuple(leg.name for leg in parallel.legs),
        commands=np.array([p.command for p in points]),
        arm_commands=np.array([p.arm_command for p in points]).reshape(len(points), n_arm),
        arm_joints=() if hybrid is None else tuple(hybrid.arm_joints),
        command_poses=np.array([p.pose for p in points]),
        target_points=np.array([p.target_point for p in points]),
        command_points=np.array([p.command_point for p in points]), wrench=wrenches,
        uncompensated=np.array([p.uncompensated for p in points]) if uncompensated else None,
        residual=np.array([p.residual for p in points]),
        actuator_forces=np.array([p.tau for p in points]),
        preload=np.array([p.preload for p in points]).reshape(len(points), parallel.m - parallel.n),
        preload_directions=np.array([p.directions for p in points]).reshape(
            len(points), parallel.m, parallel.m - parallel.n),
        k=kk, point="tool tip T" if hybrid is not None else "platform centre P",
        frame=TOOL_FRAME if hybrid is not None else CARTESIAN_FRAME,
    )


def _reason(exc: UpspuError) -> str:
    """The short reason of a refusal: stroke, U limits, joint limit, singular, buckling."""
    if isinstance(exc, LoadCapacityError):
        if exc.reason in ("unstable",) or exc.reason.startswith("divergence"):
            return f"buckling ({exc.reason})"
        if exc.reason == "stroke" and ("angle" in exc.joint or "U reach" in exc.joint):
            return "U limits (under the load)"
        return f"{exc.reason} (under the load)"
    if isinstance(exc, UnreachablePoseError):
        return "U limits" if ("angle" in exc.quantity or "U reach" in exc.quantity) else "stroke"
    if isinstance(exc, JointLimitError):
        return "joint limit"
    if isinstance(exc, SingularConfigurationError):
        return "singular"
    return "no convergence"


def _compensate_point(
    parallel: Robot, hybrid: HybridRobot | None, target: np.ndarray, w: np.ndarray, k: np.ndarray,
    tol: float,
) -> _Point:
    n_p = parallel.n
    q_t = target[:n_p]
    inverse_kinematics(parallel, q_t)  # limits, strokes, U limits at the target
    J, Js, rho_t, _ = rigid_jacobian(parallel, q_t)
    check_regular(np.linalg.svd(J, compute_uv=False))
    if hybrid is None:
        load = Js.T @ w
        arm_command = np.zeros(0)
    else:
        theta_t = check_arm(hybrid, target[n_p:])
        JT = tool_kinematics(hybrid, target, hessians=False).J
        load = JT[:, :n_p].T @ w
        arm_command = theta_t - JT[:, n_p:].T @ w / hybrid.joint_stiffness
        check_arm(hybrid, arm_command)
    q0, tau = _commands(parallel, q_t, J, rho_t, load, k)
    command = rho_t - tau / k
    directions = _null_space(J.T)
    _check_stable(parallel, hybrid, target, q0, command, k, w)
    if hybrid is None:
        loaded = loaded_equilibrium(parallel, q0, force=w[:3], moment=w[3:], k=k.tolist()).q_loaded
        goal, start = _platform(parallel, q_t), _platform(parallel, q0)
        residual = _pose_error(_platform(parallel, loaded), goal)
    else:
        heq = hybrid_equilibrium(hybrid, q0, arm_command, force=w[:3], moment=w[3:], k=k.tolist())
        goal, start = _tool(hybrid, target), _tool(hybrid, np.concatenate([q0, arm_command]))
        residual = _pose_error(_tool(hybrid, heq.x_loaded), goal)
    worst = float(np.abs(residual).max())
    if not worst <= tol:
        raise ConvergenceError(
            "compensation", worst, 1,
            f"the loaded machine at the commanded lengths lands {worst:.3e} from the target "
            f"(tolerance {tol:.1e}): its equilibrium is on another branch",
        )
    return _Point(command, arm_command, q0, goal.translation.copy(), start.translation.copy(), None,
                  residual, tau, directions.T @ tau, directions)


def uncompensated_error(
    parallel: Robot, hybrid: HybridRobot | None, target: np.ndarray, w: np.ndarray, k: np.ndarray
) -> np.ndarray:
    """The pose error of the loaded machine commanded to the target itself [m, rad]."""
    if hybrid is None:
        deflection = loaded_equilibrium(parallel, target, force=w[:3], moment=w[3:], k=k.tolist()).deflection
    else:
        deflection = hybrid_equilibrium(hybrid, target[:parallel.n], target[parallel.n:],
                                        force=w[:3], moment=w[3:], k=k.tolist()).deflection
    out: np.ndarray = deflection
    return out


def _commands(
    robot: Robot, q_t: np.ndarray, J_t: np.ndarray, rho_t: np.ndarray, load: np.ndarray, k: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Newton on F(q0, tau) = [J_t^T tau - load; rho(q0) - rho_t + tau / k] = 0 (see the module)."""
    n, m = robot.n, robot.m
    tau = np.linalg.lstsq(J_t.T, load, rcond=None)[0]
    q0 = q_t.copy()
    norm = np.inf
    for _ in range(_NEWTON_ITERATIONS):
        J0, _, rho0, _ = rigid_jacobian(robot, q0)
        F = np.concatenate([J_t.T @ tau - load, (rho0 - rho_t + tau / k)])
        scale = np.concatenate([np.full(n, 1.0 / max(float(np.abs(load).max()), 1.0)), np.ones(m)])
        norm = float(np.abs(F * scale).max())
        if norm <= _NEWTON_TOL:
            check_strokes(robot, rho0)
            return q0, tau
        A = np.zeros((n + m, n + m))
        A[:n, n:] = J_t.T
        A[n:, :n] = J0
        A[n:, n:] = np.diag(1.0 / k)
        step = np.linalg.solve(A, -F)
        cap = min(1.0, 0.2 / max(float(np.abs(step[:n]).max()), 1e-300))
        q0 = q0 + cap * step[:n]
        tau = tau + cap * step[n:]
    check_strokes(robot, rho_t - tau / k)  # lengths out of stroke: the reason it failed
    raise ConvergenceError("compensated commands (Newton)", norm, _NEWTON_ITERATIONS,
                           "the compensated lengths may be out of reach of any pose")


def _check_stable(
    parallel: Robot, hybrid: HybridRobot | None, target: np.ndarray, q0: np.ndarray, command: np.ndarray,
    k: np.ndarray, w: np.ndarray,
) -> None:
    """The statics' stability rule at the target, with the commanded rest lengths.

    Raises:
        LoadCapacityError: ``"unstable"``: the target is an equilibrium, but not a
            stable one (buckling); carries the lowest tangent eigenvalue.
    """
    if hybrid is None:
        chain = parallel.chain()
        springs = spring_stiffness(chain, None)
        system = ElasticSystem(chain, chain.coordinates_from(q0), command, k, springs, w)
        lowest = _lowest_eigenvalue(system, chain_kinematics(chain, chain.coordinates_from(target)))
    else:  # the rule of hybrid.statics: symmetric part for a force, real parts with a moment
        legs = leg_kinematics(hybrid, target[:parallel.n])
        tau = k * (legs.lengths - command)
        K = tangent_stiffness(hybrid, legs, tool_kinematics(hybrid, target), k=k, tau=tau, wrench=w)[0]
        lowest = (float(np.linalg.eigvalsh((K + K.T) / 2)[0]) if not np.any(w[3:])
                  else float(np.linalg.eigvals(K).real.min()))
    if not lowest > 0:
        raise LoadCapacityError("unstable", load_fraction=float("nan"), residual=float("nan"), iterations=0,
                                joint="lowest tangent eigenvalue at the target", value=lowest)


def _null_space(A: np.ndarray) -> np.ndarray:
    """Orthonormal basis (columns) of the null space of the full-row-rank (n, m) matrix A."""
    _, _, vt = np.linalg.svd(A)
    basis: np.ndarray = vt[A.shape[0]:].T
    return basis


def _platform(robot: Robot, q: np.ndarray) -> pin.SE3:
    P, Q, _ = socket_points(robot, q)
    return pin.SE3(Q, P)


def _tool(hybrid: HybridRobot, x: np.ndarray) -> pin.SE3:
    tool = tool_kinematics(hybrid, x, hessians=False)
    return pin.SE3(tool.rotation, tool.position)


def _pose_error(pose: pin.SE3, target: pin.SE3) -> np.ndarray:
    """[p - p_t; log3(R R_t^T)] [m, rad], world axes."""
    out: np.ndarray = np.concatenate([pose.translation - target.translation,
                                      pin.log3(pose.rotation @ target.rotation.T)])
    return out
