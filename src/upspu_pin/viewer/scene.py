"""The robot's shapes for the viewer, and where they are at a closed-chain pose.

The shapes are the URDF's visuals (cylinders, spheres, boxes, meshes), read
with Pinocchio's visual GeometryModel and placed by forward kinematics of the
full configuration from :func:`upspu_pin.inverse_kinematics`, so every leg
meets its socket. A URDF without visuals gets primitives instead: base and
platform discs and a sphere per socket.

Every UPS leg, and the passive column (a passive prismatic joint whose range
is a length, such as ``passive_pz``), is drawn as a telescope sized from its
limits (:mod:`upspu_pin.viewer.telescope`), never with the URDF's
fixed-length housing, rod and column visuals: those hold together only over
part of the stroke.

Meshcat paths, under the viewer's ``robot`` node: ``base``,
``passive/<link>``, ``passive/column/{housing, stage_<k>, rod}``,
``platform/disc``, ``legs/<leg>/{u_joint, housing, stage_<k>, rod,
socket}``; other links go to ``parts/<link>``. Each node holds a rigid
placement (animated); its ``shape`` child holds the geometry and a fixed
local transform (meshcat's cylinders lie along y, URDF's along z).

The viewer keeps its own copy of the Pinocchio model and its own data
(scratch space that belongs to this drawing only).
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ModelFileError
from upspu_pin.kinematics.inverse import ClosedChainPose
from upspu_pin.viewer.meshes import TriangleMesh, display_mesh, meshcat_geometry, screen_mesh_files
from upspu_pin.viewer.telescope import Telescope, telescope

_Y_TO_Z = np.array([[1.0, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]])  # Rx(+90 deg)
_MESH_SUFFIXES = (".stl", ".obj", ".dae")
_RULES = (
    (re.compile(r"^base_link$"), "base"),
    (re.compile(r"^platform$"), "platform/disc"),
    (re.compile(r"^passive_link_(\w+)$"), "passive/{0}"),
    (re.compile(r"^(leg\d+)_cross$"), "legs/{0}/u_joint"),
    (re.compile(r"^(leg\d+)_(housing|rod)$"), "legs/{0}/{1}"),
    (re.compile(r"^closing_(leg\d+)_2$"), "legs/{0}/socket"),
)

#: Camera direction from its target (world frame), margin around the robot's
#: bounding sphere, and vertical field of view [deg].
CAMERA_DIRECTION = (1.0, 0.75, 0.6)
CAMERA_MARGIN = 1.08
CAMERA_FOV = 40.0
#: Telescopes: least overlap of consecutive stages [m]; collapsed, the housings
#: of a leg end this many housing radii short of its S centre (outside the
#: socket sphere, under the platform), those of the column short of the
#: platform centre (inside the passive joint drawn there).
STAGE_OVERLAP = 0.01
LEG_CLEARANCE = 2.0
COLUMN_CLEARANCE = 1.0


@dataclass(frozen=True)
class CameraView:
    """Where the viewer's camera is, in the world frame (z up).

    Attributes:
        target: The point looked at [m].
        position: The camera's position [m].
        fov: Vertical field of view [deg].
    """

    target: np.ndarray
    position: np.ndarray
    fov: float


def camera_view(points: np.ndarray, *, fov: float = CAMERA_FOV) -> CameraView:
    """The camera that frames ``points`` (N, 3) [m], seen from ``CAMERA_DIRECTION``.

    It looks at the centre of their bounding box, from far enough that the
    box's circumscribed sphere (times ``CAMERA_MARGIN``) fits the vertical
    field of view, so every point is on screen whatever the aspect (>= 1).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 0.1) * CAMERA_MARGIN
    direction = np.asarray(CAMERA_DIRECTION) / np.linalg.norm(CAMERA_DIRECTION)
    distance = radius / np.sin(np.radians(fov) / 2)
    return CameraView(target, target + direction * distance, fov)


