"""Serial arms to mount on the platform: example-robot-data by name, or any URDF file.

example-robot-data is a data-only wheel (cmeel layout): nothing can be
imported from it. Its files are found through the installed distribution's
own file list (:func:`importlib.metadata.distribution`), never by trying
guessed directories: the share folder is the one that holds
``share/example-robot-data/package.xml``, and ``package://`` mesh URIs are
resolved against its parent. For an arm from a URDF file, ``package://NAME/``
is resolved as ROS does, through a ``package.xml``: the nearest folder at or
above the URDF's folder holding a ``package.xml`` whose ``<name>`` is NAME
(read with defusedxml, at most :data:`PACKAGE_XML_BYTES`) is the package's
folder; without one, the URDF's own folder. Whether a mesh so found may be
shown or embedded is the viewer's rule
(:func:`upspu_pin.viewer.scene.check_mesh_file`).

The registry :data:`ARMS` is data: one frozen :class:`ArmEntry` per arm,
with its URDF (relative to ``robots/``) and its tool frame. A name is
*available* when its URDF is among the distribution's files.

**What counts as an arm.** An open chain (no loop-closure frames
``closing_<name>_1/_2``) with at least one movable joint on the way from its
base to the tool frame, every such joint 1-DOF revolute or prismatic.
Movable joints off that way (grippers, fingers) are locked at their neutral
value (:func:`pinocchio.buildReducedModel`). Where a URDF gives a link and a
joint the same name (z1's ``gripperStator``), the joint's frame is renamed
``<name>_joint`` so that every frame name is unique (Pinocchio's
``appendModel`` needs that); the link keeps its name.
"""

from __future__ import annotations

import dataclasses
import importlib.metadata
import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pinocchio as pin

from upspu_pin.description.convention import check_numbers, parse_xml
from upspu_pin.description.geometry import readonly
from upspu_pin.errors import ConventionError, ModelFileError, ParameterError, UnknownNameError

_DISTRIBUTION = "example-robot-data"
_PACKAGE_XML = "share/example-robot-data/package.xml"
_REINSTALL = "the distribution {}; reinstall it: pip install --force-reinstall 'example-robot-data>=6'"
_ONE_DOF = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned",
            "JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
#: The largest ``package.xml`` read while resolving ``package://`` [bytes].
PACKAGE_XML_BYTES = 1 << 20
_PACKAGE_URI = re.compile(r"package://([^/\s\"'<>]+)/")


@dataclass(frozen=True)
class ArmEntry:
    """One example-robot-data arm.

    Attributes:
        name: The registry name.
        urdf: Its URDF, relative to example-robot-data's ``robots/`` folder.
        tool_frame: The frame at the arm's flange or tool centre point.
        description: What it is.
    """

    name: str
    urdf: str
    tool_frame: str
    description: str


#: The serial arms of example-robot-data, by name.
ARMS: dict[str, ArmEntry] = {
    e.name: e
    for e in (
        ArmEntry("asr_twodof", "asr_twodof_description/urdf/TwoDofs.urdf", "Tip",
                 "2-DOF planar arm of qbmove variable-stiffness actuators (two parallel z axes)"),
        ArmEntry("z1", "z1_description/urdf/z1.urdf", "link06",
                 "Unitree Z1, 6 axes (gripper locked)"),
        ArmEntry("ur3", "ur_description/urdf/ur3_robot.urdf", "tool0", "Universal Robots UR3, 6 axes"),
        ArmEntry("ur5", "ur_description/urdf/ur5_robot.urdf", "tool0", "Universal Robots UR5, 6 axes"),
        ArmEntry("ur10", "ur_description/urdf/ur10_robot.urdf", "tool0", "Universal Robots UR10, 6 axes"),
        ArmEntry("panda", "panda_description/urdf/panda.urdf", "panda_hand_tcp",
                 "Franka Emika Panda, 7 axes (fingers locked)"),
        ArmEntry("xarm7", "xarm_description/urdf/xarm7.urdf", "link_eef", "UFACTORY xArm7, 7 axes"),
    )
}


