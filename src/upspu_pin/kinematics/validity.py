r"""The one rule for "is this pose valid?", used by every route.

A pose (passive coordinates q) is valid when

1. every passive coordinate lies within its joint limits (inclusive);
2. every leg length lies within its stroke (inclusive);
3. every leg's U can point the leg at its socket with both U angles within
   their limits (some solution of Paden–Kahan subproblem 2 inside them);
4. J_rigid keeps its rank: :math:`\sigma_{min} > 10^{-6} \sigma_{max}`
   (:data:`SINGULAR_RTOL`).

NaN counts as outside every limit. Each part is one function below, written
once for numpy arrays of any leading shape, so that the per-pose route
(inverse kinematics, every stiffness model, the statics) and both batch
kernels call the same code: the per-pose route through :func:`check_pose`,
which raises the error of the first part that fails, the batch kernels
through :func:`pose_masks`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol, overload

import numpy as np

from upspu_pin.description.geometry import RobotGeometry
from upspu_pin.description.robot import Robot
from upspu_pin.errors import JointLimitError, SingularConfigurationError, UnreachablePoseError

#: A pose is singular when sigma_min <= SINGULAR_RTOL * sigma_max.
#:
#: K = J^T Kq J has condition number cond(J)^2, so the identity C K = I holds
#: only to about cond(J)^2 * 1e-16. With cond(J) < 1e6 every compliance the
#: package returns is accurate to better than 1e-9 relative and C K = I to
#: about 1e-4; beyond that a pose is reported as singular.
SINGULAR_RTOL = 1e-6

#: Subproblem 2 has no real solution when gamma^2 is below this (the U cannot point there).
_GAMMA_SQ_TOL = -1e-9
#: From this many poses on, :func:`u_limit_violations` takes its dot products with BLAS.
_BLAS_ROWS = 64


class Bounds(Protocol):
    """The bounds that the rule reads: a :class:`RobotGeometry`, or the batch kernels' packing of it."""

    @property
    def lower(self) -> np.ndarray:
        """(n,) passive joint lower limits."""

    @property
    def upper(self) -> np.ndarray:
        """(n,) upper limits."""

    @property
    def length_lower(self) -> np.ndarray:
        """(m,) shortest leg lengths [m]."""

    @property
    def length_upper(self) -> np.ndarray:
        """(m,) longest leg lengths [m]."""

    @property
    def u_zero_directions(self) -> np.ndarray:
        """(m, 3) each leg's direction at zero U angles."""

    @property
    def u_cone_cos(self) -> np.ndarray:
        """(m,) the cosines of the U's safe cones."""


