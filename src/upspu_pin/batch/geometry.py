r"""The geometry the batch kernels need, read from the loaded Pinocchio model.

The batch path keeps no second copy of the design parameters: everything
comes from ``robot.model`` and ``robot.legs``, so that it works for every
variant and for a user's own URDF that follows the convention.

The passive chain is a serial chain of 1-DOF joints from the world to the
platform. Joint :math:`j` has a fixed placement :math:`(R^0_j, p^0_j)`
relative to joint :math:`j-1` (``model.jointPlacements``), then its motion:
a rotation by :math:`q_j` about the unit axis :math:`a_j` (revolute) or a
translation :math:`q_j a_j` (prismatic), :math:`a_j` in the joint's frame.
The platform frame has a fixed placement :math:`(R_f, p_f)` relative to the
last joint (``model.frames[platform_frame].placement``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConventionError

#: Codes of the joint kinds in :attr:`ChainGeometry.kinds`.
PRISMATIC = 0
REVOLUTE = 1


@dataclass(frozen=True)
class ChainGeometry:
    """Joint placements, axes and attachment points, as contiguous arrays.

    Attributes:
        kinds: (n,) int8, :data:`PRISMATIC` or :data:`REVOLUTE` for each passive joint.
        axes: (n, 3) unit joint axes, each in its joint's frame.
        rotations: (n, 3, 3) rotations of the joint placements, relative to
            the previous passive joint (the world for the first).
        translations: (n, 3) translations of the joint placements [m].
        platform_rotation: (3, 3) rotation of the platform frame in the last joint's frame.
        platform_translation: (3,) its translation [m].
        base_points: (m, 3) U centres B_i in the world frame [m].
        socket_points: (m, 3) S centres r_i in the platform frame [m].
        lower: (n,) passive joint lower limits [m or rad].
        upper: (n,) passive joint upper limits [m or rad].
        length_lower: (m,) shortest leg lengths [m].
        length_upper: (m,) longest leg lengths [m].
    """

    kinds: np.ndarray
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

    @property
    def n(self) -> int:
        """Number of passive joints."""
        return int(self.kinds.shape[0])

    @property
    def m(self) -> int:
        """Number of legs."""
        return int(self.base_points.shape[0])


def chain_geometry(robot: Robot) -> ChainGeometry:
    """Read the batch geometry from ``robot``'s Pinocchio model.

    It is read afresh on every call (a few microseconds), so a model edited
    in place is seen as it is.

    Raises:
        ConventionError: The passive joints do not form one serial chain from
            the world to the platform frame.
    """
    model = robot.model
    chain = robot.passive.joint_ids
    parents = [0, *chain[:-1]]
    for jid, parent in zip(chain, parents):
        if model.parents[jid] != parent:
            raise ConventionError(
                f"{robot.source}: passive joint {model.names[jid]} does not follow "
                f"{model.names[parent]} in one serial chain",
                [model.names[j] for j in chain],
            )
    frame = model.frames[robot.passive.platform_frame]
    if frame.parentJoint != chain[-1]:
        raise ConventionError(
            f"{robot.source}: the platform frame {frame.name} is not on the last passive joint",
            [model.names[j] for j in chain],
        )
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    kinds = np.empty(len(chain), dtype=np.int8)
    axes = np.empty((len(chain), 3))
    for i, (jid, kind) in enumerate(zip(chain, robot.passive.kinds)):
        s = np.asarray(data.joints[jid].S).reshape(6)
        axis = s[3:] if kind == "revolute" else s[:3]
        axes[i] = axis / np.linalg.norm(axis)
        kinds[i] = REVOLUTE if kind == "revolute" else PRISMATIC
    placements = [model.jointPlacements[jid] for jid in chain]
    legs = robot.legs
    return ChainGeometry(
        kinds=kinds,
        axes=axes,
        rotations=np.ascontiguousarray([p.rotation for p in placements], dtype=float),
        translations=np.ascontiguousarray([p.translation for p in placements], dtype=float),
        platform_rotation=np.ascontiguousarray(frame.placement.rotation, dtype=float),
        platform_translation=np.ascontiguousarray(frame.placement.translation, dtype=float),
        base_points=np.ascontiguousarray([leg.base_point for leg in legs], dtype=float),
        socket_points=np.ascontiguousarray([leg.socket_point for leg in legs], dtype=float),
        lower=np.asarray(robot.passive.lower, dtype=float).copy(),
        upper=np.asarray(robot.passive.upper, dtype=float).copy(),
        length_lower=np.array([leg.length_limits[0] for leg in legs]),
        length_upper=np.array([leg.length_limits[1] for leg in legs]),
    )
