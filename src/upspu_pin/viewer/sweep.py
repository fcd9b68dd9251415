"""Sweeps of one passive coordinate: ``AXIS=START:STOP:N``, as used by ``upspu-pin view --sweep``.

``AXIS`` is a passive joint: its full name (``passive_pz``), the name without
``passive_`` (``pz``, ``rx``), or a Cartesian short form: ``x``, ``y``, ``z``
for ``p<axis>`` and ``theta_x``, ``theta_y``, ``theta_z`` (or ``thetax``...)
for ``r<axis>``. Names are case-insensitive; a short form that matches more
than one joint is refused. The paper's theta2 and theta3 are the U angles
(``passive_rx``, ``passive_ry`` of ``3ups_pu``) but are not accepted, as
their meaning depends on the variant.

``START`` and ``STOP`` are in the joint's unit (m or rad); angles also take a
``deg`` suffix (``10deg``). ``N >= 2`` evenly spaced values, both ends included.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_VALUE = re.compile(rf"^\s*({_NUMBER})\s*(deg|°|rad|m)?\s*$")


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
    """The names that ``joint`` answers to, lower case."""
    names = [joint.lower()]
    short = joint.lower().removeprefix("passive_")
    if short != names[0]:
        names.append(short)
    if len(short) == 2 and short[1] in "xyz":
        if short[0] == "p":
            names.append(short[1])
        elif short[0] == "r":
            names += [f"theta_{short[1]}", f"theta{short[1]}"]
    return tuple(names)


def resolve_axis(robot: Robot, name: str) -> int:
    """The index of the passive coordinate called ``name`` (see the module's grammar).

    Raises:
        UnknownNameError: No passive joint answers to ``name``; lists the names.
        ParameterError: More than one does.
    """
    key = name.strip().lower()
    joints = robot.passive_joints
    exact = [i for i, j in enumerate(joints) if j.lower() == key]
    if exact:
        return exact[0]
    hits = [i for i, j in enumerate(joints) if key in aliases(j)]
    if len(hits) == 1:
        return hits[0]
    if not hits:
        raise UnknownNameError("passive coordinate", name, [a for j in joints for a in aliases(j)])
    raise ParameterError("sweep axis", name, "one of " + ", ".join(joints[i] for i in hits) + " (ambiguous)")


def parse_value(text: str, unit: str) -> float:
    """A number in ``unit`` (``"m"`` or ``"rad"``); angles also take ``deg`` (``10deg``).

    Raises:
        ParameterError: Not a number, or a unit that does not fit.
    """
    match = _VALUE.match(text)
    if not match:
        hint = ", or degrees like 10deg" if unit == "rad" else ""
        raise ParameterError("value", text, f"a number [{unit}]{hint}")
    value, suffix = float(match.group(1)), match.group(2)
    if suffix in ("deg", "°"):
        if unit != "rad":
            raise ParameterError("value", text, f"a length [{unit}], not an angle")
        return math.radians(value)
    if suffix is not None and suffix != unit:
        raise ParameterError("value", text, f"a value in {unit}")
    return value


def parse_sweep(robot: Robot, spec: str) -> Sweep:
    """Parse ``AXIS=START:STOP:N`` (for example ``z=0.2:1.2:51`` or ``rx=-10deg:10deg:21``).

    Raises:
        ParameterError: The text does not follow the grammar, or N < 2.
        UnknownNameError: No passive joint is called AXIS.
    """
    axis, sep, rest = spec.partition("=")
    parts = rest.split(":")
    if not sep or len(parts) != 3 or not axis.strip():
        raise ParameterError("sweep", spec, "AXIS=START:STOP:N, for example z=0.2:1.2:51")
    index = resolve_axis(robot, axis)
    unit = robot.passive.units[index]
    start, stop = parse_value(parts[0], unit), parse_value(parts[1], unit)
    try:
        count = int(parts[2])
    except ValueError:
        count = 0
    if count < 2:
        raise ParameterError("sweep", spec, "N, the number of values, an integer >= 2")
    return Sweep(robot.passive_joints[index], index, np.linspace(start, stop, count), unit)
