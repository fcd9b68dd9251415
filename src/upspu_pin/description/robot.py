"""The loaded closed-chain robot: Pinocchio model, loop closures, legs and passive chain.

A :class:`Robot` is immutable. Everything derived from its Pinocchio model
(the legs, the passive chain, the :class:`RobotGeometry` of the fast paths
and the batch kernels, the passive-leg chains of the statics) is computed
once, here, in :func:`assemble`, and nothing can change it afterwards:
dataclasses are frozen, arrays read-only, and :attr:`Robot.model` hands out a
copy. Scratch space (Pinocchio datas) comes from :meth:`Robot.scratch`, one
per caller and thread, so every public function is safe to call from many
threads on one robot. Another geometry is another robot:
:meth:`Robot.with_model` builds one from an edited Pinocchio model, and
:func:`upspu_pin.load` from new parameters.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable, Sequence
from contextlib import AbstractContextManager
from dataclasses import dataclass, field, replace
from typing import Generic, TypeVar

import numpy as np
import pinocchio as pin

from upspu_pin.description.chains import Chain, build_chain
from upspu_pin.description.convention import UrdfConvention
from upspu_pin.description.geometry import (
    PRISMATIC,
    REVOLUTE,
    RobotGeometry,
    cross_first,
    quadratic_forms,
    readonly,
    u_safe_cone,
)
from upspu_pin.description.parameters import DesignParameters
from upspu_pin.description.scratch import ScratchPool
from upspu_pin.errors import ConventionError, ModelFileError, UnderactuatedError

_REVOLUTE = ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned")
_PRISMATIC = ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned")
_TOL = 1e-9
_T = TypeVar("_T")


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
        q_index: ``idx_q`` as a slice when contiguous (cheaper to index with), else an array.
        v_index: ``idx_v`` likewise.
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
    q_index: slice | np.ndarray
    v_index: slice | np.ndarray


@dataclass(frozen=True, eq=False)
class Scratch:
    """Scratch space of one caller: a Pinocchio data and constraint datas of the robot's model.

    Attributes:
        model: The robot's own Pinocchio model: read it, never edit it.
        data: A Pinocchio data for ``model``, this caller's alone.
        constraint_models: The robot's point-anchor loop closures (read only).
        constraint_datas: Their datas, this caller's alone.
        q: A configuration vector for the passive joints: set only the
            passive entries (``robot.passive.idx_q``); the legs' stay neutral.
    """

    model: pin.Model
    data: pin.Data
    constraint_models: tuple[pin.PointAnchorConstraintModel, ...]
    constraint_datas: tuple[pin.PointAnchorConstraintData, ...]
    q: np.ndarray


class _Once(Generic[_T]):
    """A value built by its first ``get``, once, whichever thread asks first (the others wait)."""

    def __init__(self, build: Callable[[], _T]) -> None:
        self._build: Callable[[], _T] | None = build
        self._value: _T | None = None
        self._lock = threading.Lock()

    def get(self) -> _T:
        value = self._value
        if value is None:
            with self._lock:
                if self._value is None:
                    assert self._build is not None
                    self._value = self._build()
                    self._build = None  # the closure's model and legs are not kept twice
                value = self._value
        return value


@dataclass(frozen=True, eq=False)
class Robot:
    """A loaded member of the family (or a user's URDF that follows the convention).

    Immutable: build another robot for another geometry (:meth:`with_model`,
    or :func:`upspu_pin.load` with other parameters). Safe to share between
    threads.

    Attributes:
        name: The robot's name.
        source: Where it was loaded from (variant name or path).
        urdf: The URDF text it was built from (for a robot made by
            :meth:`with_model`, the original robot's text).
        passive: The central passive leg.
        legs: The actuated legs, in closure-name order.
        geometry: Placements, axes, attachment points and limits as read-only arrays.
        convention: The loop closures and actuated joints the URDF declares.
        params: The generator parameters, when the robot comes from the family xacro.
    """

    name: str
    source: str
    urdf: str
    passive: PassiveChain
    legs: tuple[Leg, ...]
    geometry: RobotGeometry
    convention: UrdfConvention
    params: DesignParameters | None
    _model: pin.Model = field(repr=False)
    _constraints: tuple[pin.PointAnchorConstraintModel, ...] = field(repr=False)
    _chains: tuple[_Once[Chain], _Once[Chain]] = field(repr=False)
    _neutral: np.ndarray = field(repr=False)
    _pool: ScratchPool[Scratch] = field(repr=False)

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

    @property
    def model(self) -> pin.Model:
        """A copy of the Pinocchio model (all joints: passive chain and every leg).

        Editing the copy changes nothing in this robot; pass it to
        :meth:`with_model` to build a robot with the edited geometry.
        """
        return pin.Model(self._model)

    @property
    def constraint_models(self) -> list[pin.PointAnchorConstraintModel]:
        """Copies of the loop closures: one 3-D point anchor per leg.

        Each is between ``closing_<leg>_1`` and ``closing_<leg>_2`` (frames of :attr:`model`).
        """
        return [_point_anchor(self._model, self.legs[i], cm.name) for i, cm in enumerate(self._constraints)]

    @property
    def neutral_configuration(self) -> np.ndarray:
        """A new copy of Pinocchio's neutral configuration of :attr:`model`."""
        return self._neutral.copy()

    def scratch(self) -> AbstractContextManager[Scratch]:
        """Lend the calling thread scratch space: ``with robot.scratch() as ws: ...``.

        Each thread, and each nested call within a thread, gets its own
        :class:`Scratch`; the robot's model is shared and never written.
        """
        return self._pool.acquire()

    def __reduce__(self) -> tuple[object, ...]:
        """Pickle as what :func:`assemble` needs (Pinocchio's constraint models do not pickle).

        The copy is rebuilt by :func:`assemble` from a copy of the model: the
        same geometry, bit for bit, with its own scratch space (a Dask worker's
        robot, say).
        """
        return (_rebuild, (pin.Model(self._model), self.convention, self.source, self.urdf,
                           self.name, self.params))

    def chain(self, *, compliant: bool = False) -> Chain:
        """The passive leg as a small chain (rigid, or with the virtual compliant joints)."""
        return self._chains[1 if compliant else 0].get()

    def with_model(self, model: pin.Model, *, name: str | None = None) -> Robot:
        """A new robot from an edited copy of this robot's Pinocchio model.

        The loop closures and actuated joints are this robot's (same frame and
        joint names); everything derived from the model (legs, attachment
        points, limits, geometry) is read afresh from ``model``. The model is
        copied, so later edits to ``model`` do not reach the new robot.

        Args:
            model: A Pinocchio model, typically ``robot.model`` edited.
            name: The new robot's name (default: this one's, with ``-edited``).

        Raises:
            ConventionError: The edited model no longer follows the convention.
        """
        if not isinstance(model, pin.Model):
            raise ConventionError(f"with_model needs a pinocchio.Model, not {type(model).__name__}")
        return assemble(
            pin.Model(model),
            self.convention,
            source=f"{self.source} (edited model)",
            urdf=self.urdf,
            name=name if name is not None else f"{self.name}-edited",
            params=None,
        )

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n={self.n}, m={self.m}, passive={list(self.passive_joints)})"


def build_robot(
    urdf: str,
    convention: UrdfConvention,
    *,
    source: str,
    params: DesignParameters | None = None,
    name: str | None = None,
) -> Robot:
    """Build the closed-chain :class:`Robot` from URDF text and its convention.

    Raises:
        ConventionError: The model is not an nUPS-passive closed chain.
        UnderactuatedError: It has fewer legs than degrees of freedom.
    """
    model = pin.buildModelFromXML(urdf)
    return assemble(
        model, convention, source=source, urdf=urdf,
        name=name or convention.robot_name or model.name, params=params,
    )


def _rebuild(model: pin.Model, convention: UrdfConvention, source: str, urdf: str, name: str,
             params: DesignParameters | None) -> Robot:
    """The robot that :meth:`Robot.__reduce__` pickled."""
    return assemble(model, convention, source=source, urdf=urdf, name=name, params=params)


def assemble(
    model: pin.Model,
    convention: UrdfConvention,
    *,
    source: str,
    urdf: str,
    name: str,
    params: DesignParameters | None,
) -> Robot:
    """Read everything the package needs from ``model``, once, into an immutable :class:`Robot`.

    ``model`` becomes the robot's own: the caller must not keep editing it.

    Raises:
        ConventionError: The model is not an nUPS-passive closed chain, or a
            passive or leg joint lacks finite limits.
        UnderactuatedError: Fewer legs (m) than degrees of freedom (n).
        ModelFileError: A body's inertia is not physical (:func:`check_inertias`).
    """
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
    if not sockets:
        raise ConventionError(f"{source}: no loop closure (frames closing_<name>_1/_2)", sorted(frame_ids))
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
    if len(legs) < len(passive.joints):
        raise UnderactuatedError(source, len(legs), len(passive.joints))
    actuated = {leg.joints[2] for leg in legs}
    stray = [j for j in convention.actuated_joints if j not in actuated]
    if stray:
        raise ConventionError(
            f"{source}: transmissions mark joints that are not a leg's prismatic joint: "
            + ", ".join(stray),
            sorted(actuated),
        )
    _check_limits(model, passive, legs, source=source)
    check_inertias(model, source=source)
    geometry = _geometry(model, data, passive, legs, source=source)
    return _robot(model, convention, passive, legs, geometry, source=source, urdf=urdf, name=name,
                  params=params)


def with_moved_attachments(robot: Robot, model: pin.Model, *, name: str) -> Robot:
    """``robot.with_model(model, name=name)`` for a model whose edit moved the legs' attachments only.

    ``model`` must be a copy of ``robot.model`` in which nothing but the
    placements of each leg's first U joint and of its platform frames
    (``closing_<leg>_2`` and the frames beside it) changed, as a design's
    attachment parameters move them (:func:`upspu_pin.design.builder.design_robot`).
    What such an edit changes -- each leg's base point, socket point and U
    frame, the constraints and the arrays built from them -- is read from
    ``model`` by the functions :func:`assemble` reads it with, so the robot is
    ``with_model``'s, bit for bit (``tests/test_design_builder.py``); what it
    cannot change (the passive chain, the limits, the joints' kinds and axes,
    the U axes in their frames and the safe cones, the inertias and their
    checks) is ``robot``'s. About half of :func:`assemble`'s time.
    """
    moved = [_leg_placements(model, leg.joint_ids[0], leg.socket_frame, robot.passive) for leg in robot.legs]
    legs = tuple(replace(leg, base_point=at["base_point"], socket_point=at["socket_point"],
                         u_frame=at["u_frame"]) for leg, at in zip(robot.legs, moved))
    geometry = replace(robot.geometry, **_attachment_arrays(legs))  # the rest is robot's
    return _robot(model, robot.convention, robot.passive, legs, geometry,
                  source=f"{robot.source} (edited model)", urdf=robot.urdf, name=name, params=None)


def _robot(
    model: pin.Model,
    convention: UrdfConvention,
    passive: PassiveChain,
    legs: tuple[Leg, ...],
    geometry: RobotGeometry,
    *,
    source: str,
    urdf: str,
    name: str,
    params: DesignParameters | None,
) -> Robot:
    """The :class:`Robot` of ``model`` with what was read from it: its loop closures, chains and scratch."""
    constraints = tuple(_point_anchor(model, leg, leg.name) for leg in legs)
    chains = (  # built on first use: sweeps and designs never ask for them (about 0.4 ms a robot)
        _Once(lambda: build_chain(model, passive, legs, compliant=False)),
        _Once(lambda: build_chain(model, passive, legs, compliant=True)),
    )

    def new_scratch() -> Scratch:
        return Scratch(
            model=model,
            data=model.createData(),
            constraint_models=constraints,
            constraint_datas=tuple(cm.createData() for cm in constraints),
            q=pin.neutral(model),
        )

    return Robot(
        name=name,
        source=source,
        urdf=urdf,
        passive=passive,
        legs=legs,
        geometry=geometry,
        convention=convention,
        params=params,
        _model=model,
        _constraints=constraints,
        _chains=chains,
        _neutral=readonly(pin.neutral(model)),
        _pool=ScratchPool(new_scratch),
    )


#: Rounding allowed in the inertia checks, relative to the body's largest principal moment.
INERTIA_RTOL = 1e-9


def check_inertias(model: pin.Model, *, source: str) -> None:
    """Every body's inertia is physical: finite, mass >= 0, principal moments >= 0, triangle inequality.

    The rotational inertia about the centre of mass has principal moments
    I1 <= I2 <= I3 that a real mass distribution satisfies with I1 >= 0 and
    I1 + I2 >= I3 (each up to ``INERTIA_RTOL`` I3). A Pinocchio body is a
    joint's links lumped together; the error names them.

    Raises:
        ModelFileError: The first body that breaks a rule, with its links, the
            moments [kg·m²] and the rule.
    """
    if model.njoints <= 1:
        return
    inertias = [model.inertias[jid] for jid in range(1, model.njoints)]
    masses = np.array([float(inertia.mass) for inertia in inertias])
    rotational = np.array([np.array(inertia.inertia) for inertia in inertias])
    # Every body at once (a batched eigvalsh runs LAPACK's routine on each matrix: the same
    # numbers as a call each), then the first body that breaks a rule, if any, in joint order.
    symmetric = (rotational + rotational.transpose(0, 2, 1)) / 2
    try:
        all_moments = np.linalg.eigvalsh(symmetric)
    except np.linalg.LinAlgError:  # LAPACK did not converge on a non-finite matrix: no moments
        all_moments = np.array([_principal_moments(a) for a in symmetric])
    with np.errstate(invalid="ignore"):  # NaN or inf breaks the first rule (LAPACK's moments of
        # a matrix with NaN may even be finite)
        slacks = INERTIA_RTOL * np.maximum(np.abs(all_moments).max(axis=1), 0.0)
        rules = (  # per body, in the order they are reported
            ~(np.isfinite(masses) & (masses >= 0) & np.isfinite(rotational).all(axis=(1, 2))
              & np.isfinite(all_moments).all(axis=1)),
            all_moments[:, 0] < -slacks,
            all_moments[:, 0] + all_moments[:, 1] < all_moments[:, 2] - slacks,
        )
    broken = np.flatnonzero(rules[0] | rules[1] | rules[2])
    if not broken.size:
        return
    index = int(broken[0])
    jid, mass, moments = index + 1, float(masses[index]), all_moments[index]
    problem = [
        f"mass {mass:.6g} kg, inertia {_moments(rotational[index].ravel())} kg·m²; "
        "expected a finite mass >= 0 and a finite inertia",
        f"principal moment {moments[0]:.6g} kg·m² (moments {_moments(moments)}); "
        "expected every principal moment >= 0",
        f"principal moments {_moments(moments)} kg·m² break the triangle inequality; "
        "expected I1 + I2 >= I3",
    ][next(rule for rule, flags in enumerate(rules) if flags[index])]
    links = [f.name for f in model.frames if f.parentJoint == jid and f.type == pin.FrameType.BODY]
    raise ModelFileError(source, f"link {' + '.join(links) or model.names[jid]} (body of joint "
                                 f"{model.names[jid]}): non-physical inertia: {problem}")


def _principal_moments(inertia: np.ndarray) -> np.ndarray:
    """The eigenvalues of one symmetric 3 x 3 inertia, or NaN where LAPACK does not converge."""
    try:
        return np.linalg.eigvalsh(inertia)
    except np.linalg.LinAlgError:
        return np.full(3, np.nan)


def _moments(moments: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in moments) + ")"


def _common_axis(directions: np.ndarray) -> int:
    """The axis index when every direction is exactly the same coordinate axis (+x, +y, +z), else -1."""
    for axis in range(3):
        if all(d[axis] == 1.0 and d[(axis + 1) % 3] == 0.0 and d[(axis + 2) % 3] == 0.0 for d in directions):
            return axis
    return -1


def _point_anchor(model: pin.Model, leg: Leg, name: str) -> pin.PointAnchorConstraintModel:
    tip, socket = model.frames[leg.tip_frame], model.frames[leg.socket_frame]
    cm = pin.PointAnchorConstraintModel(
        model, tip.parentJoint, tip.placement, socket.parentJoint, socket.placement
    )
    cm.name = name
    return cm


def _check_limits(model: pin.Model, passive: PassiveChain, legs: tuple[Leg, ...], *, source: str) -> None:
    """Every passive and leg joint needs finite limits with lower <= upper."""
    joints = list(passive.joint_ids) + [j for leg in legs for j in leg.joint_ids]
    for jid in joints:
        i = model.idx_qs[jid]
        lower, upper = float(model.lowerPositionLimit[i]), float(model.upperPositionLimit[i])
        if not (math.isfinite(lower) and math.isfinite(upper) and lower <= upper):
            raise ConventionError(
                f"{source}: joint {model.names[jid]} has limits [{lower:.6g}, {upper:.6g}]; "
                "they must be finite with lower <= upper",
                [model.names[j] for j in joints],
            )


def _geometry(
    model: pin.Model, data: pin.Data, passive: PassiveChain, legs: tuple[Leg, ...], *, source: str
) -> RobotGeometry:
    """Pack the passive chain's placements and the legs into read-only arrays."""
    chain = passive.joint_ids
    parents = [0, *chain[:-1]]
    for jid, parent in zip(chain, parents):
        if model.parents[jid] != parent:
            raise ConventionError(
                f"{source}: passive joint {model.names[jid]} does not follow "
                f"{model.names[parent]} in one serial chain",
                [model.names[j] for j in chain],
            )
    frame = model.frames[passive.platform_frame]
    if frame.parentJoint != chain[-1]:
        raise ConventionError(
            f"{source}: the platform frame {frame.name} is not on the last passive joint",
            [model.names[j] for j in chain],
        )
    placements = [model.jointPlacements[jid] for jid in chain]
    return RobotGeometry(
        kinds=readonly([REVOLUTE if k == "revolute" else PRISMATIC for k in passive.kinds], np.int8),
        axes=readonly([_joint_axis(model, data, jid) for jid in chain]),
        rotations=readonly([p.rotation for p in placements]),
        translations=readonly([p.translation for p in placements]),
        platform_rotation=readonly(frame.placement.rotation),
        platform_translation=readonly(frame.placement.translation),
        lower=readonly(passive.lower),
        upper=readonly(passive.upper),
        **_leg_arrays(passive, legs),
    )


def _leg_arrays(passive: PassiveChain, legs: tuple[Leg, ...]) -> dict[str, np.ndarray]:
    """The fields of :class:`RobotGeometry` that the legs give (all but the passive chain's)."""
    u_axes = np.array([leg.u_axes for leg in legs])
    u_lower = np.array([[lim[0] for lim in leg.u_limits] for leg in legs])
    u_upper = np.array([[lim[1] for lim in leg.u_limits] for leg in legs])
    cone = u_safe_cone(u_axes, u_lower, u_upper)
    return {
        "length_lower": readonly([leg.length_limits[0] for leg in legs]),
        "length_upper": readonly([leg.length_limits[1] for leg in legs]),
        "length_offsets": readonly([leg.length_offset for leg in legs]),
        "u_axes": readonly(u_axes),
        "u_lower": readonly(u_lower),
        "u_upper": readonly(u_upper),
        "u_cone_cos": readonly(cone),
        "pose_lower": readonly(np.concatenate([passive.lower, [leg.length_limits[0] for leg in legs], cone])),
        "pose_upper": readonly(np.concatenate([passive.upper, [leg.length_limits[1] for leg in legs],
                                               np.full(len(legs), np.inf)])),
        **_attachment_arrays(legs),
    }


def _attachment_arrays(legs: tuple[Leg, ...]) -> dict[str, np.ndarray]:
    """The fields of :class:`RobotGeometry` that the legs' attachments give: all that moving them changes.

    Each leg's base point, socket point and U frame, and what is computed from
    them; the rest of :func:`_leg_arrays` (U axes in the U frame, limits, safe
    cones) moving the attachments leaves as it was (:func:`with_moved_attachments`).
    """
    sockets = np.array([leg.socket_point for leg in legs])
    bases = np.array([leg.base_point for leg in legs])
    zero = u_zero_directions([leg.u_frame for leg in legs], [leg.u_axes[2] for leg in legs])
    return {
        "base_points": readonly(bases),
        "socket_points": readonly(sockets),
        "u_frames": readonly([leg.u_frame for leg in legs]),
        "u_zero_directions": readonly(zero),
        "u_common_axis": readonly(_common_axis(zero), int),
        "forms": readonly(quadratic_forms(sockets, bases)),
    }


def u_zero_directions(u_frames: Sequence[np.ndarray] | np.ndarray,
                      zero_axes: Sequence[np.ndarray] | np.ndarray) -> np.ndarray:
    """(m, 3) each leg's direction at zero U angles, world frame: its U frame times its U's zero axis ``p``.

    Args:
        u_frames: Per leg, the (3, 3) rotation of its first U joint's frame.
        zero_axes: Per leg, the leg's direction at zero U angles in that frame (``u_axes[2]``).
    """
    return np.array([frame @ p for frame, p in zip(u_frames, zero_axes)])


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
    out: np.ndarray = axis / float(np.linalg.norm(axis))
    return out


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
        lower=readonly([model.lowerPositionLimit[i] for i in idx_q]),
        upper=readonly([model.upperPositionLimit[i] for i in idx_q]),
        platform_frame=platform_frame,
        q_index=_index(idx_q),
        v_index=_index(tuple(model.idx_vs[j] for j in chain)),
    )


