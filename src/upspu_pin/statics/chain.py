r"""The passive leg as a small Pinocchio chain, rigid or with virtual compliant joints.

The statics and the KSM need the platform's pose as a function of a few
generalised coordinates, with Jacobians and second derivatives. This module
builds a small Pinocchio model of the central passive leg alone (no actuated
legs), with one frame at the platform centre and one at each leg's socket
(S centre), so that :func:`pinocchio.computeJointKinematicHessians` gives the
second derivatives.

**Compliant passive leg.** A passive leg with n < 6 joints constrains 6 − n
directions of the platform. The compliant chain adds one *virtual* joint per
constrained direction, each with a spring:

* a virtual prismatic joint for every world direction the passive prismatic
  joints do not span (PU, PS: lateral x and y), placed at the base: the
  lateral deflection of the column;
* a virtual revolute joint for every direction the passive revolute joints do
  not span at the neutral pose (PU, PPPU: torsion about the world z axis),
  about the axis through the first revolute joint's centre (the U centre),
  inserted just before that joint: the torsion of the column.

The chain's coordinates are then ``x`` (6 for the compliant chain; n for the
rigid one), in chain order; :attr:`Chain.real` says where the passive
coordinates sit in ``x`` and :attr:`Chain.virtual` where the virtual ones do.
For PU the compliant chain is (vx, vy, passive_pz, vrz, passive_rx,
passive_ry) — a PPPS chain whose extra coordinates carry springs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError

#: Default lateral stiffness of the passive leg [N/m] (per virtual translation).
DEFAULT_LATERAL = 1e6
#: Default torsional stiffness of the passive leg [N·m/rad] (per virtual rotation).
DEFAULT_TORSION = 1e4
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_AXIS_NAMES = ("x", "y", "z")


@dataclass(frozen=True)
class PassiveLegStiffness:
    """Stiffness of the passive leg in the directions it constrains.

    The defaults are round numbers, 1000 times (lateral) and 10 times
    (torsion, per radian against per metre) the paper's actuator stiffness
    k = 1000 N/m; :meth:`from_column` derives them from a solid round column
    instead.

    Attributes:
        lateral: Stiffness of each virtual translation [N/m].
        torsion: Stiffness of each virtual rotation [N·m/rad].
    """

    lateral: float = DEFAULT_LATERAL
    torsion: float = DEFAULT_TORSION

    def __post_init__(self) -> None:
        for name in ("lateral", "torsion"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not value > 0 or math.isnan(value):
                raise ParameterError(name, value, "a stiffness > 0 (inf for rigid)")

    @classmethod
    def from_column(
        cls, *, length: float, diameter: float, E: float = 210e9, G: float = 80.8e9
    ) -> PassiveLegStiffness:
        r"""A solid round cantilever column: :math:`3EI/L^3` laterally, :math:`GJ/L` in torsion.

        Args:
            length: Free length of the column [m] (for example the height z).
            diameter: Its diameter [m].
            E: Young's modulus [Pa] (steel: 210 GPa).
            G: Shear modulus [Pa] (steel: 80.8 GPa).
        """
        for name, value in (("length", length), ("diameter", diameter), ("E", E), ("G", G)):
            if not value > 0:
                raise ParameterError(name, value, "a number > 0")
        second_moment = math.pi * diameter**4 / 64
        return cls(lateral=3 * E * second_moment / length**3, torsion=G * 2 * second_moment / length)

    def as_dict(self) -> dict[str, float]:
        """The parameters, for JSON [N/m, N·m/rad]."""
        return {"lateral": self.lateral, "torsion": self.torsion}


@dataclass(eq=False)
class Chain:
    """A small Pinocchio model of the passive leg, with platform and socket frames.

    Attributes:
        model: The chain's Pinocchio model (1-DOF joints only, so nq = nv).
        data: Its data.
        coordinates: Names of the coordinates ``x``, in chain order.
        units: ``"m"`` or ``"rad"`` per coordinate.
        real: Indices in ``x`` of the robot's passive coordinates (in
            ``robot.passive_joints`` order).
        virtual: Indices in ``x`` of the virtual coordinates.
        virtual_kinds: ``"lateral"`` or ``"torsion"`` per virtual coordinate.
        platform_frame: Frame id of the platform centre.
        socket_frames: Frame ids of the sockets, in leg order.
        base_points: (m, 3) U centres of the legs [m], world frame.
    """

    model: pin.Model
    data: pin.Data
    coordinates: tuple[str, ...]
    units: tuple[str, ...]
    real: np.ndarray
    virtual: np.ndarray
    virtual_kinds: tuple[str, ...]
    platform_frame: int
    socket_frames: tuple[int, ...]
    base_points: np.ndarray
    _q: np.ndarray = field(default_factory=lambda: np.zeros(0), repr=False)

    @property
    def size(self) -> int:
        """Number of coordinates."""
        return len(self.coordinates)

    def coordinates_from(self, q_passive: np.ndarray, virtual: np.ndarray | None = None) -> np.ndarray:
        """The chain coordinates ``x`` from passive coordinates (virtual ones zero if omitted)."""
        x = np.zeros(self.size)
        x[self.real] = q_passive
        if virtual is not None:
            x[self.virtual] = virtual
        return x

    def spring_stiffness(self, passive: PassiveLegStiffness | None) -> np.ndarray:
        """Diagonal stiffness per coordinate: 0 for real ones, the springs for virtual ones."""
        k = np.zeros(self.size)
        if passive is not None:
            for i, kind in zip(self.virtual.tolist(), self.virtual_kinds):
                k[i] = passive.lateral if kind == "lateral" else passive.torsion
        return k


def passive_chain(robot: Robot, *, compliant: bool = False) -> Chain:
    """The robot's passive leg as a small chain (cached per robot).

    Args:
        robot: The robot.
        compliant: Add the virtual joints of the constrained directions.
    """
    key = f"statics_chain_{compliant}"
    cached = robot._cache.get(key)
    if isinstance(cached, Chain):
        return cached
    chain = _build(robot, compliant)
    robot._cache[key] = chain
    return chain


def _world_axes(robot: Robot) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """World axes of the prismatic and revolute passive joints at the neutral pose."""
    model, data = robot.model, robot.data
    q = pin.neutral(model)
    J = pin.computeFrameJacobian(model, data, q, robot.passive.platform_frame, pin.ReferenceFrame.WORLD)
    lin, ang = [], []
    for kind, iv in zip(robot.passive.kinds, robot.passive.idx_v):
        if kind == "prismatic":
            lin.append(J[:3, iv] / np.linalg.norm(J[:3, iv]))
        else:
            ang.append(J[3:, iv] / np.linalg.norm(J[3:, iv]))
    return lin, ang


def _complement(axes: list[np.ndarray]) -> list[np.ndarray]:
    """World unit axes completing ``axes`` to a basis (world axes first, Gram–Schmidt)."""
    basis = [a for a in axes]
    out = []
    for e in np.eye(3):
        v = e.copy()
        for b in basis:
            v -= b * (b @ v)
        if np.linalg.norm(v) > 0.5:
            v /= np.linalg.norm(v)
            basis.append(v)
            out.append(v)
    return out


def _axis_name(prefix: str, axis: np.ndarray) -> str:
    k = int(np.argmax(np.abs(axis)))
    return prefix + _AXIS_NAMES[k] if abs(axis[k]) > 1 - 1e-12 else f"{prefix}{len(axis)}"


def _build(robot: Robot, compliant: bool) -> Chain:
    src = robot.model
    lin, ang = _world_axes(robot)
    translations = _complement(lin) if compliant else []
    rotations = _complement(ang) if compliant else []
    model = pin.Model()
    names: list[str] = []
    units: list[str] = []
    real: list[int] = []
    virtual: list[int] = []
    kinds: list[str] = []
    parent = 0
    for axis in translations:  # lateral deflection of the column, at the base
        parent = model.addJoint(parent, pin.JointModelPrismaticUnaligned(axis), pin.SE3.Identity(),
                                _axis_name("virtual_p", axis))
        virtual.append(len(names))
        names.append(model.names[parent])
        units.append("m")
        kinds.append("lateral")
    inserted = False
    rotation_to_world = np.eye(3)
    for jid, kind in zip(robot.passive.joint_ids, robot.passive.kinds):
        placement = src.jointPlacements[jid]
        if kind == "revolute" and not inserted and rotations:
            frame_rotation = rotation_to_world @ placement.rotation
            for axis in rotations:  # torsion of the column, about the U centre
                parent = model.addJoint(
                    parent, pin.JointModelRevoluteUnaligned(frame_rotation.T @ axis),
                    placement, _axis_name("virtual_r", axis),
                )
                placement = pin.SE3.Identity()
                virtual.append(len(names))
                names.append(model.names[parent])
                units.append("rad")
                kinds.append("torsion")
            inserted = True
        if kind == "prismatic":
            rotation_to_world = rotation_to_world @ placement.rotation
        parent = model.addJoint(parent, src.joints[jid], placement, src.names[jid])
        real.append(len(names))
        names.append(src.names[jid])
        units.append("m" if kind == "prismatic" else "rad")
    last = robot.passive.joint_ids[-1]
    platform = src.frames[robot.passive.platform_frame]
    if platform.parentJoint != last:
        raise ParameterError("platform frame", platform.name, "a frame on the last passive joint")
    platform_frame = model.addFrame(pin.Frame("platform", parent, platform.placement, pin.FrameType.OP_FRAME))
    sockets = []
    for leg in robot.legs:
        placement = platform.placement * pin.SE3(np.eye(3), leg.socket_point)
        frame = pin.Frame(f"socket_{leg.name}", parent, placement, pin.FrameType.OP_FRAME)
        sockets.append(model.addFrame(frame))
    data = model.createData()
    return Chain(
        model=model,
        data=data,
        coordinates=tuple(names),
        units=tuple(units),
        real=np.array(real, dtype=int),
        virtual=np.array(virtual, dtype=int),
        virtual_kinds=tuple(kinds),
        platform_frame=platform_frame,
        socket_frames=tuple(sockets),
        base_points=np.array([leg.base_point for leg in robot.legs]),
    )
