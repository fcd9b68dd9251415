r"""The robot's geometry packed for the batch kernels: one NamedTuple of arrays.

Nothing here reads the Pinocchio model: every array comes from
:attr:`upspu_pin.description.robot.Robot.geometry`
(:class:`~upspu_pin.description.geometry.RobotGeometry`), which the robot
computes once, when it is built, and never changes (see that module for the
maths of the passive chain and the legs). A robot is immutable, so the packed
geometry of a robot is always its current geometry; another geometry is
another robot (:meth:`~upspu_pin.description.robot.Robot.with_model`).

The package is a :class:`typing.NamedTuple` so that the numba kernel takes
it as one argument (numba types a named tuple of arrays field by field).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from upspu_pin.description.geometry import PRISMATIC, REVOLUTE, RobotGeometry

__all__ = ["PRISMATIC", "REVOLUTE", "Attachments", "KernelGeometry", "kernel_geometry"]


class Attachments(NamedTuple):
    """Where the legs attach: of one robot (m, 3), or per pose (B, m, 3), for many designs in one sweep.

    What moving the legs' attachment points changes of what a sweep reads
    (:func:`upspu_pin.batch.attached.sweep_attached`); the rest of the
    geometry stays the robot's.

    Attributes:
        base_points: (..., m, 3) U centres B_i, world frame [m].
        socket_points: (..., m, 3) S centres r'_i, platform frame [m].
        u_frames: (..., m, 3, 3) the rotations of the legs' first U joint frames.
    """

    base_points: np.ndarray
    socket_points: np.ndarray
    u_frames: np.ndarray


class KernelGeometry(NamedTuple):
    """What the batch kernels need of a robot's geometry.

    Attributes:
        kinds: (n,) int64, :data:`PRISMATIC` or :data:`REVOLUTE` per passive joint.
        shifted: (n,) bool, the joint placement has a nonzero translation.
        turned: (n,) bool, the joint placement has a rotation other than the identity.
        axes: (n, 3) unit passive joint axes, each in its joint's frame.
        rotations: (n, 3, 3) rotations of the passive joint placements.
        translations: (n, 3) their translations [m].
        platform_rotation: (3, 3) the platform frame in the last joint's frame.
        platform_translation: (3,) [m].
        base_points: (m, 3) U centres B_i, world frame [m]; (B, m, 3) per pose
            in a sweep of many designs (:class:`Attachments`; the numpy kernel only).
        socket_points: (m, 3) S centres r'_i, platform frame [m]; likewise.
        lower: (n,) passive joint lower limits [m or rad].
        upper: (n,) upper limits.
        length_lower: (m,) shortest leg lengths [m].
        length_upper: (m,) longest leg lengths [m].
        u_zero_directions: (m, 3) each leg's direction at zero U angles, world frame.
        u_cone_cos: (m,) the cosine of each U's safe cone.

    The last six are the bounds of the validity rule's screen
    (:class:`upspu_pin.kinematics.validity.Screen`), as the robot's geometry has them.
    """

    kinds: np.ndarray
    shifted: np.ndarray
    turned: np.ndarray
    axes: np.ndarray
    rotations: np.ndarray
    translations: np.ndarray
    platform_rotation: np.ndarray
    platform_translation: np.ndarray
    base_points: np.ndarray
    socket_points: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    length_lower: np.ndarray
    length_upper: np.ndarray
    u_zero_directions: np.ndarray
    u_cone_cos: np.ndarray

    @property
    def n(self) -> int:
        """Number of passive joints."""
        return int(self.kinds.shape[0])

    @property
    def m(self) -> int:
        """Number of legs."""
        return int(self.base_points.shape[-2])


def kernel_geometry(geom: RobotGeometry) -> KernelGeometry:
    """Pack ``geom`` for the kernels (the arrays are ``geom``'s own, read-only; a few microseconds)."""
    return KernelGeometry(
        kinds=geom.kinds.astype(np.int64),
        shifted=np.abs(geom.translations).max(axis=1) > 0.0,
        turned=np.abs(geom.rotations - np.eye(3)).reshape(-1, 9).max(axis=1) > 0.0,
        axes=geom.axes,
        rotations=geom.rotations,
        translations=geom.translations,
        platform_rotation=geom.platform_rotation,
        platform_translation=geom.platform_translation,
        base_points=geom.base_points,
        socket_points=geom.socket_points,
        lower=geom.lower,
        upper=geom.upper,
        length_lower=geom.length_lower,
        length_upper=geom.length_upper,
        u_zero_directions=geom.u_zero_directions,
        u_cone_cos=geom.u_cone_cos,
    )
