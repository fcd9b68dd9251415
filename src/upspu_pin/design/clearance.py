r"""Clearance between the legs and the passive column, and the installation-space radius.

Each leg is modelled as a capsule of radius :math:`r_{leg}` (the design's
``leg_radius``: the housing's radius; the rod is thinner) around the segment
from its U centre :math:`B_i` to its S centre :math:`S_i`; the passive column
as a capsule of radius :math:`r_{col}` (default :math:`1.4\,r_{leg}`, the
column of the family's URDF) around the vertical segment from the base plane
(the height of the U centres) up to the platform centre P. A capsule contains
its cylinder, so the clearances below are conservative (never larger than the
cylinders' own).

* **leg–leg clearance**: :math:`\min_{i<j} d(\overline{B_iS_i}, \overline{B_jS_j}) - 2 r_{leg}`;
* **leg–column clearance**: :math:`\min_i d(\overline{B_iS_i}, \text{column}) - r_{leg} - r_{col}`;
* **installation-space radius**: the radius, about the world z axis, of the
  smallest vertical cylinder that contains every leg's and the column's
  capsule: :math:`\max` over the segments' end points of their horizontal
  distance to the axis, plus the capsule's radius (a segment's horizontal
  distance is convex along it, so its maximum is at an end).

d is the distance between two segments, in closed form (Ericson, *Real-Time
Collision Detection*, 2005, §5.1.9). Negative clearance means overlap. The
strokes and U-joint limits are the validity rule's
(:mod:`upspu_pin.kinematics.validity`), not repeated here.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, ParameterError
from upspu_pin.kinematics.coordinates import check_passive
from upspu_pin.kinematics.inverse import platform_pose

#: The family's column radius, in leg radii (``passive_leg.xacro``).
COLUMN_RADIUS_FACTOR = 1.4
_EPS = 1e-18


def segment_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Distance between the segments p1–q1 and p2–q2, elementwise over leading axes [m].

    Args:
        p1: (..., 3) first ends of the first segments [m].
        q1: (..., 3) second ends of the first segments [m].
        p2: (..., 3) first ends of the second segments [m].
        q2: (..., 3) second ends of the second segments [m].

    Returns:
        (...,) the distances (zero-length segments are points).
    """
    d1, d2, r = q1 - p1, q2 - p2, p1 - p2
    a = np.einsum("...i,...i->...", d1, d1)
    e = np.einsum("...i,...i->...", d2, d2)
    b = np.einsum("...i,...i->...", d1, d2)
    c = np.einsum("...i,...i->...", d1, r)
    f = np.einsum("...i,...i->...", d2, r)
    a_safe, e_safe = np.where(a > _EPS, a, 1.0), np.where(e > _EPS, e, 1.0)
    denom = a * e - b * b
    parallel = denom <= 1e-12 * a * e
    s = np.where(parallel, 0.0, np.clip((b * f - c * e) / np.where(parallel, 1.0, denom), 0.0, 1.0))
    t = (b * s + f) / e_safe
    # t outside [0, 1]: clamp it and recompute s for the clamped t
    s_low, s_high = np.clip(-c / a_safe, 0.0, 1.0), np.clip((b - c) / a_safe, 0.0, 1.0)
    s = np.where(t < 0, s_low, np.where(t > 1, s_high, s))
    t = np.clip(t, 0.0, 1.0)
    # degenerate segments
    point1, point2 = a <= _EPS, e <= _EPS
    t = np.where(point2, 0.0, np.where(point1, np.clip(f / e_safe, 0.0, 1.0), t))
    s = np.where(point1, 0.0, np.where(point2, s_low, s))
    gap = (p1 + s[..., None] * d1) - (p2 + t[..., None] * d2)
    out: np.ndarray = np.sqrt(np.einsum("...i,...i->...", gap, gap))
    return out


