"""Build a design's robot: from the family xacro, or fast, by moving a template's attachment points.

:func:`upspu_pin.load` with generator parameters runs xacro (some 25–60 ms a
design), which is most of a design's evaluation. The attachment parameters
``rb``, ``rp``, ``base_angle``, ``platform_angle``, ``base_stagger`` and
``platform_stagger`` only move the legs' U-joint centres on the base and their
S centres on the platform, as the family xacro places them
(``ups_leg.xacro``)::

    B_i = rb (cos a_i, sin a_i, 0), frame rotated by Rz(a_i),
    a_i = base_angle + (i - 1) 360/m (+ base_stagger for even i);
    r_i = rp (cos b_i, sin b_i, 0),
    b_i = platform_angle + (i - 1) 360/m (+ platform_stagger for even i).

For those a design is built (:func:`design_robot`) from one *template* robot
per process (``up.load`` of the design's other parameters, cached) by editing
a copy of its Pinocchio model (joint ``leg<i>_u1``, frames ``leg<i>_socket``
and ``closing_leg<i>_2``) and reading what that moved
(:func:`~upspu_pin.description.robot.with_moved_attachments`: the robot that
:meth:`~upspu_pin.Robot.with_model` would build, bit for bit, in about half
its time). The discs' inertias (rb, rp) are not edited, so the fast route serves
kinematic and stiffness figures only, never the natural frequencies
(:func:`fast_route` decides). ``tests/test_design_builder.py`` checks it
against ``up.load`` design by design.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from upspu_pin.batch.geometry import Attachments
from upspu_pin.description.load import load
from upspu_pin.description.robot import Robot, attachment_of, with_moved_attachments

#: Generator parameters that only move the legs' attachment points.
PLACEMENT_PARAMETERS = ("rb", "rp", "base_angle", "platform_angle", "base_stagger", "platform_stagger")
#: Cached template robots per process (one per variant and fixed parameters).
_TEMPLATES = 16


def fast_route(parameter_names: tuple[str, ...], *, needs_inertia: bool) -> bool:
    """Whether designs varying ``parameter_names`` may be built by :func:`design_robot`'s fast route."""
    return not needs_inertia and all(name in PLACEMENT_PARAMETERS for name in parameter_names)


def design_robot(variant: str, params: Mapping[str, object], *, fast: bool) -> Robot:
    """The robot of ``variant`` with generator parameters ``params``.

    Args:
        variant: A registered variant.
        params: Generator parameters overriding the variant's.
        fast: Move a template's attachment points (only the parameters of
            :data:`PLACEMENT_PARAMETERS` may vary; the template carries the others).

    Raises:
        UpspuError: The design cannot be built (bad parameter, bad model).
    """
    if not fast:
        return load(variant, **params)
    template, moves, new = _placed(variant, params)
    model = template.model
    for i, jid in enumerate(moves.joints):
        model.jointPlacements[jid] = moves.leads[i] * _base_origin(new, i + 1, len(moves.joints))
        move = moves.backs[i] * _platform_origin(new, i + 1, len(moves.joints))
        for fid, placement in zip(moves.frames[i], moves.placements[i]):
            model.frames[fid].placement = placement * move
    return with_moved_attachments(template, model, name=f"{template.name}-design")


def design_attachments(variant: str, params: Mapping[str, object]) -> tuple[Robot, Attachments]:
    """A fast-route design's template and where the design's legs attach, without building its robot.

    The base points, socket points and U frames that
    :func:`design_robot` ``(variant, params, fast=True)`` gives its robot,
    bit for bit (the same placements, composed in the same order), in about a
    tenth of its time: what :func:`upspu_pin.batch.attached.sweep_attached` needs.

    Raises:
        UpspuError: The design cannot be built (bad parameter, bad model).
    """
    template, moves, new = _placed(variant, params)
    m = len(moves.joints)
    legs = []
    for i in range(m):
        move = moves.backs[i] * _platform_origin(new, i + 1, m)
        legs.append(attachment_of(moves.leads[i] * _base_origin(new, i + 1, m), moves.platform,
                                  moves.placements[i][moves.socket[i]] * move))
    return template, Attachments(np.array([leg["base_point"] for leg in legs]),
                                 np.array([leg["socket_point"] for leg in legs]),
                                 np.array([leg["u_frame"] for leg in legs]))


