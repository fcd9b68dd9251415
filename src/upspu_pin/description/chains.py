r"""The passive leg as a small Pinocchio chain, rigid or with virtual compliant joints.

Built once per robot, at load (see :func:`upspu_pin.description.robot.build_robot`).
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

from collections.abc import Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from upspu_pin.description.geometry import readonly
from upspu_pin.description.scratch import ScratchPool
from upspu_pin.errors import ParameterError

if TYPE_CHECKING:
    from upspu_pin.description.robot import Leg, PassiveChain

_AXIS_NAMES = ("x", "y", "z")


@dataclass(frozen=True, eq=False)
class Chain:
    """A small Pinocchio model of the passive leg, with platform and socket frames.

    The model is never changed after it is built; scratch space comes from
    :meth:`scratch`, one Pinocchio data per caller.

    Attributes:
        model: The chain's Pinocchio model (1-DOF joints only, so nq = nv);
            read it, never edit it.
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
    coordinates: tuple[str, ...]
    units: tuple[str, ...]
    real: np.ndarray
    virtual: np.ndarray
    virtual_kinds: tuple[str, ...]
    platform_frame: int
    socket_frames: tuple[int, ...]
    base_points: np.ndarray
    _pool: ScratchPool[pin.Data] = field(repr=False)

    def scratch(self) -> AbstractContextManager[pin.Data]:
        """Lend the calling thread a Pinocchio data of :attr:`model`: ``with chain.scratch() as data``."""
        return self._pool.acquire()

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


def _world_axes(model: pin.Model, passive: PassiveChain) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """World axes of the prismatic and revolute passive joints at the neutral pose."""
    data = model.createData()
    q = pin.neutral(model)
    J = pin.computeFrameJacobian(model, data, q, passive.platform_frame, pin.ReferenceFrame.WORLD)
    lin, ang = [], []
    for kind, iv in zip(passive.kinds, passive.idx_v):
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


def build_chain(src: pin.Model, passive: PassiveChain, legs: Sequence[Leg], *, compliant: bool) -> Chain:
    """The passive leg of a robot's model as a small chain.

    Args:
        src: The robot's Pinocchio model.
        passive: Its passive chain.
        legs: Its legs (for the socket frames and base points).
        compliant: Add the virtual joints of the constrained directions.
    """
    lin, ang = _world_axes(src, passive)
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
    for jid, kind in zip(passive.joint_ids, passive.kinds):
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
    last = passive.joint_ids[-1]
    platform = src.frames[passive.platform_frame]
    if platform.parentJoint != last:
        raise ParameterError("platform frame", platform.name, "a frame on the last passive joint")
    platform_frame = model.addFrame(pin.Frame("platform", parent, platform.placement, pin.FrameType.OP_FRAME))
    sockets = []
    for leg in legs:
        placement = platform.placement * pin.SE3(np.eye(3), leg.socket_point)
        frame = pin.Frame(f"socket_{leg.name}", parent, placement, pin.FrameType.OP_FRAME)
        sockets.append(model.addFrame(frame))
    return Chain(
        model=model,
        coordinates=tuple(names),
        units=tuple(units),
        real=readonly(real, int),
        virtual=readonly(virtual, int),
        virtual_kinds=tuple(kinds),
        platform_frame=platform_frame,
        socket_frames=tuple(sockets),
        base_points=readonly([leg.base_point for leg in legs]),
        _pool=ScratchPool(model.createData),
    )