@dataclass(frozen=True)
class Clearance:
    """Clearances and installation-space radius at N poses.

    Attributes:
        q: (N, n) passive coordinates [m, rad].
        leg_leg: (N,) the smallest leg–leg clearance [m] (negative: overlap).
        closest_legs: (N, 2) the leg indices of that pair (in ``robot.legs`` order).
        leg_column: (N,) the smallest leg–column clearance [m].
        closest_leg: (N,) the leg index of that pair.
        installation_radius: (N,) the installation-space radius about the world z axis [m].
        leg_radius: The legs' capsule radius [m].
        column_radius: The column's capsule radius [m].
    """

    q: np.ndarray
    leg_leg: np.ndarray
    closest_legs: np.ndarray
    leg_column: np.ndarray
    closest_leg: np.ndarray
    installation_radius: np.ndarray
    leg_radius: float
    column_radius: float

    @property
    def min_leg_leg(self) -> float:
        """The smallest leg–leg clearance over the poses [m]."""
        return float(self.leg_leg.min())

    @property
    def min_leg_column(self) -> float:
        """The smallest leg–column clearance over the poses [m]."""
        return float(self.leg_column.min())

    @property
    def max_installation_radius(self) -> float:
        """The installation-space radius that every pose fits in [m]."""
        return float(self.installation_radius.max())


def _radius(name: str, value: float | None, default: float | None) -> float:
    chosen = value if value is not None else default
    if chosen is None:
        raise ParameterError(name, value, "a radius [m] (the robot has no design parameters to take it from)")
    if not (isinstance(chosen, (int, float)) and not isinstance(chosen, bool) and 0.0 <= chosen < 10.0):
        raise ParameterError(name, chosen, "a radius in [0, 10) m")
    return float(chosen)