def _index(indices: tuple[int, ...]) -> slice | np.ndarray:
    first = indices[0]
    if list(indices) == list(range(first, first + len(indices))):
        return slice(first, first + len(indices))
    return readonly(indices, int)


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
    if np.linalg.norm(cross_first(a1, w2)) < 1e-6:
        raise ConventionError(f"{source}: leg {closure}: the U's two axes are parallel", described)
    tip_offset = tip.placement.translation
    offset = float(tip_offset @ a3)
    if np.linalg.norm(tip_offset - offset * a3) > _TOL:
        raise ConventionError(
            f"{source}: leg {closure}: closing_{closure}_1 must lie on the prismatic axis",
            described,
        )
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
        length_offset=offset,
        length_limits=(float(lo[iq[2]]) + offset, float(hi[iq[2]]) + offset),
        u_limits=((float(lo[iq[0]]), float(hi[iq[0]])), (float(lo[iq[1]]), float(hi[iq[1]]))),
        u_axes=(readonly(a1), readonly(w2), readonly(p)),
        **_leg_placements(model, u1, socket_id, passive),
    )


def _leg_placements(
    model: pin.Model, u1: int, socket_id: int, passive: PassiveChain
) -> dict[str, np.ndarray]:
    """The fields of a :class:`Leg` that its attachment placements give: base point, socket point, U frame."""
    return attachment_of(model.jointPlacements[u1], model.frames[passive.platform_frame].placement,
                         model.frames[socket_id].placement)


def attachment_of(u1_placement: pin.SE3, platform_placement: pin.SE3, socket_placement: pin.SE3
                  ) -> dict[str, np.ndarray]:
    """A leg's base point, socket point and U frame, from the placements of its attachments.

    Args:
        u1_placement: The placement of the leg's first U joint in its parent (the base).
        platform_placement: The platform frame's placement in its parent joint.
        socket_placement: The leg's socket frame's placement in the same joint.

    Returns:
        ``base_point`` (3,) [m], ``socket_point`` (3,), platform frame [m], ``u_frame`` (3, 3).
    """
    return {
        "base_point": readonly(u1_placement.translation),
        "socket_point": readonly((platform_placement.actInv(socket_placement)).translation),
        "u_frame": readonly(u1_placement.rotation),
    }