def outside(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Elementwise: ``values`` not within ``[lower, upper]`` (NaN is outside)."""
    inside = np.logical_and(np.less_equal(lower, values), np.less_equal(values, upper))
    out: np.ndarray = np.logical_not(inside)
    return out


@overload
def singular(sigma_min: float, sigma_max: float) -> bool: ...


@overload
def singular(sigma_min: np.ndarray, sigma_max: np.ndarray | float) -> np.ndarray: ...


def singular(sigma_min: np.ndarray | float, sigma_max: np.ndarray | float) -> np.ndarray | bool:
    """Elementwise: the rank rule fails (``sigma_min <= SINGULAR_RTOL * sigma_max``, or NaN).

    One expression for arrays (the batch kernels: a bool array) and for
    Python floats (one pose: a bool, with no numpy call): ``x ^ True`` is
    ``not x`` for a bool and ``logical_not`` for a bool array.
    """
    out: np.ndarray | bool = (sigma_min > SINGULAR_RTOL * sigma_max) ^ True
    return out


def u_near(cosine: np.ndarray | float, cone: np.ndarray | float) -> np.ndarray | bool:
    """Elementwise: a leg direction not inside its safe cone (``cosine < cone``, or NaN).

    ``cosine`` is the cosine of the angle between the leg and its U's zero
    direction, ``cone`` the leg's :attr:`RobotGeometry.u_cone_cos`. Inside the
    cone the U reaches within its limits; a near leg's U angles are solved
    exactly (:func:`u_limit_violations`). For arrays and for floats (the
    compiled kernel calls this function too).
    """
    out: np.ndarray | bool = np.logical_not(cosine >= cone)
    return out


def _rotate_onto(w: np.ndarray, p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Paden–Kahan subproblem 1, elementwise over leading axes: angle about unit w turning p onto q."""
    pp = p - w * np.sum(w * p, axis=-1, keepdims=True)
    qq = q - w * np.sum(w * q, axis=-1, keepdims=True)
    out: np.ndarray = np.arctan2(np.sum(w * np.cross(pp, qq), axis=-1), np.sum(pp * qq, axis=-1))
    return out


def u_joint_angles(geom: RobotGeometry, leg_vectors: np.ndarray, *,
                   u_frames: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    r"""Both solutions of every leg's U angles, from the leg vectors :math:`d_i = P_i - B_i`.

    Solves :math:`e^{\hat w_1 \theta_1} e^{\hat w_2 \theta_2} p = \hat d`
    (Paden–Kahan subproblem 2) in each leg's first U frame.

    Args:
        geom: The robot's geometry.
        leg_vectors: (..., m, 3) leg vectors, U centre to S centre, world frame [m].
        u_frames: (..., m, 3, 3) the U frames of each leg vector's own robot
            (designs swept at once, :class:`~upspu_pin.batch.geometry.Attachments`);
            default ``geom.u_frames``, the same for all.

    Returns:
        ``(angles, gamma_sq)``: angles (..., m, 2, 2) [rad], indexed
        [..., leg, solution, U joint]; gamma_sq (..., m), negative (below
        -1e-9) where the U cannot point the leg there at all.
    """
    d = np.asarray(leg_vectors, dtype=float)
    unit = d / np.linalg.norm(d, axis=-1, keepdims=True)
    if u_frames is None:
        target = np.einsum("mji,...mj->...mi", geom.u_frames, unit)  # U frame^T d_hat
    else:  # the same products and sums, with each vector's own frames
        target = np.einsum("...mji,...mj->...mi", u_frames, unit)
    w1, w2, p = geom.u_axes[:, 0], geom.u_axes[:, 1], geom.u_axes[:, 2]
    c = np.sum(w1 * w2, axis=-1)
    w2p = np.sum(w2 * p, axis=-1)
    w1t = np.sum(w1 * target, axis=-1)
    denom = c * c - 1.0
    alpha = (c * w2p - w1t) / denom
    beta = (c * w1t - w2p) / denom
    cross = np.cross(w1, w2)
    gamma_sq = (np.sum(p * p, axis=-1) - alpha**2 - beta**2 - 2 * alpha * beta * c) / np.sum(
        cross * cross, axis=-1
    )
    gamma = np.sqrt(np.maximum(gamma_sq, 0.0))
    solutions = []
    for sign in (1.0, -1.0):
        z = (alpha[..., None] * w1 + beta[..., None] * w2 + (sign * gamma)[..., None] * cross)
        t1 = _rotate_onto(w1, z, target)
        t2 = _rotate_onto(np.broadcast_to(w2, z.shape), np.broadcast_to(p, z.shape), z)
        solutions.append(np.stack([t1, t2], axis=-1))
    return np.stack(solutions, axis=-2), gamma_sq


def _inside_u_limits(geom: RobotGeometry, angles: np.ndarray) -> np.ndarray:
    """(..., m, 2): each solution has both U angles within their limits."""
    inside: np.ndarray = np.logical_not(outside(angles, geom.u_lower[:, None, :], geom.u_upper[:, None, :]))
    return np.asarray(inside.all(axis=-1))


def u_cosines(geom: Bounds, leg_vectors: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """(..., m): the cosine ``(d_i . z_i) / |d_i|`` of each leg with its U's zero direction z_i.

    Args:
        geom: The robot's geometry (its ``u_zero_directions``).
        leg_vectors: (..., m, 3) leg vectors, world frame [m].
        lengths: (..., m) their norms [m].
    """
    d = np.asarray(leg_vectors, dtype=float)
    m = geom.u_zero_directions.shape[0]
    if d.size < 3 * m * _BLAS_ROWS:
        cosine: np.ndarray = np.einsum("mi,...mi->...m", geom.u_zero_directions, d) / lengths
        return cosine
    dots: np.ndarray = _leg_dots(d, geom.u_zero_directions) / lengths
    return dots


def u_limit_violations(
    geom: RobotGeometry, leg_vectors: np.ndarray, lengths: np.ndarray, *,
    near: np.ndarray | None = None, u_frames: np.ndarray | None = None,
) -> np.ndarray:
    """(..., m): no solution of the leg's U angles lies within the U limits.

    Exact (the rule of :func:`u_joint_angles`); a leg whose direction lies in
    the cone of :attr:`RobotGeometry.u_cone_cos` is inside without solving
    (:func:`u_near`; the cone is inscribed in the limits, see
    :func:`upspu_pin.description.geometry.u_safe_cone`), so the angles are
    solved only near the limits.

    Args:
        geom: The robot's geometry.
        leg_vectors: (..., m, 3) leg vectors, world frame [m].
        lengths: (..., m) their norms [m].
        near: (N,) for (N, m, 3) leg vectors: the poses with a leg outside
            its cone, when already known (a batch kernel's screen); else
            computed here.
        u_frames: (..., m, 3, 3) each leg vector's own U frames (see
            :func:`u_joint_angles`); default ``geom``'s.
    """
    d = np.asarray(leg_vectors, dtype=float)
    m = geom.m
    if near is None:
        rows = rows_any(np.asarray(u_near(u_cosines(geom, d, lengths), _cones(geom))).reshape(-1, m))
    else:
        rows = near
    out = np.zeros(d.shape[:-1], dtype=bool)
    if rows.any():
        frames = None if u_frames is None else np.asarray(u_frames).reshape(-1, m, 3, 3)[rows]
        angles, gamma_sq = u_joint_angles(geom, d.reshape(-1, m, 3)[rows], u_frames=frames)
        ok = _inside_u_limits(geom, angles).any(axis=-1) & (gamma_sq >= _GAMMA_SQ_TOL)
        flat = out.reshape(-1, m)  # a view: out is new and contiguous
        flat[rows] = np.logical_not(ok)
    return out


def _cones(geom: Bounds) -> np.ndarray | float:
    """The legs' U cone cosines: one float when all legs share one (3x faster than an (m,) broadcast)."""
    cone = geom.u_cone_cos
    if cone.size and (cone == cone[0]).all():
        return float(cone[0])
    return cone


def _leg_dots(d: np.ndarray, directions: np.ndarray) -> np.ndarray:
    """(..., m): d_i . z_i for leg vectors d (..., m, 3) and one direction z_i (m, 3) per leg.

    ``einsum``'s numbers, faster on big batches: when every leg has the same
    direction and it is a coordinate axis (the generated robots: +z) the
    products are that component of d, exactly; else one BLAS product (equal
    to rounding, which the safe cone's margin absorbs).
    """
    m = directions.shape[0]
    first = directions[0]
    if (directions == first).all():
        axes = np.flatnonzero(first)
        if len(axes) == 1 and first[axes[0]] == 1.0:
            component: np.ndarray = d[..., axes[0]]
            return component
        shared: np.ndarray = (d.reshape(-1, 3) @ first).reshape(d.shape[:-1])
        return shared
    own = np.zeros((m, 3, m))
    own[np.arange(m), :, np.arange(m)] = directions
    each: np.ndarray = (d.reshape(-1, 3 * m) @ own.reshape(3 * m, m)).reshape(d.shape[:-1])
    return each


def rows_any(mask: np.ndarray) -> np.ndarray:
    """``mask.any(axis=-1)`` for an (N, k) mask, column by column (numpy reduces a short last axis slowly)."""
    out = mask[..., 0].copy()
    for j in range(1, mask.shape[-1]):
        out |= mask[..., j]
    return out


def rows_outside(values: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``outside(values, lower, upper).any(axis=-1)`` for (..., k) values, in six numpy calls.

    The columns are made contiguous first: numpy then runs every comparison
    and the reduction over long contiguous rows (a short last axis is slow).
    """
    columns = np.ascontiguousarray(np.moveaxis(values, -1, 0))  # (k, ...)
    shape = (-1,) + (1,) * (columns.ndim - 1)
    inside = np.less_equal(np.reshape(lower, shape), columns)
    np.logical_and(inside, np.less_equal(columns, np.reshape(upper, shape)), out=inside)
    out: np.ndarray = np.logical_not(inside.all(axis=0))
    return out


@dataclass(frozen=True)
class PoseMasks:
    """Which part of the validity rule each pose fails (arrays over poses).

    Attributes:
        outside_joint_limits: A passive coordinate is outside its limits.
        outside_strokes: A leg length is outside its stroke.
        outside_u_limits: A leg's U cannot reach its socket within its limits.
        singular: J_rigid loses rank (or its singular values are NaN).
    """

    outside_joint_limits: np.ndarray
    outside_strokes: np.ndarray
    outside_u_limits: np.ndarray
    singular: np.ndarray


class Screen(NamedTuple):
    """Parts 1, 2 and 4 of the rule, and which poses part 3 must solve (bool arrays over poses).

    What a batch kernel computes of the rule as it goes
    (:func:`screen`, or the compiled kernel's own calls of :func:`outside`,
    :func:`u_near` and :func:`singular`); :func:`pose_masks` then solves
    the U angles of the ``u_near`` poses only.

    Attributes:
        outside_joint_limits: A passive coordinate is outside its limits.
        outside_strokes: A leg length is outside its stroke.
        u_near: A leg lies outside its safe cone (part 3 solves its U angles).
        singular: J_rigid loses rank (or its singular values are NaN).
    """

    outside_joint_limits: np.ndarray
    outside_strokes: np.ndarray
    u_near: np.ndarray
    singular: np.ndarray


def screen(
    geom: Bounds,
    q: np.ndarray,
    lengths: np.ndarray,
    leg_vectors: np.ndarray,
    sigma_min: np.ndarray,
    sigma_max: np.ndarray,
) -> Screen:
    """The :class:`Screen` of N poses (the numpy kernel; the compiled one computes the same).

    Args:
        geom: The robot's geometry (or the kernels' packing of it: the same bounds).
        q: (N, n) passive coordinates.
        lengths: (N, m) leg lengths [m].
        leg_vectors: (N, m, 3) leg vectors [m].
        sigma_min: (N,) smallest singular value of J_rigid.
        sigma_max: (N,) largest.
    """
    return Screen(
        outside_joint_limits=rows_outside(q, geom.lower, geom.upper),
        outside_strokes=rows_outside(lengths, geom.length_lower, geom.length_upper),
        u_near=rows_any(np.asarray(u_near(u_cosines(geom, leg_vectors, lengths), _cones(geom)))),
        singular=np.asarray(singular(sigma_min, sigma_max)),
    )


def pose_masks(
    geom: RobotGeometry,
    q: np.ndarray,
    lengths: np.ndarray,
    leg_vectors: np.ndarray,
    sigma_min: np.ndarray,
    sigma_max: np.ndarray,
) -> PoseMasks:
    """The rule over N poses at once: the :func:`screen`, then part 3 at the near poses.

    Args:
        geom: The robot's geometry.
        q: (N, n) passive coordinates.
        lengths: (N, m) leg lengths [m].
        leg_vectors: (N, m, 3) leg vectors [m].
        sigma_min: (N,) smallest singular value of J_rigid.
        sigma_max: (N,) largest.
    """
    parts = screen(geom, q, lengths, leg_vectors, sigma_min, sigma_max)
    return PoseMasks(
        outside_joint_limits=parts.outside_joint_limits,
        outside_strokes=parts.outside_strokes,
        outside_u_limits=u_limits_at(geom, leg_vectors, lengths, parts.u_near),
        singular=parts.singular,
    )


def u_limits_at(
    geom: RobotGeometry, leg_vectors: np.ndarray, lengths: np.ndarray, near: np.ndarray, *,
    u_frames: np.ndarray | None = None,
) -> np.ndarray:
    """(N,): part 3 per pose, solving the U angles of the ``near`` poses only (the others pass).

    ``u_frames``: (N, m, 3, 3) each pose's own U frames, or None for ``geom``'s
    (see :func:`u_joint_angles`).
    """
    if not near.any():
        return np.zeros(near.shape, dtype=bool)
    return rows_any(u_limit_violations(geom, leg_vectors, lengths, near=near, u_frames=u_frames))


def check_passive_limits(robot: Robot, q: np.ndarray) -> None:
    """Part 1 at one pose.

    Raises:
        JointLimitError: The first passive coordinate outside its limits.
    """
    bad = outside(q, robot.geometry.lower, robot.geometry.upper)
    if bad.any():
        i = int(np.argmax(bad))
        raise JointLimitError(
            robot.passive.joints[i], float(q[i]),
            float(robot.geometry.lower[i]), float(robot.geometry.upper[i]),
        )


def check_legs(robot: Robot, lengths: np.ndarray, leg_vectors: np.ndarray) -> None:
    """Parts 2 and 3 at one pose.

    Args:
        robot: The robot.
        lengths: (m,) leg lengths [m].
        leg_vectors: (m, 3) leg vectors, world frame [m].

    Raises:
        UnreachablePoseError: The first leg out of its stroke, else the first
            whose U cannot reach; it carries the length or the U angle.
    """
    geom = robot.geometry
    check_strokes(robot, lengths)
    bad = u_limit_violations(geom, leg_vectors, lengths)
    if bad.any():
        raise u_limit_error(robot, int(np.argmax(bad)), leg_vectors)


def check_strokes(robot: Robot, lengths: np.ndarray) -> None:
    """Part 2 alone: every leg length within its stroke (also the check of forward kinematics' input).

    Raises:
        UnreachablePoseError: The first leg out of its stroke; it carries the length.
    """
    geom = robot.geometry
    bad = outside(lengths, geom.length_lower, geom.length_upper)
    if bad.any():
        i = int(np.argmax(bad))
        raise UnreachablePoseError(
            robot.legs[i].name, "length [m]", float(lengths[i]),
            float(geom.length_lower[i]), float(geom.length_upper[i]),
        )


def u_limit_error(robot: Robot, leg: int, leg_vectors: np.ndarray) -> UnreachablePoseError:
    """The error for a leg whose U cannot reach: the angle that breaks its limits, or gamma^2."""
    geom = robot.geometry
    angles, gamma_sq = u_joint_angles(geom, leg_vectors)
    name = robot.legs[leg].name
    if not gamma_sq[leg] >= _GAMMA_SQ_TOL:
        return UnreachablePoseError(
            name, "U reach gamma^2 (no U angles point the leg there)", float(gamma_sq[leg]), 0.0, float("inf")
        )
    lower, upper = geom.u_lower[leg], geom.u_upper[leg]
    excess = np.maximum(np.maximum(lower - angles[leg], angles[leg] - upper), 0.0)
    best = int(np.argmin(excess.sum(axis=-1)))  # the solution closest to the limits
    k = int(np.argmax(excess[best] > 0))
    return UnreachablePoseError(
        name, f"{robot.legs[leg].joints[k]} angle [rad]", float(angles[leg, best, k]),
        float(lower[k]), float(upper[k]),
    )


def check_regular(sigma: np.ndarray) -> None:
    """Part 4 at one pose, from the singular values (largest first).

    Raises:
        SingularConfigurationError: sigma_min <= SINGULAR_RTOL * sigma_max;
            the error carries sigma_min.
    """
    smax, smin = float(sigma[0]), float(sigma[-1])  # Python floats: singular() makes no numpy call
    if singular(smin, smax):
        raise SingularConfigurationError(smin, smax, SINGULAR_RTOL * smax)


def check_pose(
    robot: Robot,
    q: np.ndarray,
    *,
    lengths: np.ndarray,
    leg_vectors: np.ndarray,
    sigma: np.ndarray | None = None,
) -> None:
    """The whole rule at one pose, parts in order; raises the first that fails.

    Args:
        robot: The robot.
        q: (n,) passive coordinates.
        lengths: (m,) leg lengths [m].
        leg_vectors: (m, 3) leg vectors, world frame [m].
        sigma: Singular values of J_rigid, largest first (part 4 is skipped
            when None: inverse kinematics does not need J).

    Raises:
        JointLimitError: A passive coordinate is outside its limits.
        UnreachablePoseError: A leg is outside its stroke, or a U angle outside its limits.
        SingularConfigurationError: J_rigid is singular (part 4).
    """
    geom = robot.geometry
    if _any_near_a_bound(geom, q, lengths, leg_vectors):
        check_passive_limits(robot, q)
        check_legs(robot, lengths, leg_vectors)
    if sigma is not None:
        check_regular(sigma)


def _any_near_a_bound(
    geom: RobotGeometry, q: np.ndarray, lengths: np.ndarray, leg_vectors: np.ndarray
) -> bool:
    """Whether parts 1-3 need a closer look at one pose: one test against the stacked bounds.

    The values ``(q, lengths, cosines)`` are compared with
    ``[pose_lower, pose_upper]`` as :func:`outside` compares them (inclusive,
    NaN outside), in Python floats: for one pose, 10 to 20 comparisons cost
    less than one numpy call each. The passive limits and the strokes are
    thus compared exactly as in parts 1 and 2; the U directions against their
    safe cones (inside a cone, the U reaches within its limits, see
    :func:`u_limit_violations`), with the cosine ``(d . z) / |d|``
    (exact dot products for a common coordinate axis; else to rounding, which
    the cones' margin absorbs). A leg of zero length (possible only with a
    stroke that reaches zero) is looked at closer rather than divided by.
    False means parts 1-3 hold; True means :func:`check_passive_limits` and
    :func:`check_legs` decide (and raise), so the answer is the rule's either way.
    """
    lower, upper, cone_lower, cone_upper, axis = geom.scalar_bounds
    rho = lengths.tolist()
    for value, lo, hi in zip(q.tolist() + rho, lower, upper):
        if not lo <= value <= hi:  # False for NaN too
            return True
    if axis >= 0:
        dots = leg_vectors[:, axis].tolist()  # exact dot products with a coordinate axis
    else:
        dots = (geom.u_zero_directions * leg_vectors).sum(axis=1).tolist()
    for dot, r, lo, hi in zip(dots, rho, cone_lower, cone_upper):
        if not (r > 0.0 and lo <= dot / r <= hi):  # IEEE division, as numpy's: the same cosines
            return True
    return False
