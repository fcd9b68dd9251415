"""The loaded closed-chain robot: Pinocchio model, loop closures, legs and passive chain."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from upspu_pin.description.convention import UrdfConvention
from upspu_pin.description.parameters import DesignParameters
from upspu_pin.errors import ConventionError

_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
_TOL = 1e-9


@dataclass(frozen=True)
class Leg:
    """One actuated UPS leg, read from the Pinocchio model.

    Attributes:
        name: The loop closure's name (``leg1`` for frames ``closing_leg1_*``).
        joints: Names of the U's two revolute joints and the actuated prismatic joint.
        joint_ids: Their Pinocchio joint ids.
        idx_q: Their indices in the configuration vector.
        idx_v: Their indices in the velocity vector.
        tip_frame: Frame id of ``closing_<name>_1``, the leg's S centre.
        socket_frame: Frame id of ``closing_<name>_2``, on the platform.
        base_point: The U centre B_i in the world frame [m].
        socket_point: The S centre r_i in the platform frame [m].
        length_offset: Leg length minus the prismatic joint's value [m].
        length_limits: Leg length limits (lower, upper) [m].
        u_limits: Limits of the two U joints, ((lower, upper), (lower, upper)) [rad].
        u_frame: Rotation of the first U joint's frame in the world frame.
        u_axes: The U axes w1, w2 and the leg direction p at zero U angles,
            in the first U joint's frame (for the closed-form U angles).
    """

    name: str
    joints: tuple[str, str, str]
    joint_ids: tuple[int, int, int]
    idx_q: tuple[int, int, int]
    idx_v: tuple[int, int, int]
    tip_frame: int
    socket_frame: int
    base_point: np.ndarray
    socket_point: np.ndarray
    length_offset: float
    length_limits: tuple[float, float]
    u_limits: tuple[tuple[float, float], tuple[float, float]]
    u_frame: np.ndarray
    u_axes: tuple[np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class PassiveChain:
    """The central passive leg, read from the Pinocchio model.

    Attributes:
        joints: Passive joint names, from the base to the platform.
        joint_ids: Their Pinocchio joint ids.
        idx_q: Their indices in the configuration vector.
        idx_v: Their indices in the velocity vector.
        kinds: ``"prismatic"`` or ``"revolute"`` for each.
        units: ``"m"`` or ``"rad"`` for each.
        lower: Lower limits [m or rad].
        upper: Upper limits [m or rad].
        platform_frame: Frame id of the platform centre P.
    """

    joints: tuple[str, ...]
    joint_ids: tuple[int, ...]
    idx_q: tuple[int, ...]
    idx_v: tuple[int, ...]
    kinds: tuple[str, ...]
    units: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    platform_frame: int


@dataclass(eq=False)
class Robot:
    """A loaded member of the family (or a user's URDF that follows the convention).

    Attributes:
        name: The robot's name.
        source: Where it was loaded from (variant name or path).
        urdf: The URDF text.
        model: The Pinocchio model (all joints: passive chain and every leg).
        data: A Pinocchio data for ``model``, used as scratch space.
        constraint_models: One 3-D point anchor constraint per leg, between
            ``closing_<leg>_1`` and ``closing_<leg>_2``.
        constraint_datas: Their datas.
        passive: The central passive leg.
        legs: The actuated legs, in closure-name order.
        params: The generator parameters, when the robot comes from the family xacro.
    """

    name: str
    source: str
    urdf: str
    model: pin.Model
    data: pin.Data
    constraint_models: list[pin.PointAnchorConstraintModel]
    constraint_datas: list[pin.PointAnchorConstraintData]
    passive: PassiveChain
    legs: tuple[Leg, ...]
    params: DesignParameters | None = None
    _cache: dict[str, object] = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        """Degrees of freedom (number of passive joints)."""
        return len(self.passive.joints)

    @property
    def m(self) -> int:
        """Number of actuated legs."""
        return len(self.legs)

    @property
    def passive_joints(self) -> tuple[str, ...]:
        """Passive joint names, in coordinate order."""
        return self.passive.joints

    @property
    def actuated_joints(self) -> tuple[str, ...]:
        """Actuated (prismatic) joint names, in leg order."""
        return tuple(leg.joints[2] for leg in self.legs)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n={self.n}, m={self.m}, passive={list(self.passive_joints)})"


def build_robot(
    urdf: str,
    convention: UrdfConvention,
    *,
    source: str,
    params: DesignParameters | None = None,
) -> Robot:
    """Build the closed-chain :class:`Robot` from URDF text and its convention.

    Raises:
        ConventionError: The model is not an nUPS-passive closed chain.
    """
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    frame_ids = {f.name: i for i, f in enumerate(model.frames)}

    sockets = []
    for closure in convention.closures:
        for side in ("1", "2"):
            if f"closing_{closure}_{side}" not in frame_ids:
                raise ConventionError(
                    f"{source}: frame closing_{closure}_{side} is not in the Pinocchio model",
                    sorted(frame_ids),
                )
        sockets.append(model.frames[frame_ids[f"closing_{closure}_2"]])
    platform_joint = sockets[0].parentJoint
    if any(s.parentJoint != platform_joint for s in sockets):
        raise ConventionError(
            f"{source}: the closing_*_2 frames are not all on one platform body",
            [model.names[s.parentJoint] for s in sockets],
        )
    passive = _passive_chain(model, platform_joint, source=source)
    legs = tuple(
        _leg(model, data, closure, frame_ids, passive, convention, source=source)
        for closure in convention.closures
    )
    actuated = {leg.joints[2] for leg in legs}
    stray = [j for j in convention.actuated_joints if j not in actuated]
    if stray:
        raise ConventionError(
            f"{source}: transmissions mark joints that are not a leg's prismatic joint: "
            + ", ".join(stray),
            sorted(actuated),
        )
    constraint_models = []
    for leg in legs:
        tip, socket = model.frames[leg.tip_frame], model.frames[leg.socket_frame]
        cm = pin.PointAnchorConstraintModel(
            model, tip.parentJoint, tip.placement, socket.parentJoint, socket.placement
        )
        cm.name = leg.name
        constraint_models.append(cm)
    return Robot(
        name=convention.robot_name or model.name,
        source=source,
        urdf=urdf,
        model=model,
        data=data,
        constraint_models=constraint_models,
        constraint_datas=[cm.createData() for cm in constraint_models],
        passive=passive,
        legs=legs,
        params=params,
    )


def _joint_kind(model: pin.Model, jid: int) -> str:
    short = str(model.joints[jid].shortname())
    if model.nqs[jid] == 1 and model.nvs[jid] == 1:
        if short in _REVOLUTE:
            return "revolute"
        if short in _PRISMATIC:
            return "prismatic"
    return short


def _joint_axis(model: pin.Model, data: pin.Data, jid: int) -> np.ndarray:
    """The joint's axis in its own frame (data must hold a forward kinematics)."""
    s = np.asarray(data.joints[jid].S).reshape(6)
    axis: np.ndarray = s[3:] if _joint_kind(model, jid) == "revolute" else s[:3]
    return axis / float(np.linalg.norm(axis))


def _passive_chain(model: pin.Model, platform_joint: int, *, source: str) -> PassiveChain:
    chain = [j for j in model.supports[platform_joint] if j != 0]
    kinds = tuple(_joint_kind(model, j) for j in chain)
    bad = [model.names[j] for j, k in zip(chain, kinds) if k not in ("revolute", "prismatic")]
    if bad:
        raise ConventionError(
            f"{source}: passive joints must be 1-DOF revolute or prismatic; not so: "
            + ", ".join(bad),
            [f"{model.names[j]} ({model.joints[j].shortname()})" for j in chain],
        )
    platform_frame = -1
    for i, f in enumerate(model.frames):
        if (
            f.type == pin.FrameType.BODY
            and f.parentJoint == platform_joint
            and model.frames[f.parentFrame].type == pin.FrameType.JOINT
        ):
            platform_frame = i
            break
    if platform_frame < 0:
        raise ConventionError(f"{source}: no body attached to joint {model.names[platform_joint]}")
    idx_q = tuple(model.idx_qs[j] for j in chain)
    return PassiveChain(
        joints=tuple(model.names[j] for j in chain),
        joint_ids=tuple(chain),
        idx_q=idx_q,
        idx_v=tuple(model.idx_vs[j] for j in chain),
        kinds=kinds,
        units=tuple("m" if k == "prismatic" else "rad" for k in kinds),
        lower=np.array([model.lowerPositionLimit[i] for i in idx_q]),
        upper=np.array([model.upperPositionLimit[i] for i in idx_q]),
        platform_frame=platform_frame,
    )


def _leg(
    model: pin.Model,
    data: pin.Data,
    closure: str,
    frame_ids: dict[str, int],
    passive: PassiveChain,
    convention: UrdfConvention,
    *,
    source: str,
) -> Leg:
    tip_id = frame_ids[f"closing_{closure}_1"]
    socket_id = frame_ids[f"closing_{closure}_2"]
    tip = model.frames[tip_id]
    chain = [j for j in model.supports[tip.parentJoint] if j != 0]
    kinds = [_joint_kind(model, j) for j in chain]
    described = [f"{model.names[j]} ({k})" for j, k in zip(chain, kinds)]
    if kinds != ["revolute", "revolute", "prismatic"] or set(chain) & set(passive.joint_ids):
        raise ConventionError(
            f"{source}: leg {closure} must be a U (two revolute joints) then a prismatic "
            "joint, from the base to closing_" + closure + "_1",
            described,
        )
    u1, u2, prism = chain
    if model.names[prism] not in convention.actuated_joints:
        raise ConventionError(
            f"{source}: leg {closure}'s prismatic joint {model.names[prism]} has no transmission",
            convention.actuated_joints,
        )
    for jid in (u2, prism):
        if np.linalg.norm(model.jointPlacements[jid].translation) > _TOL:
            raise ConventionError(
                f"{source}: leg {closure}: joint {model.names[jid]} must sit at the U centre "
                "(zero offset from the previous joint)",
                described,
            )
    a1, a2, a3 = (_joint_axis(model, data, j) for j in chain)
    R12 = model.jointPlacements[u2].rotation
    R23 = model.jointPlacements[prism].rotation
    w2 = R12 @ a2
    p = R12 @ R23 @ a3
    if np.linalg.norm(np.cross(a1, w2)) < 1e-6:
        raise ConventionError(f"{source}: leg {closure}: the U's two axes are parallel", described)
    tip_offset = tip.placement.translation
    offset = float(tip_offset @ a3)
    if np.linalg.norm(tip_offset - offset * a3) > _TOL:
        raise ConventionError(
            f"{source}: leg {closure}: closing_{closure}_1 must lie on the prismatic axis",
            described,
        )
    platform = model.frames[passive.platform_frame]
    socket = model.frames[socket_id]
    r = (platform.placement.actInv(socket.placement)).translation
    iq = [model.idx_qs[j] for j in chain]
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    return Leg(
        name=closure,
        joints=(model.names[u1], model.names[u2], model.names[prism]),
        joint_ids=(u1, u2, prism),
        idx_q=(iq[0], iq[1], iq[2]),
        idx_v=(model.idx_vs[u1], model.idx_vs[u2], model.idx_vs[prism]),
        tip_frame=tip_id,
        socket_frame=socket_id,
        base_point=model.jointPlacements[u1].translation.copy(),
        socket_point=np.array(r),
        length_offset=offset,
        length_limits=(float(lo[iq[2]]) + offset, float(hi[iq[2]]) + offset),
        u_limits=((float(lo[iq[0]]), float(hi[iq[0]])), (float(lo[iq[1]]), float(hi[iq[1]]))),
        u_frame=model.jointPlacements[u1].rotation.copy(),
        u_axes=(a1, w2, p),
    )
