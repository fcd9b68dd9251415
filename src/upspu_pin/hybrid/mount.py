r"""Mounting a serial arm on the platform: one Pinocchio model of the hybrid machine.

:func:`mount` appends the arm's Pinocchio model to the parallel module's
(:func:`pinocchio.appendModel`) at a frame of the platform (the platform
centre by default) with a placement ``at``, and adds one frame at the tool
tip. The result, a :class:`HybridRobot`, is immutable like a
:class:`~upspu_pin.description.robot.Robot`: its model is built once, copies
are handed out, and scratch space comes from :meth:`HybridRobot.scratch`,
one per thread.

The loop closures are the parallel module's, rebuilt on the combined model
from the frames ``closing_<leg>_1/_2`` (same names). The machine's
*independent coordinates* are the passive coordinates of the parallel module
followed by the arm's joint values, :attr:`HybridRobot.coordinates`.

**Where an arm may go.** The stiffness and statics of the machine model the
arm on the platform: the mount frame must be one of the parallel model's
frames rigidly on the platform (:func:`platform_frames`: the platform, the
sockets, ...), and the tool one of the arm's frames. A frame on a leg, the
base or the world is refused, not modelled wrongly. Placements (``at``, a
``tool`` offset) must be rigid motions: finite, translations within
:data:`MAX_OFFSET`, rotations orthonormal with determinant +1 to
:data:`ROTATION_TOLERANCE`.
"""

from __future__ import annotations

import math
import numbers
import os
from collections.abc import Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from upspu_pin.description.geometry import readonly
from upspu_pin.description.robot import Robot
from upspu_pin.description.scratch import ScratchPool
from upspu_pin.errors import ConventionError, MissingOptionError, ParameterError, UnknownNameError
from upspu_pin.hybrid.arms import SerialArm, load_arm

#: The name of the tool-tip frame added to the combined model (after the prefix).
TOOL_FRAME = "tool_tip"
#: Arm joint stiffness must lie in this range [N·m/rad or N/m].
JOINT_STIFFNESS_RANGE = (1e-100, 1e100)
#: The largest translation of a placement (``at``, a ``tool`` offset), per axis [m]: the
#: family's largest length (:data:`upspu_pin.description.parameters.RANGES`).
MAX_OFFSET = 100.0
#: The largest roll, pitch or yaw of ``at`` [rad].
MAX_ANGLE = 2 * math.pi
#: How far a placement's rotation R may be from a rotation: max ``|R^T R - I|`` and ``|det R - 1|``.
ROTATION_TOLERANCE = 1e-9


@dataclass(frozen=True, eq=False)
class HybridScratch:
    """Scratch space of one caller.

    Attributes:
        model: The combined model (read it, never edit it).
        data: A Pinocchio data of ``model``, this caller's alone.
        q: A configuration vector of ``model``, this caller's alone.
    """

    model: pin.Model
    data: pin.Data
    q: np.ndarray


