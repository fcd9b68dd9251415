"""The serial arm's shapes for the viewer, where they are at a hybrid pose, and the tool ellipsoids.

The shapes are the arm URDF's visuals (:meth:`upspu_pin.hybrid.SerialArm.visual_model`,
``package://`` meshes resolved through example-robot-data's share folder),
placed by forward kinematics of the combined model
(:meth:`upspu_pin.hybrid.HybridRobot.model`): a visual on arm joint j moves
with the combined model's joint of that name, one on the arm's base with the
mount frame times ``at``. Meshcat paths: ``arm/<link>`` (beside ``robot/``
of :mod:`upspu_pin.viewer.scene`).

**Meshes embedded.** As for the parallel module
(:func:`upspu_pin.viewer.scene.check_mesh_file`), the page may embed only
meshes inside one root folder, symbolic links resolved. The arm's root is
its own: for an example-robot-data arm, its description folder in the
distribution's share folder (``robots/asr_twodof_description``), found
from the distribution's file list; for an arm from a URDF file, that file's
ROS package or folder (:func:`upspu_pin.viewer.scene.mesh_root`). It applies
to the arm's visuals only.

**Tool ellipsoids.** The translational and rotational blocks of the tool-tip
compliance ``C`` (:func:`upspu_pin.hybrid.tool_compliance`,
``LOCAL_WORLD_ALIGNED`` at the tool tip), centred at the tool tip, by the
definition of :mod:`upspu_pin.viewer.ellipsoids` (model name ``"tool"``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin

from upspu_pin.hybrid.arms import ARMS, SerialArm, example_robot_data_share
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.stiffness import ToolCompliance
from upspu_pin.viewer.ellipsoids import (
    MIN_RADIUS,
    ComplianceEllipsoid,
    Scale,
    ellipsoids_from_compliances,
    resolve_scale,
)
from upspu_pin.viewer.meshes import TriangleMesh, screen_mesh_files
from upspu_pin.viewer.scene import Shape, _corners, _urdf_shape, mesh_root

#: The model name of the tool-tip ellipsoids.
TOOL_MODEL = "tool"
#: The colour of the tool-tip ellipsoids (0xRRGGBB).
TOOL_COLOR = 0xE41A8C
#: The arm's colour where its URDF gives none (Pinocchio's default grey would vanish on the background).
ARM_RGBA = (0.1, 0.55, 0.58, 1.0)
_DEFAULT_GREY = (0.9, 0.9, 0.9, 1.0)


def arm_mesh_root(arm: SerialArm) -> Path | None:
    """The one folder whose meshes the arm's visuals may embed (see the module doc)."""
    entry = ARMS.get(arm.name)
    if entry is not None and arm.source == f"{entry.name} ({entry.urdf})":
        return (example_robot_data_share() / "robots" / Path(entry.urdf).parts[0]).resolve()
    return mesh_root(arm.source)


class ArmShapes:
    """The arm's shapes and their placements at a hybrid configuration.

    Attributes:
        hybrid: The machine.
        shapes: The shapes (paths relative to the ``arm`` node).
        root: The folder the arm's meshes come from (see :func:`arm_mesh_root`).
    """

    def __init__(self, hybrid: HybridRobot) -> None:
        self.hybrid = hybrid
        self._model = hybrid.model  # our own copy, read only
        self._data = self._model.createData()
        arm = hybrid.arm
        screen_mesh_files(arm.visual_urdf, arm.package_dirs, source=arm.source)  # before assimp opens any
        self._geom = arm.visual_model()
        self.root = arm_mesh_root(arm)
        prefix = hybrid.arm_joints[0][: -len(arm.joints[0])] if arm.joints else ""
        reduced = arm.model
        self._joints = [0] + [self._model.getJointId(prefix + reduced.names[j])
                              for j in range(1, reduced.njoints)]
        self._base = pin.SE3(hybrid.at)
        self._mount = self._model.getFrameId(hybrid.mount_frame)
        shapes: list[Shape] = []
        used: set[str] = set()
        meshes: dict[tuple[str, tuple[float, ...]], TriangleMesh] = {}
        for i, obj in enumerate(self._geom.geometryObjects):
            shape = _urdf_shape(obj, i, used, root=self.root, source=arm.source, meshes=meshes)
            if shape is None:
                continue
            if tuple(round(v, 6) for v in shape.rgba) == _DEFAULT_GREY:
                shape = dataclasses.replace(shape, rgba=ARM_RGBA)
            shapes.append(shape)
            used.add(shape.path)
        self.shapes: tuple[Shape, ...] = tuple(shapes)

    def placements(self, q: np.ndarray) -> list[np.ndarray]:
        """World placement (4, 4) of each shape's node at the combined configuration ``q``."""
        model, data = self._model, self._data
        pin.forwardKinematics(model, data, q)
        base = pin.updateFramePlacement(model, data, self._mount) * self._base
        out = []
        for shape in self.shapes:
            obj = self._geom.geometryObjects[shape.index]
            joint = self._joints[obj.parentJoint]
            parent = data.oMi[joint] if joint else base
            out.append(np.asarray((parent * obj.placement).homogeneous))
        return out

    def extent(self, q: np.ndarray) -> np.ndarray:
        """Corners (N, 3) of the shapes' bounding boxes at ``q`` [m] (a mesh counts as its origin)."""
        placements = self.placements(q)
        if not placements:
            return np.empty((0, 3))
        return np.vstack([_corners(s, M) for s, M in zip(self.shapes, placements)])


def tool_ellipsoids(compliance: ToolCompliance, *, scale: Scale = None,
                    min_radius: float = MIN_RADIUS) -> tuple[ComplianceEllipsoid, ...]:
    """The translational and rotational ellipsoids of the tool-tip compliance, at the tool tip.

    Args:
        compliance: From :func:`upspu_pin.hybrid.tool_compliance`.
        scale: See :func:`upspu_pin.viewer.ellipsoids.resolve_scale`.
        min_radius: Drawn radius of degenerate or tiny axes [m].
    """
    scales = resolve_scale(scale, [compliance.C])
    drawn = ellipsoids_from_compliances({TOOL_MODEL: compliance.C}, compliance.tool_position, scales,
                                        min_radius=min_radius)
    return tuple(dataclasses.replace(e, frame=compliance.frame) for e in drawn)
