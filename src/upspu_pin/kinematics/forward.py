r"""Forward kinematics of the closed chain: passive coordinates from leg lengths.

Newton's method (Gauss–Newton when m > n) on the leg-length residual
:math:`r(q) = \rho(q) - \rho^*`, with the Jacobian :math:`J_{rigid}` from
Pinocchio frame Jacobians:

.. math:: q \leftarrow q - J_{rigid}^{+} r(q).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, ConvergenceError, ParameterError
from upspu_pin.kinematics.coordinates import check_passive, real_vector
from upspu_pin.kinematics.rigid import rigid_jacobian
from upspu_pin.kinematics.validity import check_strokes


@dataclass(frozen=True)
class ForwardSolution:
    """The result of :func:`forward_kinematics`.

    Attributes:
        q: Passive coordinates [m, rad], in ``passive_joints`` order.
        residual: Largest leg-length error at ``q`` [m].
        iterations: Newton iterations used.
        passive_joints: Names of the coordinates.
    """

    q: np.ndarray
    residual: float
    iterations: int
    passive_joints: tuple[str, ...]


def forward_kinematics(
    robot: Robot,
    leg_lengths: Sequence[float] | np.ndarray,
    *,
    guess: Sequence[float] | np.ndarray | None = None,
    tol: float = 1e-13,
    max_iterations: int = 50,
) -> ForwardSolution:
    """Passive coordinates that give the leg lengths ``leg_lengths``.

    Args:
        robot: The robot.
        leg_lengths: One length per leg [m].
        guess: Starting passive coordinates [m, rad]; the middle of the
            passive joint ranges if omitted.
        tol: Convergence threshold on the largest leg-length error [m].
        max_iterations: Newton iterations before giving up.

    Returns:
        The solution, with its residual.

    Raises:
        ConfigurationError: Wrong number of lengths, or NaN/inf.
        UnreachablePoseError: A length is outside its leg's stroke.
        ConvergenceError: No convergence; carries the residual.
    """
    expected = f"{robot.m} finite leg lengths [m], one per leg"
    target = real_vector(leg_lengths, robot.m, expected)
    if not np.isfinite(target).all():
        raise ConfigurationError(leg_lengths, expected)
    check_strokes(robot, target)
    geom = robot.geometry
    if isinstance(tol, bool) or not isinstance(tol, numbers.Real) or not 0 < tol < math.inf:
        raise ParameterError("tol", tol, "a leg-length tolerance [m] > 0, for example 1e-13")
    if (isinstance(max_iterations, bool) or not isinstance(max_iterations, numbers.Integral)
            or max_iterations < 1):
        raise ParameterError("max_iterations", max_iterations, "a whole number >= 1")
    q = (geom.lower + geom.upper) / 2 if guess is None else check_passive(robot, guess, limits=False)
    residual = np.inf
    for iteration in range(1, max_iterations + 1):
        J, _, lengths, _ = rigid_jacobian(robot, q)
        r = lengths - target
        residual = float(np.abs(r).max())
        if not np.isfinite(residual):
            break
        if residual <= tol:
            return ForwardSolution(q.copy(), residual, iteration - 1, robot.passive_joints)
        step = np.linalg.lstsq(J, r, rcond=None)[0]
        scale = min(1.0, 0.5 / max(float(np.abs(step).max()), 1e-300))  # trust region
        q = q - scale * step
    raise ConvergenceError(
        "forward kinematics", residual, max_iterations,
        "the lengths may not be reachable from this guess; try a guess closer to the pose",
    )