@dataclass(frozen=True, eq=False)
class HybridRobot:
    """A parallel module with a serial arm on its platform, as one Pinocchio model.

    Attributes:
        name: ``<parallel>+<arm>``.
        parallel: The parallel module.
        arm: The arm, as loaded (its own reduced model).
        arm_joints: The arm's joint names in the combined model.
        arm_units: ``"rad"`` or ``"m"`` per arm joint.
        arm_lower: Lower arm joint limits [rad or m] (read-only).
        arm_upper: Upper arm joint limits [rad or m] (read-only).
        joint_stiffness: Stiffness per arm joint [N·m/rad or N/m] (read-only).
        mount_frame: The parallel model's frame the arm is attached to.
        tool_frame: Frame id of the tool tip in the combined model.
        passive_idx_q: Passive coordinates' indices in the combined configuration.
        passive_idx_v: Their indices in the combined velocity.
        arm_idx_q: Arm joints' indices in the combined configuration.
        arm_idx_v: Their indices in the combined velocity.
    """

    name: str
    parallel: Robot
    arm: SerialArm
    arm_joints: tuple[str, ...]
    arm_units: tuple[str, ...]
    arm_lower: np.ndarray
    arm_upper: np.ndarray
    joint_stiffness: np.ndarray
    mount_frame: str
    tool_frame: int
    passive_idx_q: tuple[int, ...]
    passive_idx_v: tuple[int, ...]
    arm_idx_q: tuple[int, ...]
    arm_idx_v: tuple[int, ...]
    _at: np.ndarray = field(repr=False)
    _model: pin.Model = field(repr=False)
    _parallel_to_combined: np.ndarray = field(repr=False)
    _constraints: tuple[pin.PointAnchorConstraintModel, ...] = field(repr=False)
    _pool: ScratchPool[HybridScratch] = field(repr=False)

    @property
    def n(self) -> int:
        """Number of independent coordinates: passive plus arm."""
        return self.parallel.n + len(self.arm_joints)

    @property
    def n_arm(self) -> int:
        """Number of arm joints."""
        return len(self.arm_joints)

    @property
    def coordinates(self) -> tuple[str, ...]:
        """The independent coordinates' names: passive joints, then arm joints."""
        return self.parallel.passive_joints + self.arm_joints

    @property
    def units(self) -> tuple[str, ...]:
        """Their units."""
        return self.parallel.passive.units + self.arm_units

    @property
    def at(self) -> pin.SE3:
        """A copy of the arm base's placement in the mount frame."""
        return pin.SE3(self._at.copy())

    @property
    def model(self) -> pin.Model:
        """A copy of the combined Pinocchio model (legs, passive chain, arm, tool frame)."""
        return pin.Model(self._model)

    @property
    def constraint_models(self) -> list[pin.PointAnchorConstraintModel]:
        """Copies of the parallel module's loop closures, on the combined model."""
        return [_closure(self._model, cm.name) for cm in self._constraints]

    def combined_configuration(self, parallel_q: np.ndarray, arm_q: np.ndarray) -> np.ndarray:
        """A new combined configuration from a parallel-model configuration and arm values."""
        q: np.ndarray = pin.neutral(self._model)
        q[self._parallel_to_combined] = parallel_q
        q[list(self.arm_idx_q)] = arm_q
        return q

    def scratch(self) -> AbstractContextManager[HybridScratch]:
        """Lend the calling thread scratch space: ``with hybrid.scratch() as ws: ...``."""
        return self._pool.acquire()

    def __repr__(self) -> str:
        return f"HybridRobot({self.name!r}, coordinates={list(self.coordinates)})"


def mount(
    robot: Robot,
    arm: str | os.PathLike[str] | SerialArm,
    *,
    at: pin.SE3 | Sequence[float] | None = None,
    joint_stiffness: float | Sequence[float] | np.ndarray | None = None,
    tool: str | pin.SE3 | None = None,
    frame: str | None = None,
    prefix: str | None = None,
) -> HybridRobot:
    """Mount a serial arm on the platform of ``robot``.

    Args:
        robot: The parallel module.
        arm: An example-robot-data name (see
            :func:`upspu_pin.hybrid.arms.available_arms`), a URDF path, or a
            loaded :class:`~upspu_pin.hybrid.arms.SerialArm`.
        at: The arm base's placement in the mount frame: a ``pinocchio.SE3``
            or ``(x, y, z, roll, pitch, yaw)`` [m, rad] (URDF's fixed-axis
            roll-pitch-yaw). None: the identity.
        joint_stiffness: Stiffness of each arm joint [N·m/rad, or N/m for a
            prismatic joint], one value for all or one per joint, each
            positive. Required: there is no default that pretends to be data.
        tool: The tool tip: an arm frame's name (as in the arm's URDF), or a
            placement (``pinocchio.SE3``) relative to the arm's tool frame.
            None: the arm's tool frame.
        frame: The parallel model's frame to mount on, one rigidly on the
            platform (:func:`platform_frames`); None: the platform centre.
        prefix: Prepended to every arm joint and frame name in the combined
            model. None: none, unless a name is also the parallel model's
            (``base_link`` in most arms), then ``"<arm name>/"``.

    Raises:
        MissingOptionError: ``joint_stiffness`` not given (a ParameterError).
        ParameterError: ``arm`` not a name, path or SerialArm;
            ``joint_stiffness`` not positive or of the wrong size;
            ``at`` or a ``tool`` placement malformed, not finite, too far
            (beyond :data:`MAX_OFFSET`) or not a rotation; ``frame`` a frame
            not rigidly on the platform (lists the ones that are).
        UnknownNameError: An unknown arm name (lists the available ones), mount
            frame (lists the platform's frames) or tool frame (lists the arm's).
        ConventionError: The arm has closed loops or no movable joint, or its
            names clash with the parallel model's.
        ModelFileError: The arm's URDF cannot be read.
    """
    if not isinstance(robot, Robot):
        raise ParameterError("robot", robot, "a Robot, from upspu_pin.load(...)")
    serial = arm if isinstance(arm, SerialArm) else load_arm(arm)
    stiffness = _joint_stiffness(joint_stiffness, serial)
    placement = _placement(at)
    parallel = robot.model
    mount_name = _mount_frame(robot, frame)
    if prefix is None:
        prefix = f"{serial.name}/" if _clash(parallel, serial.model, "") else ""
    clash = _clash(parallel, serial.model, prefix)
    if clash:
        raise ConventionError(
            f"arm {serial.name}: with prefix {prefix!r}, names also in the parallel model {robot.name}",
            clash,
        )
    arm_model = _prefixed(serial.model, prefix)
    combined = pin.appendModel(parallel, arm_model, parallel.getFrameId(mount_name), placement)
    tool_id = _add_tool(combined, serial, tool, prefix)
    arm_joints = tuple(prefix + j for j in serial.joints)
    ids = [combined.getJointId(j) for j in arm_joints]
    mapping: list[int] = []
    for jid in range(1, parallel.njoints):
        cid = combined.getJointId(parallel.names[jid])
        mapping.extend(range(combined.idx_qs[cid], combined.idx_qs[cid] + combined.nqs[cid]))
    passive_ids = [combined.getJointId(j) for j in robot.passive_joints]
    constraints = tuple(_closure(combined, leg.name) for leg in robot.legs)

    def new_scratch() -> HybridScratch:
        return HybridScratch(model=combined, data=combined.createData(), q=pin.neutral(combined))

    return HybridRobot(
        name=f"{robot.name}+{serial.name}",
        parallel=robot,
        arm=serial,
        arm_joints=arm_joints,
        arm_units=serial.units,
        arm_lower=readonly(serial.lower),
        arm_upper=readonly(serial.upper),
        joint_stiffness=readonly(stiffness),
        mount_frame=mount_name,
        tool_frame=tool_id,
        passive_idx_q=tuple(combined.idx_qs[j] for j in passive_ids),
        passive_idx_v=tuple(combined.idx_vs[j] for j in passive_ids),
        arm_idx_q=tuple(combined.idx_qs[j] for j in ids),
        arm_idx_v=tuple(combined.idx_vs[j] for j in ids),
        _at=readonly(placement.homogeneous),
        _model=combined,
        _parallel_to_combined=readonly(mapping, int),
        _constraints=constraints,
        _pool=ScratchPool(new_scratch),
    )