@dataclass(frozen=True)
class Shape:
    """One visual shape.

    Attributes:
        path: Meshcat path under the robot node.
        geometry: ``"cylinder"`` (along its local z), ``"sphere"``, ``"box"`` or ``"mesh"``.
        size: cylinder (radius, length), sphere (radius,), box (x, y, z) lengths,
            mesh the URDF's scale (x, y, z), already applied to ``mesh``'s vertices.
        rgba: Colour and opacity, each in [0, 1].
        index: Index in the visual GeometryModel, or -1 for a shape of the viewer's own.
        mesh_file: The mesh file, for ``"mesh"``.
        mesh: The triangles drawn, for ``"mesh"`` (:func:`upspu_pin.viewer.meshes.display_mesh`;
            one object for every shape of the same file and scale).
        from_base: For a cylinder, it runs from its node's origin along +z
            (a telescope stage), instead of being centred on it.
    """

    path: str
    geometry: str
    size: tuple[float, ...]
    rgba: tuple[float, float, float, float]
    index: int = -1
    mesh_file: str = ""
    from_base: bool = False
    mesh: TriangleMesh | None = field(default=None, compare=False, repr=False)

    @property
    def color(self) -> int:
        """The colour as 0xRRGGBB."""
        r, g, b = (round(255 * min(max(v, 0.0), 1.0)) for v in self.rgba[:3])
        return (r << 16) | (g << 8) | b


@dataclass(frozen=True)
class TelescopicLink:
    """A leg or the passive column, drawn as a telescope.

    Attributes:
        name: The leg's name, or ``"column"``.
        telescope: Its stages.
        paths: Meshcat paths of the stages, housing first, rod last.
    """

    name: str
    telescope: Telescope
    paths: tuple[str, ...]