@dataclass(frozen=True, eq=False)
class SerialArm:
    """A serial arm read from a URDF, reduced to the joints that move its tool frame.

    Attributes:
        name: The arm's name (registry name or the URDF's robot name).
        source: Where it came from (registry name and file, or the path).
        urdf: The URDF text.
        joints: The movable joints, base to tool (each 1-DOF).
        kinds: ``"revolute"`` or ``"prismatic"`` per joint.
        units: ``"rad"`` or ``"m"`` per joint.
        lower: Lower joint limits [rad or m] (read-only).
        upper: Upper joint limits [rad or m] (read-only).
        tool_frame: Name of the frame at the tool (the arm's default tool).
        locked: Movable joints off the way to the tool, locked at neutral.
        package_dirs: Folders ``package://`` URIs are resolved against.
        packages: ``(name, folder)`` of each ROS package a ``package://`` URI
            names, found through its ``package.xml`` (arms from a URDF file).
    """

    name: str
    source: str
    urdf: str
    joints: tuple[str, ...]
    kinds: tuple[str, ...]
    units: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    tool_frame: str
    locked: tuple[str, ...]
    package_dirs: tuple[str, ...]
    _model: pin.Model = field(repr=False)
    packages: tuple[tuple[str, str], ...] = ()

    @property
    def model(self) -> pin.Model:
        """A copy of the reduced Pinocchio model (fixed base, only :attr:`joints` movable)."""
        return pin.Model(self._model)

    @property
    def visual_urdf(self) -> str:
        """:attr:`urdf` with each ``package://`` of :attr:`packages` resolved to its folder.

        The text whose mesh files :meth:`visual_model` opens (and a viewer screens first).
        """
        return _with_packages(self.urdf, self.packages)

    def visual_model(self) -> pin.GeometryModel:
        """The visual geometry of the reduced model, ``package://`` meshes resolved to files.

        Built on each call (loading the meshes takes about a second), so
        that the mechanics never pay for it.

        Raises:
            ModelFileError: A mesh cannot be found or read.
        """
        full = pin.buildModelFromXML(self.urdf)
        try:
            visual = pin.buildGeomFromUrdfString(full, self.visual_urdf, pin.GeometryType.VISUAL,
                                                 package_dirs=list(self.package_dirs))
        except (ValueError, RuntimeError, OSError) as exc:
            reason = _loader_reason(exc)
            raise ModelFileError(self.source, f"cannot build the visual geometry: {reason}") from exc
        locked = [full.getJointId(name) for name in self.locked]
        if locked:
            _, visual = pin.buildReducedModel(full, visual, locked, pin.neutral(full))
        return visual


def _loader_reason(exc: BaseException) -> str:
    """The line of a Pinocchio/coal loader error that says what failed, not where in its source.

    coal's mesh loader starts with ``From file: <its own source path>``; its
    ``message:`` line names the mesh (``Could not load resource ...``).
    """
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    for line in lines:
        if line.startswith("message:") and line[len("message:"):].strip():
            return line[len("message:"):].strip()
    useful = [line for line in lines if not line.startswith(("From file:", "in function:", "at line:"))]
    return useful[0] if useful else type(exc).__name__