def _joint_stiffness(value: object, arm: SerialArm) -> np.ndarray:
    n = len(arm.joints)
    lo, hi = JOINT_STIFFNESS_RANGE
    expected = (f"a stiffness in [{lo:g}, {hi:g}] N·m/rad (N/m for a prismatic joint), or {n} of them "
                f"({', '.join(arm.joints)})")
    if value is None:
        raise MissingOptionError("joint_stiffness", expected + " (there is no default)")
    if isinstance(value, (str, bytes, bool, np.bool_)):
        raise ParameterError("joint_stiffness", value, expected)
    items = list(value) if isinstance(value, (Sequence, np.ndarray)) else [value]
    if not all(isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_)) for v in items):
        raise ParameterError("joint_stiffness", value, expected)
    arr = np.array(items, dtype=float)
    if arr.size == 1 and not isinstance(value, (Sequence, np.ndarray)):
        arr = np.full(n, arr[0])
    if arr.shape != (n,) or not ((arr >= lo) & (arr <= hi)).all():
        raise ParameterError("joint_stiffness", value, expected)
    return arr


def platform_frames(robot: Robot) -> tuple[str, ...]:
    """The frames of ``robot``'s model rigidly on its platform: where an arm may be mounted."""
    model = robot.model
    body = model.frames[robot.passive.platform_frame].parentJoint
    return tuple(f.name for f in model.frames if f.parentJoint == body)


def _mount_frame(robot: Robot, frame: object) -> str:
    model = robot.model
    if frame is None:
        return str(model.frames[robot.passive.platform_frame].name)
    allowed = platform_frames(robot)
    if not isinstance(frame, str):
        raise ParameterError("frame", frame, "a frame name rigidly on the platform: " + ", ".join(allowed))
    if frame in allowed:
        return frame
    if not model.existFrame(frame):
        raise UnknownNameError("mount frame", frame, allowed)
    joint = model.frames[model.getFrameId(frame)].parentJoint
    where = "is fixed to the world" if joint == 0 else f"moves with the joint {model.names[joint]}"
    raise ParameterError(
        "frame", frame, "a frame rigidly on the platform (the arm's stiffness and statics are "
        f"modelled there; {frame} {where}): " + ", ".join(allowed),
    )