def leg_segments(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The legs' U and S centres and the platform centre at each pose (no validity check).

    Args:
        robot: The robot.
        q: (N, n) passive coordinates [m, rad].

    Returns:
        ``(B, S, P)``: (N, m, 3) U centres, (N, m, 3) S centres and (N, 3) platform centres [m].
    """
    P, Q = platform_poses(robot, q)
    S = socket_centres(robot.geometry.socket_points, P, Q)
    return np.broadcast_to(robot.geometry.base_points, S.shape), S, P


def platform_poses(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P, Q)``: (N, 3) platform centres [m] and (N, 3, 3) rotations at poses ``q`` (N, n).

    They depend on the passive chain only, not on where the legs attach:
    a fast-route design's are its template's (:mod:`upspu_pin.design.builder`).
    """
    P = np.empty((len(q), 3))
    Q = np.empty((len(q), 3, 3))
    for i, pose in enumerate(q):
        P[i], Q[i] = platform_pose(robot, pose)
    return P, Q


def socket_centres(socket_points: np.ndarray, P: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """(N, m, 3) the S centres in the world frame [m], of (m, 3) socket points at platform poses P, Q."""
    S = np.empty((len(P), len(socket_points), 3))
    for i in range(len(P)):
        S[i] = P[i] + socket_points @ Q[i].T  # as kinematics.inverse.socket_points computes them
    return S


def clearances(
    robot: Robot,
    q: Sequence[Sequence[float]] | Sequence[float] | np.ndarray,
    *,
    leg_radius: float | None = None,
    column_radius: float | None = None,
) -> Clearance:
    """Leg–leg and leg–column clearance and the installation-space radius at poses ``q``.

    Args:
        robot: The robot.
        q: (N, n) passive coordinates [m, rad], or one pose (n,). Limits are
            not checked (combine with the sweep's ``valid``).
        leg_radius: The legs' radius [m]; default ``robot.params.leg_radius``.
        column_radius: The column's radius [m]; default 1.4 × the leg radius.

    Raises:
        ConfigurationError: ``q`` is not (N, n) finite coordinates.
        ParameterError: A radius is bad, or missing for a robot without design parameters.
    """
    r_leg, r_col = _radii(robot, leg_radius, column_radius)
    poses = _poses(robot, q)
    _, S, P = leg_segments(robot, poses)
    return clearance_of(poses, robot.geometry.base_points, S, P, leg_radius=r_leg, column_radius=r_col)


def clearance_of(q: np.ndarray, base_points: np.ndarray, S: np.ndarray, P: np.ndarray, *,
                 leg_radius: float, column_radius: float) -> Clearance:
    """The :class:`Clearance` at poses ``q`` (N, n) of legs from ``base_points`` (m, 3) to S (N, m, 3).

    The arithmetic of :func:`clearances`, on the legs' segments (:func:`leg_segments`)
    and the checked radii [m].
    """
    B = np.broadcast_to(base_points, S.shape)
    base_z = float(base_points[:, 2].mean())
    foot = P.copy()
    foot[:, 2] = base_z
    m = base_points.shape[0]
    pairs = list(itertools.combinations(range(m), 2))
    if pairs:
        i, j = np.array(pairs).T
        between = segment_distance(B[:, i], S[:, i], B[:, j], S[:, j]) - 2 * leg_radius
        which = np.argmin(between, axis=1)
        leg_leg = between[np.arange(len(q)), which]
        closest = np.array(pairs)[which]
    else:
        leg_leg, closest = np.full(len(q), np.inf), np.zeros((len(q), 2), dtype=int)
    column = segment_distance(B, S, foot[:, None], P[:, None]) - leg_radius - column_radius
    return Clearance(
        q=q, leg_leg=leg_leg, closest_legs=closest, leg_column=column.min(axis=1),
        closest_leg=np.argmin(column, axis=1),
        installation_radius=radius_of(base_points, S, P, leg_radius=leg_radius, column_radius=column_radius),
        leg_radius=leg_radius, column_radius=column_radius,
    )


def installation_radius(
    robot: Robot,
    q: Sequence[Sequence[float]] | Sequence[float] | np.ndarray,
    *,
    leg_radius: float | None = None,
    column_radius: float | None = None,
) -> np.ndarray:
    """(N,) the installation-space radius at poses ``q`` [m]: :func:`clearances`' own, without the clearances.

    Args and raises: those of :func:`clearances`.
    """
    r_leg, r_col = _radii(robot, leg_radius, column_radius)
    _, S, P = leg_segments(robot, _poses(robot, q))
    return radius_of(robot.geometry.base_points, S, P, leg_radius=r_leg, column_radius=r_col)


def _radii(robot: Robot, leg_radius: float | None, column_radius: float | None) -> tuple[float, float]:
    return radii(leg_radius, column_radius, default=robot.params.leg_radius if robot.params else None)


def radii(leg_radius: float | None, column_radius: float | None, *,
          default: float | None) -> tuple[float, float]:
    """The legs' and the column's radius [m], checked (a column of 1.4 leg radii by default).

    Args:
        leg_radius: The legs' radius [m], or None for ``default`` (a robot's ``params.leg_radius``).
        column_radius: The column's [m], or None for 1.4 leg radii.
        default: The legs' radius when ``leg_radius`` is None (None: the robot has none).

    Raises:
        ParameterError: A radius is bad, or missing.
    """
    r_leg = _radius("leg_radius", leg_radius, default)
    return r_leg, _radius("column_radius", column_radius, COLUMN_RADIUS_FACTOR * r_leg)


def _poses(robot: Robot, q: Sequence[Sequence[float]] | Sequence[float] | np.ndarray) -> np.ndarray:
    """(N, n) checked passive coordinates of one pose or many (limits not checked)."""
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(q, f"(N, {robot.n}) passive coordinates") from None
    poses = arr[None, :] if arr.ndim == 1 else arr
    if poses.ndim != 2 or poses.shape[0] == 0:
        raise ConfigurationError(q, f"(N, {robot.n}) passive coordinates")
    return np.array([check_passive(robot, pose, limits=False) for pose in poses])


def radius_of(base_points: np.ndarray, S: np.ndarray, P: np.ndarray, *, leg_radius: float,
              column_radius: float) -> np.ndarray:
    """(N,) the radius of the vertical cylinder about z holding every leg's and the column's capsule [m].

    The arithmetic of :func:`installation_radius`, on legs from ``base_points``
    (m, 3) to S (N, m, 3), the platform at P (N, 3), and the checked radii [m].
    """
    ends = np.concatenate([np.broadcast_to(base_points, S.shape), S], axis=1)
    horizontal = np.hypot(ends[..., 0], ends[..., 1])
    radius: np.ndarray = np.maximum(horizontal.max(axis=1) + leg_radius,
                                    np.hypot(P[:, 0], P[:, 1]) + column_radius)
    return radius
