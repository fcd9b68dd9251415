r"""The robot's geometry as read-only contiguous arrays, read from the Pinocchio model once.

Everything the fast per-pose path, the batch kernels and the pose-validity
rule need is here, computed once when the :class:`~upspu_pin.description.robot.Robot`
is built and never changed (every array is read-only).

The passive chain is a serial chain of 1-DOF joints from the world to the
platform. Joint :math:`j` has a fixed placement :math:`(R^0_j, p^0_j)`
relative to joint :math:`j-1` (``model.jointPlacements``), then its motion:
a rotation by :math:`q_j` about the unit axis :math:`a_j` (revolute) or a
translation :math:`q_j a_j` (prismatic), :math:`a_j` in the joint's frame.
The platform frame has a fixed placement :math:`(R_f, p_f)` relative to the
last joint (``model.frames[platform_frame].placement``).

Each leg i has its U centre :math:`B_i` (world), its S centre :math:`r'_i`
(platform frame), its stroke, and its U: the rotation of the first U joint's
frame in the world, the two U axes :math:`w_1, w_2` and the leg direction
:math:`p` at zero U angles (in that frame), and the U angle limits.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from functools import cached_property

import numpy as np

#: Code of a prismatic joint in :attr:`RobotGeometry.kinds`.
PRISMATIC = 0
#: Code of a revolute joint in :attr:`RobotGeometry.kinds`.
REVOLUTE = 1


def readonly(values: object, dtype: type = float) -> np.ndarray:
    """A new C-contiguous array of ``values`` that cannot be written to."""
    arr: np.ndarray = np.array(values, dtype=dtype, order="C")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class RobotGeometry:
    r"""Joint placements and axes, attachment points and limits, as read-only arrays.

    Attributes:
        kinds: (n,) int8, :data:`PRISMATIC` or :data:`REVOLUTE` per passive joint.
        axes: (n, 3) unit passive joint axes, each in its joint's frame.
        rotations: (n, 3, 3) rotations of the passive joint placements,
            relative to the previous passive joint (the world for the first).
        translations: (n, 3) translations of those placements [m].
        platform_rotation: (3, 3) rotation of the platform frame in the last joint's frame.
        platform_translation: (3,) its translation [m].
        lower: (n,) passive joint lower limits [m or rad].
        upper: (n,) passive joint upper limits [m or rad].
        base_points: (m, 3) U centres B_i in the world frame [m].
        socket_points: (m, 3) S centres r'_i in the platform frame [m].
        length_lower: (m,) shortest leg lengths, U centre to S centre [m].
        length_upper: (m,) longest leg lengths [m].
        length_offsets: (m,) leg length minus the prismatic joint's value [m].
        u_frames: (m, 3, 3) rotation of each leg's first U joint frame in the world.
        u_axes: (m, 3, 3) per leg the rows w1, w2 (U axes) and p (leg
            direction at zero U angles), in that U frame.
        u_lower: (m, 2) lower limits of the two U joints [rad].
        u_upper: (m, 2) upper limits [rad].
        u_zero_directions: (m, 3) each leg's direction at zero U angles, world frame.
        u_cone_cos: (m,) cosine of the half-angle of a cone about that
            direction inside which both U angles are within their limits
            (see :func:`u_safe_cone`; 2.0 where no such cone is known).
        u_common_axis: () int, the coordinate axis (0, 1, 2) that is every
            leg's zero direction when they all share one (+x, +y or +z), else -1.
        pose_lower: (n + 2m,) ``lower``, ``length_lower`` and ``u_cone_cos``
            stacked: the bounds of one quick test of a pose's passive
            coordinates, leg lengths and U-direction cosines
            (:func:`upspu_pin.kinematics.validity.check_pose`).
        pose_upper: (n + 2m,) ``upper``, ``length_upper`` and +inf stacked.
        forms: (7m, 256) the quadratic forms of the fast path: with
            :math:`g = \mathrm{vec}(H)` the 16 entries of the platform's
            homogeneous placement, row block i gives :math:`d_i = Q r'_i + P - B_i`
            (3 rows), :math:`(Q r'_i) \times d_i` (3) and :math:`\rho_i^2` (1)
            as ``forms @ vec(g g^T)``.
    """

    kinds: np.ndarray
    axes: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    platform_rotation: np.ndarray
    platform_translation: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    base_points: np.ndarray
    socket_points: np.ndarray
    length_lower: np.ndarray
    length_upper: np.ndarray
    length_offsets: np.ndarray
    u_frames: np.ndarray
    u_axes: np.ndarray
    u_lower: np.ndarray
    u_upper: np.ndarray
    u_zero_directions: np.ndarray
    u_cone_cos: np.ndarray
    u_common_axis: np.ndarray
    pose_lower: np.ndarray
    pose_upper: np.ndarray
    forms: np.ndarray

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if value.flags.writeable:
                raise ValueError(f"RobotGeometry.{f.name} must be read-only")

    @property
    def n(self) -> int:
        """Number of passive joints."""
        return int(self.kinds.shape[0])

    @cached_property
    def scalar_bounds(self) -> tuple[list[float], list[float], list[float], list[float], int]:
        """``pose_lower`` and ``pose_upper`` as Python floats, for the one-pose check.

        Split into the first n + m bounds (passive limits, strokes) and the
        last m (the U cones), with ``u_common_axis`` as an int. Computed from
        this geometry's read-only arrays on first use and kept with it (a
        geometry never changes, so neither do they).
        """
        split = self.n + self.m
        lower, upper = self.pose_lower.tolist(), self.pose_upper.tolist()
        return lower[:split], upper[:split], lower[split:], upper[split:], int(self.u_common_axis)

    @property
    def m(self) -> int:
        """Number of legs."""
        return int(self.base_points.shape[0])


def quadratic_forms(sockets: np.ndarray, bases: np.ndarray) -> np.ndarray:
    """The (7m, 256) forms: rows d_i (3), (Q r'_i) x d_i (3), rho_i^2 (1) per leg.

    Every leg at once: each entry is the one product (or difference of two
    products) that ``np.outer`` of the rows would give, and each leg's last
    form the same ``placed.T @ placed``.
    """
    sockets, bases = np.asarray(sockets, dtype=float), np.asarray(bases, dtype=float)
    m = len(sockets)
    one = np.zeros(16)
    one[15] = 1.0  # g[15] = H[3, 3] = 1
    a = np.arange(3)
    rotated = np.zeros((m, 3, 16))  # Q r'_i = rotated[i] @ g
    for k in range(3):
        rotated[:, a, 4 * a + k] = sockets[:, k, None]
    placed = rotated.copy()  # d_i = placed[i] @ g
    placed[:, a, 4 * a + 3] = 1.0  # + P_a
    placed[:, a, 15] = -bases  # - B_ia
    b, c = (a + 1) % 3, (a + 2) % 3
    forms = np.empty((m, 7, 16, 16))
    forms[:, :3] = placed[:, :, :, None] * one
    forms[:, 3:6] = (rotated[:, b, :, None] * placed[:, c, None, :]
                     - rotated[:, c, :, None] * placed[:, b, None, :])
    for i in range(m):
        forms[i, 6] = placed[i].T @ placed[i]
    return forms.reshape(7 * m, 256)


def cross_first(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross products along the first axis of (3, ...) arrays, broadcast: ``np.cross(a, b, axis=0)``.

    The same numbers: each component ``a_j b_k - a_k b_j`` with both products
    rounded, as ``np.cross`` computes it, without its argument handling and axis
    moves (about 20 µs a call on a few vectors, most of a small sweep's or a
    robot's cross products).
    """
    out: np.ndarray = np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                                a[0] * b[1] - a[1] * b[0]])
    return out


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of (k, 3) arrays: ``np.cross(a, b)``, the numbers of :func:`cross_first`."""
    out: np.ndarray = cross_first(a.T, b.T).T
    return out


def u_safe_cone(u_axes: np.ndarray, u_lower: np.ndarray, u_upper: np.ndarray) -> np.ndarray:
    r"""Per leg, the cosine of a cone of directions that the U reaches within its limits.

    For a U whose axes :math:`w_1, w_2` are orthonormal and whose zero
    direction is :math:`p = \pm w_1 \times w_2`, the direction
    :math:`d = e^{\hat w_1 \theta_1} e^{\hat w_2 \theta_2} p` has
    :math:`p \cdot d = \cos\theta_1 \cos\theta_2`; so when the angle
    :math:`\varphi` between d and p is below :math:`\pi/2`, the solution with
    :math:`|\theta_1|, |\theta_2| < \pi/2` has :math:`|\theta_j| \le \varphi`.
    A direction within :math:`\varphi_{safe} = \min_j \min(-lower_j, upper_j)`
    of p is therefore reachable within the limits. Any other U gets 2.0 (no
    cone: every direction is solved exactly).

    Args:
        u_axes: (m, 3, 3) rows w1, w2, p per leg.
        u_lower: (m, 2) lower U limits [rad].
        u_upper: (m, 2) upper U limits [rad].
    """
    out = np.full(len(u_axes), 2.0)
    axes = np.asarray(u_axes, dtype=float).reshape(-1, 3, 3)
    with np.errstate(all="ignore"):  # every leg's products at once; a non-finite one is no cone
        normals = cross_rows(axes[:, 0], axes[:, 1])
        off_axis = cross_rows(normals, axes[:, 2])
    for i, (w1, w2, _) in enumerate(axes):
        orthonormal = (
            abs(float(w1 @ w2)) < 1e-12
            and abs(float(np.linalg.norm(normals[i]) - 1.0)) < 1e-12
            and float(np.linalg.norm(off_axis[i])) < 1e-12
        )
        half_angle = min(-float(u_lower[i, 0]), -float(u_lower[i, 1]),
                         float(u_upper[i, 0]), float(u_upper[i, 1]))
        if orthonormal and 0.0 <= half_angle < 1.5:  # well below pi/2
            out[i] = float(np.cos(half_angle)) * (1 + 1e-12)  # strictly inside, against rounding
    return out
