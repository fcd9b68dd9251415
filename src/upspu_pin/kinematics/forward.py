r"""Forward kinematics of the closed chain: passive coordinates from leg lengths.

Newton's method (Gauss–Newton when m > n) on the leg-length residual
:math:`r(q) = \rho(q) - \rho^*`, with the Jacobian :math:`J_{rigid}` from
Pinocchio frame Jacobians:

.. math:: q \leftarrow q - J_{rigid}^{+} r(q).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, ConvergenceError, UnreachablePoseError
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.rigid import rigid_jacobian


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
    target = np.asarray(leg_lengths, dtype=float)
    if target.shape != (robot.m,) or not np.isfinite(target).all():
        raise ConfigurationError(leg_lengths, f"{robot.m} finite leg lengths [m], one per leg")
    for leg, rho in zip(robot.legs, target.tolist()):
        lo, hi = leg.length_limits
        if not lo <= rho <= hi:
            raise UnreachablePoseError(leg.name, "length [m]", rho, lo, hi)
    if guess is None:
        q = (robot.passive.lower + robot.passive.upper) / 2
    else:
        q = check_passive(robot, guess, limits=False).copy()
    residual = np.inf
    for iteration in range(1, max_iterations + 1):
        J, _, lengths = rigid_jacobian(robot, q)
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
