"""Sweeps of one passive coordinate: ``AXIS=START:STOP:N``, as used by ``upspu-pin view --sweep``.

``AXIS`` and the values follow the one grammar of axes
(:mod:`upspu_pin.description.axes`): a joint name or an alias (``z``,
``rx``, ``theta_x``, the paper's ``theta2``...), case-insensitive; ``START``
and ``STOP`` in the joint's unit (m or rad), angles also in degrees
(``-10deg:10deg:21`` or ``-10:10:21deg``; mixed units are refused).
``N >= 2`` evenly spaced values, both ends included.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.batch.budget import check_frames
from upspu_pin.description import axes
from upspu_pin.description.robot import Robot


@dataclass(frozen=True)
class Sweep:
    """Evenly spaced values of one passive coordinate.

    Attributes:
        joint: The passive joint's name.
        index: Its index in the passive coordinates.
        values: The values [m or rad], (N,).
        unit: ``"m"`` or ``"rad"``.
    """

    joint: str
    index: int
    values: np.ndarray
    unit: str

    def path(self, q: Sequence[float] | np.ndarray) -> np.ndarray:
        """(N, n) passive coordinates: ``q`` with this coordinate swept [m, rad]."""
        base = np.asarray(q, dtype=float)
        out = np.tile(base, (len(self.values), 1))
        out[:, self.index] = self.values
        return out


def aliases(joint: str) -> tuple[str, ...]:
    """The names that ``joint`` answers to, lower case (the grammar of :mod:`upspu_pin.description.axes`)."""
    code = axes.joint_code(joint)
    return (joint.lower(), *(a for a in (axes.code_aliases(code) if code else ()) if a != joint.lower()))


def resolve_axis(robot: Robot, name: str) -> int:
    """The index of the passive coordinate called ``name``.

    Raises:
        UnknownNameError: No passive joint answers to ``name``; lists the names.
        ParameterError: More than one does.
    """
    return robot.passive_joints.index(axes.resolve_axis(robot, name))


def parse_value(text: str, unit: str) -> float:
    """A number in ``unit`` (``"m"`` or ``"rad"``); angles also take ``deg`` (``10deg``).

    Raises:
        ParameterError: Not a number, or a unit that does not fit.
    """
    return axes.parse_number(text, unit=unit)


def parse_sweep(robot: Robot, spec: str, *, max_frames: int | None = None) -> Sweep:
    """Parse ``AXIS=START:STOP:N`` (for example ``z=0.2:1.2:51`` or ``rx=-10deg:10deg:21``).

    Args:
        robot: The robot.
        spec: The sweep.
        max_frames: The frame limit (None: ``UPSPU_MAX_FRAMES`` or 2,000; see
            :mod:`upspu_pin.batch.budget`).

    Raises:
        ParameterError: The text does not follow the grammar, or N < 2.
        SizeLimitError: N is above the frame limit.
        UnknownNameError: No passive joint is called AXIS.
    """
    joint, values = axes.parse_assignment(robot, spec, option="sweep", min_count=2, allow_single=False)
    check_frames(values.count, max_frames=max_frames)  # before any frame is built
    return Sweep(joint, robot.passive_joints.index(joint), values.values, values.unit)