class RobotShapes:
    """The shapes of a robot and their placements at a pose.

    Attributes:
        robot: The robot.
        shapes: The shapes, in drawing order.
        from_urdf: True for the URDF's visuals, False for primitives.
        links: The telescopic links (every leg, then the passive column if any).
    """

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self._model = robot.model  # our own copy, read only
        self._data = self._model.createData()
        self._geom: Any = None
        self._gdata: Any = None
        self._columns = _column_joints(robot)
        radii: dict[str, float] = {}
        shapes = self._from_urdf(radii)
        self.from_urdf = bool(shapes)
        if not shapes:
            shapes = _primitive_shapes(robot)
        self.links, stages = self._telescopes(radii)
        self.shapes: tuple[Shape, ...] = (*shapes, *stages)

    # ------------------------------------------------------------- building
    def _from_urdf(self, radii: dict[str, float]) -> list[Shape]:
        robot = self.robot
        dirs = [str(Path(robot.source).resolve().parent)] if Path(robot.source).is_file() else []
        screen_mesh_files(robot.urdf, dirs, source=robot.source)  # before assimp opens any
        try:
            geom = pin.buildGeomFromUrdfString(
                self._model, robot.urdf, pin.GeometryType.VISUAL, package_dirs=dirs
            )
        except (ValueError, RuntimeError):
            return []
        replaced = {self._model.names[j] for j, _ in self._columns}
        shapes: list[Shape] = []
        used: set[str] = set()
        meshes: dict[tuple[str, tuple[float, ...]], TriangleMesh] = {}
        for i, obj in enumerate(geom.geometryObjects):
            link = re.sub(r"_\d+$", "", obj.name)
            joint = self._model.names[obj.parentJoint]
            telescoped = re.match(r"^leg\d+_(housing|rod)$", link) or (
                joint in replaced and link.startswith("passive_link_"))
            if telescoped:  # drawn as a telescope: remember the radius only
                if type(obj.geometry).__name__ == "Cylinder":
                    key = "column" if joint in replaced else link.split("_")[1]
                    radii.setdefault(key, float(obj.geometry.radius))
                continue
            shape = _urdf_shape(obj, i, used, root=mesh_root(robot.source), source=robot.source,
                                meshes=meshes)
            if shape is not None:
                shapes.append(shape)
                used.add(shape.path)
        self._geom, self._gdata = geom, geom.createData()
        return shapes

    def _telescopes(self, radii: dict[str, float]) -> tuple[tuple[TelescopicLink, ...], list[Shape]]:
        links: list[TelescopicLink] = []
        shapes: list[Shape] = []
        r_leg, r_rod = radii.get("housing", _LEG_R), radii.get("rod", 0.6 * _LEG_R)
        for leg in self.robot.legs:
            lower, upper = leg.length_limits
            t = _sized(lower, upper, r_leg, r_rod, LEG_CLEARANCE)
            links.append(_link(leg.name, f"legs/{leg.name}", t, shapes, _HOUSING_SHADES, _ROD))
        for _, k in self._columns:
            r = radii.get("column", 1.4 * _LEG_R)
            lower, upper = float(self.robot.passive.lower[k]), float(self.robot.passive.upper[k])
            t = _sized(lower, upper, r, 0.5 * r, COLUMN_CLEARANCE)
            links.append(_link("column", "passive/column", t, shapes, _COLUMN_SHADES, _COLUMN_ROD))
        return tuple(links), shapes

    # ------------------------------------------------------------- placing
    def placements(self, pose: ClosedChainPose) -> list[np.ndarray]:
        """World placement (4, 4, rigid) of each shape's node at ``pose``, in ``shapes`` order."""
        model, data = self._model, self._data
        pin.forwardKinematics(model, data, pose.q)
        pin.updateFramePlacements(model, data)
        if self.from_urdf:
            pin.updateGeometryPlacements(model, data, self._geom, self._gdata)
            out = [np.asarray(self._gdata.oMg[s.index].homogeneous)
                   for s in self.shapes if s.index >= 0]
        else:
            out = self._primitive_placements()
        for base, tip, link in zip(*self._link_ends(), self.links):
            axis = tip - base
            length = float(np.linalg.norm(axis))
            R = _rotation_onto_z(axis / length if length > 0 else np.array([0.0, 0.0, 1.0]))
            for start, _ in link.telescope.spans(length):
                out.append(_frame(base + start * R[:, 2], R))
        return out

    def link_ends(self, pose: ClosedChainPose) -> list[tuple[np.ndarray, np.ndarray]]:
        """(base end, tip end) in the world [m] of each telescopic link at ``pose``."""
        pin.forwardKinematics(self._model, self._data, pose.q)
        pin.updateFramePlacements(self._model, self._data)
        return list(zip(*self._link_ends()))

    def platform_center(self, pose: ClosedChainPose) -> np.ndarray:
        """The platform centre P at ``pose``, in the world [m] (3,)."""
        pin.forwardKinematics(self._model, self._data, pose.q)
        frame = self.robot.passive.platform_frame
        placement = pin.updateFramePlacement(self._model, self._data, frame)
        return np.asarray(placement.translation).copy()

    def extent(self, pose: ClosedChainPose) -> np.ndarray:
        """Corners (N, 3) of every shape's bounding box at ``pose``, in the world [m]."""
        return np.vstack([_corners(s, M) for s, M in zip(self.shapes, self.placements(pose))])

    def _link_ends(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        data = self._data
        bases = [data.oMi[leg.joint_ids[0]].translation.copy() for leg in self.robot.legs]
        tips = [data.oMf[leg.tip_frame].translation.copy() for leg in self.robot.legs]
        for j, _ in self._columns:
            parent = self._model.parents[j]
            zero = data.oMi[parent] * self._model.jointPlacements[j]
            bases.append(zero.translation.copy())
            tips.append(data.oMi[j].translation.copy())
        return bases, tips

    def _primitive_placements(self) -> list[np.ndarray]:
        data = self._data
        platform = data.oMf[self.robot.passive.platform_frame]
        out = [np.eye(4), np.asarray(platform.homogeneous)]
        out += [_frame(data.oMf[leg.socket_frame].translation, np.eye(3)) for leg in self.robot.legs]
        return out


def local_transform(shape: Shape) -> np.ndarray:
    """The fixed transform of a shape's ``shape`` child node (4, 4)."""
    if shape.geometry == "cylinder":
        M = _Y_TO_Z.copy()
        if shape.from_base:
            M[2, 3] = shape.size[1] / 2
        return M
    return np.eye(4)  # a mesh's vertices are scaled already


def meshcat_object(shape: Shape, *, opacity: float | None = None) -> tuple[Any, Any]:
    """Meshcat geometry and material for ``shape`` (imports meshcat); ``opacity`` overrides its own."""
    import meshcat.geometry as g

    alpha = float(shape.rgba[3] if opacity is None else opacity)
    material = g.MeshLambertMaterial(color=shape.color, opacity=alpha, transparent=bool(alpha < 1.0))
    if shape.geometry == "cylinder":
        return g.Cylinder(height=shape.size[1], radius=shape.size[0]), material
    if shape.geometry == "sphere":
        return g.Sphere(shape.size[0]), material
    if shape.geometry == "box":
        return g.Box(list(shape.size)), material
    if shape.mesh is None:
        raise ValueError(f"shape {shape.path!r} is a mesh without triangles")
    return meshcat_geometry(shape.mesh), material


def _node_path(link: str, used: set[str]) -> str:
    path = f"parts/{link}"
    for pattern, template in _RULES:
        match = pattern.match(link)
        if match:
            path = template.format(*match.groups())
            break
    base, n = path, 1
    while path in used:
        n += 1
        path = f"{base}_{n}"
    return path


def mesh_root(source: str) -> Path | None:
    """The folder whose meshes a model may embed: its ROS package, or else its URDF's folder.

    The package is the nearest folder above the URDF (or xacro) file that
    holds a ``package.xml``; without one, the file's own folder. A model
    that is not a file (a registered or generated variant) may embed none.
    """
    path = Path(source)
    if not path.is_file():
        return None
    folder = path.resolve().parent
    for candidate in (folder, *folder.parents):
        if (candidate / "package.xml").is_file():
            return candidate
    return folder


def check_mesh_file(mesh: str, *, root: Path | None, source: str) -> Path:
    """The mesh's real path, if it lies inside ``root`` (symbolic links resolved).

    The viewer sends each mesh file's bytes to the browser, and the static
    HTML export embeds them as base64: a URDF naming ``/home/me/secret.stl``
    must not copy that file into a page.

    Raises:
        ModelFileError: The mesh is outside ``root``, or the model has no folder.
    """
    real = Path(mesh).resolve()
    if root is None or not real.is_relative_to(root):
        where = f"the model's folder {str(root)!r}" if root else "a model file's folder"
        raise ModelFileError(
            source, f"refused mesh {mesh!r}: it lies outside {where}; only meshes inside "
            "the model's package or URDF folder are shown or embedded",
        )
    return real


def _urdf_shape(
    obj: Any, index: int, used: set[str], *, root: Path | None = None, source: str = "",
    meshes: dict[tuple[str, tuple[float, ...]], TriangleMesh] | None = None,
) -> Shape | None:
    """The shape of a visual GeometryObject, or None; ``meshes`` shares one drawn mesh per file and scale."""
    link = re.sub(r"_\d+$", "", obj.name)
    r, g, b, a = (float(v) for v in obj.meshColor)
    geometry = obj.geometry
    kind = type(geometry).__name__
    path = _node_path(link, used)
    if kind == "Cylinder":
        size: tuple[float, ...] = (float(geometry.radius), 2.0 * float(geometry.halfLength))
        return Shape(path, "cylinder", size, (r, g, b, a), index)
    if kind == "Sphere":
        return Shape(path, "sphere", (float(geometry.radius),), (r, g, b, a), index)
    if kind == "Box":
        size = tuple(2.0 * float(v) for v in geometry.halfSide)
        return Shape(path, "box", size, (r, g, b, a), index)
    mesh = str(obj.meshPath)
    if kind.startswith("BVHModel") and Path(mesh).suffix.lower() in _MESH_SUFFIXES and Path(mesh).is_file():
        mesh = str(check_mesh_file(mesh, root=root, source=source))
        size = tuple(float(v) for v in obj.meshScale)
        cache = {} if meshes is None else meshes
        drawn = cache.get((mesh, size))
        if drawn is None:
            drawn = cache[(mesh, size)] = display_mesh(geometry)
        return Shape(path, "mesh", size, (r, g, b, a), index, mesh, mesh=drawn)
    return None


_GREY = (0.55, 0.57, 0.6, 1.0)
_BLUE = (0.2, 0.4, 0.75, 1.0)
_HOUSING_SHADES = ((0.2, 0.2, 0.23, 1.0), (0.3, 0.3, 0.34, 1.0))
_ROD = (0.6, 0.62, 0.66, 1.0)
_COLUMN_SHADES = ((0.9, 0.55, 0.15, 1.0), (0.8, 0.45, 0.1, 1.0))
_COLUMN_ROD = (0.95, 0.65, 0.25, 1.0)
_STEEL = (0.8, 0.8, 0.82, 1.0)
_LEG_R = 0.016


def _column_joints(robot: Robot) -> list[tuple[int, int]]:
    """(Pinocchio joint id, passive index) of the passive prismatic joints whose range is a length."""
    return [(jid, k) for k, (jid, kind) in enumerate(zip(robot.passive.joint_ids, robot.passive.kinds))
            if kind == "prismatic" and robot.passive.lower[k] > 0]


def _sized(lower: float, upper: float, radius: float, rod_radius: float, radii: float) -> Telescope:
    clearance = min(radii * radius, 0.4 * lower)
    overlap = min(STAGE_OVERLAP, 0.25 * (lower - clearance))
    return telescope(lower, upper, radius=radius, rod_radius=rod_radius,
                     clearance=clearance, overlap=overlap)


def _link(name: str, node: str, t: Telescope, shapes: list[Shape],
          shades: tuple[tuple[float, float, float, float], ...],
          rod: tuple[float, float, float, float]) -> TelescopicLink:
    paths = []
    for k, radius in enumerate(t.radii):
        last = k == t.housings
        path = f"{node}/rod" if last else f"{node}/housing" if k == 0 else f"{node}/stage_{k}"
        length = t.rod_length if last else t.stage_length
        colour = rod if last else shades[k % len(shades)]
        shapes.append(Shape(path, "cylinder", (radius, length), colour, from_base=True))
        paths.append(path)
    return TelescopicLink(name, t, tuple(paths))


def _primitive_shapes(robot: Robot) -> list[Shape]:
    rb = max(float(np.linalg.norm(leg.base_point)) for leg in robot.legs)
    rp = max(float(np.linalg.norm(leg.socket_point)) for leg in robot.legs)
    shapes = [
        Shape("base", "cylinder", (rb + 0.03, 0.02), _GREY),
        Shape("platform/disc", "cylinder", (rp + 0.02, 0.02), _BLUE),
    ]
    shapes += [Shape(f"legs/{leg.name}/socket", "sphere", (1.2 * _LEG_R,), _STEEL) for leg in robot.legs]
    return shapes


def _corners(shape: Shape, M: np.ndarray) -> np.ndarray:
    """The 8 corners of ``shape``'s bounding box, placed by its node's ``M`` (world) [m]."""
    if shape.geometry == "cylinder":
        r, length = shape.size
        lo, hi = np.array([-r, -r, 0.0 if shape.from_base else -length / 2]), np.array([r, r, 0.0])
        hi[2] = lo[2] + length
    elif shape.geometry == "sphere":
        lo, hi = -np.full(3, shape.size[0]), np.full(3, shape.size[0])
    elif shape.geometry == "box":
        hi = np.asarray(shape.size, dtype=float) / 2
        lo = -hi
    else:
        lo = hi = np.zeros(3)
    grid = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    out: np.ndarray = grid @ M[:3, :3].T + M[:3, 3]
    return out


def _frame(origin: np.ndarray, R: np.ndarray) -> np.ndarray:
    M = np.eye(4)
    M[:3, :3] = R
    M[:3, 3] = origin
    return M


def _rotation_onto_z(z: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z``."""
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def points_of(shapes: RobotShapes, poses: Iterable[ClosedChainPose]) -> np.ndarray:
    """Bounding-box corners (N, 3) of every shape over ``poses`` [m] (to frame a camera)."""
    return np.vstack([shapes.extent(p) for p in poses])