def example_robot_data_share() -> Path:
    """example-robot-data's share folder (holding ``robots/``), from the distribution's file list.

    Raises:
        ModelFileError: example-robot-data (a dependency of upspu-pin) is not
            installed, or its file list has no ``package.xml``.
    """
    try:
        dist = importlib.metadata.distribution(_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        raise ModelFileError(_DISTRIBUTION, _REINSTALL.format("is not installed")) from None
    for f in dist.files or ():
        if str(f).replace("\\", "/").endswith(_PACKAGE_XML):
            return Path(str(dist.locate_file(f))).parent
    raise ModelFileError(_DISTRIBUTION, _REINSTALL.format(f"lists no {_PACKAGE_XML}"))


def _distributed_urdfs(share: Path) -> set[str]:
    """URDFs in the distribution, relative to ``robots/``."""
    dist = importlib.metadata.distribution(_DISTRIBUTION)
    out = set()
    for f in dist.files or ():
        path = Path(str(dist.locate_file(f)))
        if path.suffix == ".urdf" and (share / "robots") in path.parents:
            out.add(path.relative_to(share / "robots").as_posix())
    return out


def available_arms() -> tuple[str, ...]:
    """Registry names whose URDF the installed example-robot-data ships, in registry order."""
    urdfs = _distributed_urdfs(example_robot_data_share())
    return tuple(name for name, entry in ARMS.items() if entry.urdf in urdfs)


def load_arm(name_or_path: str | os.PathLike[str]) -> SerialArm:
    """Load an arm: an example-robot-data name of :data:`ARMS`, or a URDF path.

    Args:
        name_or_path: A registry name, or a path to a URDF file (its tool
            frame is its last frame; give ``tool=`` to :func:`mount` for another).

    Raises:
        UnknownNameError: Neither an available name nor a file; lists the available names.
        ModelFileError: The file cannot be read or parsed.
        ConventionError: The arm has closed loops, no movable joint, or a
            joint that is not 1-DOF revolute or prismatic.
    """
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise ParameterError("arm", name_or_path, f"an example-robot-data arm name ({', '.join(ARMS)}), "
                             "a URDF path, or a SerialArm from load_arm(...)")
    text = os.fspath(name_or_path)
    if not isinstance(text, str):
        raise ModelFileError(repr(text), "a path must be text, not bytes")
    path = Path(text)
    if path.suffix in (".urdf", ".xml") or os.sep in text or path.is_file():
        if not path.is_file():
            raise ModelFileError(text, "file not found")
        return _read(path, name=None, tool=None, package_dirs=(str(path.parent),), source=text)
    share = example_robot_data_share()
    available = available_arms()
    if text not in available:
        raise UnknownNameError("example-robot-data arm", text, available)
    entry = ARMS[text]
    return _read(share / "robots" / entry.urdf, name=entry.name, tool=entry.tool_frame,
                 package_dirs=(str(share.parent),), source=f"{text} ({entry.urdf})")


def _read(path: Path, *, name: str | None, tool: str | None, package_dirs: tuple[str, ...],
          source: str) -> SerialArm:
    try:
        urdf = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(source, f"cannot read: {exc}") from exc
    root = parse_xml(urdf, source=source)
    if root.tag != "robot":
        raise ModelFileError(source, f"root element is <{root.tag}>, expected <robot>")
    check_numbers(root, source=source)
    names = [e.get("name", "") for tag in ("link", "joint") for e in root.findall(tag)]
    closing = sorted(n for n in names if n.startswith("closing_"))
    if closing:
        raise ConventionError(
            f"{source}: the arm has closed loops (loop-closure frames closing_<name>_1/_2); "
            "an arm must be an open serial chain", closing,
        )
    try:
        full = pin.buildModelFromXML(urdf)
    except (ValueError, RuntimeError) as exc:
        raise ModelFileError(source, f"Pinocchio cannot build a model: {exc}") from exc
    arm = _reduce(full, urdf=urdf, name=name or full.name, tool=tool, source=source,
                  package_dirs=package_dirs)
    if name is not None:  # example-robot-data: its share folder holds its packages
        return arm
    packages = _find_packages(path, sorted(set(_PACKAGE_URI.findall(urdf))), source=source)
    return dataclasses.replace(arm, packages=packages)


def _find_packages(urdf: Path, names: list[str], *, source: str) -> tuple[tuple[str, str], ...]:
    """``(name, folder)`` for each ROS package in ``names`` that the URDF's folder or one above has.

    A package's folder is the nearest one whose ``package.xml`` has that ``<name>``.
    """
    found: dict[str, str] = {}
    if not names:
        return ()
    folder = urdf.resolve().parent
    for candidate in (folder, *folder.parents):
        name = _package_name(candidate / "package.xml", source=source)
        if name in names and name not in found:
            found[name] = str(candidate)
    return tuple(sorted(found.items()))


def _package_name(path: Path, *, source: str) -> str | None:
    """The ``<name>`` of a ``package.xml`` (None where there is no regular file)."""
    try:
        info = path.stat()
    except OSError:
        return None
    if not stat.S_ISREG(info.st_mode):
        return None
    try:
        with path.open("rb") as f:
            data = f.read(PACKAGE_XML_BYTES + 1)
    except OSError as exc:
        raise ModelFileError(source, f"cannot read {path}: {exc}") from exc
    if len(data) > PACKAGE_XML_BYTES:
        raise ModelFileError(source, f"{path} is larger than {PACKAGE_XML_BYTES} bytes; not a package.xml")
    root = parse_xml(data, source=str(path))
    element = root.find("name")
    return element.text.strip() if element is not None and element.text else None


def _with_packages(urdf: str, packages: tuple[tuple[str, str], ...]) -> str:
    """``urdf`` with each ``package://NAME/`` of ``packages`` replaced by its folder (a mesh filename)."""
    if not packages:
        return urdf
    root = parse_xml(urdf, source="urdf")
    folders = dict(packages)
    for mesh in root.iter("mesh"):
        uri = mesh.get("filename", "")
        match = _PACKAGE_URI.match(uri)
        if match and match.group(1) in folders:
            mesh.set("filename", str(Path(folders[match.group(1)]) / uri[match.end():]))
    return ElementTree.tostring(root, encoding="unicode")


def _reduce(full: pin.Model, *, urdf: str, name: str, tool: str | None, source: str,
            package_dirs: tuple[str, ...]) -> SerialArm:
    """Keep the joints that move the tool frame; lock the others at neutral."""
    movable = [full.names[j] for j in range(1, full.njoints)]
    if not movable:
        raise ConventionError(f"{source}: the arm has no movable joint (every joint is fixed)",
                              [f.name for f in full.frames][1:])
    tool_name = tool if tool is not None else full.frames[len(full.frames) - 1].name
    if not full.existFrame(tool_name):
        raise UnknownNameError("tool frame", tool_name, [f.name for f in full.frames])
    tool_joint = full.frames[full.getFrameId(tool_name)].parentJoint
    way = [j for j in full.supports[tool_joint] if j != 0]
    if not way:
        raise ConventionError(
            f"{source}: the arm has no movable joint between its base and its tool frame {tool_name}",
            movable,
        )
    bad = [f"{full.names[j]} ({full.joints[j].shortname()})" for j in way
           if full.joints[j].shortname() not in _ONE_DOF]
    if bad:
        raise ConventionError(
            f"{source}: arm joints must be 1-DOF revolute or prismatic (continuous and "
            "multi-DOF joints are not supported); not so: " + ", ".join(bad), movable,
        )
    reversed_limits = [f"{full.names[j]} [{full.lowerPositionLimit[full.idx_qs[j]]:.6g}, "
                       f"{full.upperPositionLimit[full.idx_qs[j]]:.6g}]" for j in way
                       if full.lowerPositionLimit[full.idx_qs[j]] > full.upperPositionLimit[full.idx_qs[j]]]
    if reversed_limits:
        raise ConventionError(
            f"{source}: reversed joint limits (lower > upper; swap them in the URDF): "
            + ", ".join(reversed_limits), movable,
        )
    locked = [j for j in range(1, full.njoints) if j not in way]
    model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full
    _rename_duplicate_frames(model)
    kinds = tuple("prismatic" if str(model.joints[j].shortname()).startswith("JointModelP") else "revolute"
                  for j in range(1, model.njoints))
    return SerialArm(
        name=name,
        source=source,
        urdf=urdf,
        joints=tuple(model.names[j] for j in range(1, model.njoints)),
        kinds=kinds,
        units=tuple("m" if k == "prismatic" else "rad" for k in kinds),
        lower=readonly(model.lowerPositionLimit),
        upper=readonly(model.upperPositionLimit),
        tool_frame=tool_name,
        locked=tuple(full.names[j] for j in locked),
        package_dirs=package_dirs,
        _model=model,
    )


def _rename_duplicate_frames(model: pin.Model) -> None:
    """Give every non-body frame whose name another frame has the suffix ``_joint`` (in place)."""
    names = [f.name for f in model.frames]
    for i, f in enumerate(model.frames):
        if names.count(f.name) > 1 and f.type != pin.FrameType.BODY:
            renamed = model.frames[i]
            renamed.name = f"{f.name}_joint"
            model.frames[i] = renamed