class _Moves(NamedTuple):
    """What a template's design edits compose with, per leg (computed once per template).

    Attributes:
        joints: Each leg's first U joint (``leg<i>_u1``).
        leads: Its placement times the inverse of the template's base origin.
        backs: The inverse of the template's platform origin.
        frames: The leg's platform frames (``leg<i>_socket``, ``closing_leg<i>_2``).
        placements: Their placements in the template.
        socket: Which of them is the leg's socket frame.
        platform: The platform frame's placement.
    """

    joints: tuple[int, ...]
    leads: tuple[pin.SE3, ...]
    backs: tuple[pin.SE3, ...]
    frames: tuple[tuple[int, ...], ...]
    placements: tuple[tuple[pin.SE3, ...], ...]
    socket: tuple[int, ...]
    platform: pin.SE3


def _placed(variant: str, params: Mapping[str, object]) -> tuple[Robot, _Moves, dict[str, float]]:
    """The template, its moves and the design's placement parameters (checked: ParameterError)."""
    placement = {k: float(v) for k, v in params.items() if k in PLACEMENT_PARAMETERS}  # type: ignore[arg-type]
    others = tuple(sorted((k, v) for k, v in params.items() if k not in PLACEMENT_PARAMETERS))
    template = _template(variant, others)
    base = template.params
    assert base is not None  # a variant's robot always carries its parameters
    base.replace(**placement)  # the parameters' own checks (ParameterError)
    new = {name: placement.get(name, float(getattr(base, name))) for name in PLACEMENT_PARAMETERS}
    return template, _moves(variant, others), new


@functools.lru_cache(maxsize=_TEMPLATES)
def _moves(variant: str, others: tuple[tuple[str, object], ...]) -> _Moves:
    template = _template(variant, others)
    base = template.params
    assert base is not None
    old = {name: float(getattr(base, name)) for name in PLACEMENT_PARAMETERS}
    model = template.model
    joints = tuple(model.getJointId(f"leg{i}_u1") for i in range(1, base.m + 1))
    frames = tuple(tuple(model.getFrameId(f) for f in (f"leg{i}_socket", f"closing_leg{i}_2"))
                   for i in range(1, base.m + 1))
    if [leg.joint_ids[0] for leg in template.legs] != list(joints) or any(
            leg.socket_frame not in ids for leg, ids in zip(template.legs, frames)):
        raise AssertionError(f"{template.name}: legs not named as the family xacro names them")
    return _Moves(
        joints=joints,
        leads=tuple(model.jointPlacements[jid] * _base_origin(old, i + 1, base.m).inverse()
                    for i, jid in enumerate(joints)),
        backs=tuple(_platform_origin(old, i + 1, base.m).inverse() for i in range(base.m)),
        frames=frames,
        placements=tuple(tuple(pin.SE3(model.frames[fid].placement) for fid in ids) for ids in frames),
        socket=tuple(ids.index(leg.socket_frame) for leg, ids in zip(template.legs, frames)),
        platform=pin.SE3(model.frames[template.passive.platform_frame].placement),
    )


@functools.lru_cache(maxsize=_TEMPLATES)
def _template(variant: str, others: tuple[tuple[str, object], ...]) -> Robot:
    return load(variant, **dict(others))


def _angle(values: dict[str, float], i: int, m: int, which: str) -> float:
    stagger = values[f"{which}_stagger"] if i % 2 == 0 else 0.0
    return math.radians(values[f"{which}_angle"] + (i - 1) * 360.0 / m + stagger)


def _base_origin(values: dict[str, float], i: int, m: int) -> pin.SE3:
    a = _angle(values, i, m, "base")
    rotation = np.array([[math.cos(a), -math.sin(a), 0.0], [math.sin(a), math.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(rotation, values["rb"] * np.array([math.cos(a), math.sin(a), 0.0]))


def _platform_origin(values: dict[str, float], i: int, m: int) -> pin.SE3:
    b = _angle(values, i, m, "platform")
    return pin.SE3(np.eye(3), values["rp"] * np.array([math.cos(b), math.sin(b), 0.0]))