def _placement(at: pin.SE3 | Sequence[float] | None) -> pin.SE3:
    if at is None:
        return pin.SE3.Identity()
    if isinstance(at, pin.SE3):
        return _rigid("at", at)
    expected = (f"a pinocchio.SE3 or 6 finite numbers (x, y, z [m], each within +-{MAX_OFFSET:g}, "
                f"roll, pitch, yaw [rad], each within +-{MAX_ANGLE:.6g})")
    if isinstance(at, (str, bytes)):
        raise ParameterError("at", at, expected)
    try:
        values = [float(v) for v in at]
    except (TypeError, ValueError):
        raise ParameterError("at", at, expected) from None
    if len(values) != 6 or not all(math.isfinite(v) for v in values) or any(
        isinstance(v, (bool, np.bool_, str)) for v in at
    ):
        raise ParameterError("at", at, expected)
    bound = [MAX_OFFSET] * 3 + [MAX_ANGLE] * 3
    for axis, value, most in zip(("x", "y", "z", "roll", "pitch", "yaw"), values, bound):
        if abs(value) > most:
            raise ParameterError("at", at, f"{expected}; {axis} = {value:g} is not")
    return pin.SE3(pin.rpy.rpyToMatrix(*values[3:]), np.array(values[:3]))


def _rigid(name: str, placement: pin.SE3) -> pin.SE3:
    """A copy of ``placement``, checked to be a rigid motion of a sensible size."""
    M = np.array(placement.homogeneous, dtype=float)
    R, p = M[:3, :3], M[:3, 3]
    shown = f"SE3 with translation {p.tolist()} and rotation {R.tolist()}"
    if not np.isfinite(M).all():
        raise ParameterError(name, shown, "a pinocchio.SE3 of finite numbers")
    if np.abs(p).max() > MAX_OFFSET:
        raise ParameterError(name, shown, f"a translation within +-{MAX_OFFSET:g} m per axis")
    error = max(float(np.abs(R.T @ R - np.eye(3)).max()), abs(float(np.linalg.det(R)) - 1.0))
    if not error <= ROTATION_TOLERANCE:
        raise ParameterError(name, shown, f"a rotation: orthonormal with determinant +1 (to "
                             f"{ROTATION_TOLERANCE:g}; this one is off by {error:.3g})")
    return pin.SE3(R.copy(), p.copy())


def _clash(parallel: pin.Model, arm: pin.Model, prefix: str) -> list[str]:
    """Arm joint and frame names (with ``prefix``) that the parallel model has too."""
    names = {prefix + arm.names[j] for j in range(1, arm.njoints)} | {prefix + f.name for f in arm.frames[1:]}
    names.add(prefix + TOOL_FRAME)
    return sorted(names & (set(parallel.names) | {f.name for f in parallel.frames}))


def _prefixed(model: pin.Model, prefix: str) -> pin.Model:
    if not prefix:
        return model
    for j in range(1, model.njoints):
        model.names[j] = prefix + model.names[j]
    for i in range(1, len(model.frames)):
        f = model.frames[i]
        f.name = prefix + f.name
        model.frames[i] = f
    return model


def _add_tool(combined: pin.Model, arm: SerialArm, tool: str | pin.SE3 | None, prefix: str) -> int:
    """Add the tool-tip frame to ``combined`` (edited in place) and return its id."""
    if isinstance(tool, pin.SE3):
        base, offset = arm.tool_frame, _rigid("tool", tool)
    elif tool is None or isinstance(tool, str):
        base, offset = (arm.tool_frame if tool is None else tool), pin.SE3.Identity()
    else:
        raise ParameterError("tool", tool, "an arm frame's name or a pinocchio.SE3")
    frames = [f.name for f in arm.model.frames[1:]]
    if base not in frames:  # the arm's frames only: the parallel model's are not the tool's
        raise UnknownNameError(f"tool frame (of the arm {arm.name})", base, frames)
    name = prefix + base
    parent = combined.frames[combined.getFrameId(name)]
    frame = pin.Frame(prefix + TOOL_FRAME, parent.parentJoint, combined.getFrameId(name),
                      parent.placement * offset, pin.FrameType.OP_FRAME)
    return int(combined.addFrame(frame, False))


def _closure(model: pin.Model, name: str) -> pin.PointAnchorConstraintModel:
    tip = model.frames[model.getFrameId(f"closing_{name}_1")]
    socket = model.frames[model.getFrameId(f"closing_{name}_2")]
    cm = pin.PointAnchorConstraintModel(model, tip.parentJoint, tip.placement, socket.parentJoint,
                                        socket.placement)
    cm.name = name
    return cm
