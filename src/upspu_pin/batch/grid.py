r"""Pose grids over named passive axes: ``z=0.2:1.2:101 theta2=10deg theta3=0``.

Axes are named after the passive joints (``passive_pz``, ``passive_rx``...).
Short aliases, for joints named ``<prefix>_<code>`` with code one of px, py,
pz, rx, ry, rz:

* ``x``, ``y``, ``z`` for the prismatic px, py, pz; ``rx``, ``ry``, ``rz``
  (and ``px``, ``py``, ``pz``) for the codes themselves;
* ``theta2``, ``theta3``: the paper's names for the U angles of the central
  leg, the rx and ry joints.

A value is ``start:stop:count`` (``count`` evenly spaced values, both ends
included) or a single number. ``deg`` after a number, or after the whole
range, gives degrees (revolute axes only); plain numbers are SI [m, rad].
The grid is the Cartesian product of the axes, the last passive joint
varying fastest (``numpy.meshgrid(..., indexing="ij")`` in joint order).
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError

_CODES = ("px", "py", "pz", "rx", "ry", "rz")
_PAPER = {"rx": "theta2", "ry": "theta3"}
_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(deg)?\s*$")


@dataclass(frozen=True)
class PoseGrid:
    """A Cartesian grid of passive coordinates.

    Attributes:
        axes: The passive joint names, in joint order.
        values: The values along each axis [m or rad].
        units: ``"m"`` or ``"rad"`` for each axis.
    """

    axes: tuple[str, ...]
    values: tuple[np.ndarray, ...]
    units: tuple[str, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values along each axis."""
        return tuple(len(v) for v in self.values)

    @property
    def size(self) -> int:
        """Number of poses."""
        return math.prod(self.shape)

    @property
    def q(self) -> np.ndarray:
        """(size, n) poses, the last axis varying fastest."""
        mesh = np.meshgrid(*self.values, indexing="ij")
        return np.stack([m.reshape(-1) for m in mesh], axis=1)


def axis_aliases(robot: Robot) -> dict[str, str]:
    """Every accepted axis name (joint names and aliases) to its joint name."""
    names: dict[str, str] = {}
    for joint in robot.passive.joints:
        names[joint] = joint
    for joint in robot.passive.joints:
        code = joint.rsplit("_", 1)[-1]
        if code not in _CODES:
            continue
        aliases = [code] + ([code[1]] if code[0] == "p" else []) + (
            [_PAPER[code]] if code in _PAPER else []
        )
        for alias in aliases:
            names.setdefault(alias, joint)
    return names


def parse_values(text: str, *, axis: str, unit: str) -> np.ndarray:
    """One axis's values from ``start:stop:count`` or a single number.

    Raises:
        ParameterError: Not of that form, ``count`` < 1, or ``deg`` on a
            prismatic axis.
    """
    spec = text.strip()
    whole_deg = spec.endswith("deg") and ":" in spec
    if whole_deg:
        spec = spec[: -len("deg")]
    parts = spec.split(":")
    expected = "start:stop:count or one number, with 'deg' for degrees (for example 0:30:7deg)"
    if len(parts) not in (1, 3):
        raise ParameterError(axis, text, expected)
    numbers = []
    for part in parts[:2] if len(parts) == 3 else parts:
        match = _NUMBER.match(part)
        if not match:
            raise ParameterError(axis, text, expected)
        value = float(match.group(1))
        if match.group(2) or whole_deg:
            if unit != "rad":
                raise ParameterError(axis, text, f"a length in m ({axis} is prismatic; no 'deg')")
            value = math.radians(value)
        numbers.append(value)
    if len(parts) == 1:
        return np.array(numbers)
    try:
        count = int(parts[2])
    except ValueError:
        raise ParameterError(axis, text, "a whole number of values after the second ':'") from None
    if count < 1:
        raise ParameterError(axis, text, "a count >= 1 after the second ':'")
    return np.linspace(numbers[0], numbers[1], count)


def parse_grid(robot: Robot, specs: Iterable[str]) -> PoseGrid:
    """A grid from ``AXIS=VALUES`` strings, one per passive axis.

    Args:
        robot: The robot.
        specs: For example ``["z=0.2:1.2:101", "theta2=10deg", "theta3=0"]``.

    Raises:
        UnknownNameError: An unknown axis; lists the valid names.
        ParameterError: A malformed item, an axis given twice, or an axis
            missing (the error lists the valid names).
    """
    given: dict[str, str] = {}
    for item in specs:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise ParameterError("grid", item, "AXIS=VALUES, for example z=0.2:1.2:101")
        given[name.strip()] = value
    return pose_grid(robot, given)


def pose_grid(
    robot: Robot,
    axes: Mapping[str, str | float | Sequence[float] | np.ndarray],
    *,
    defaults: Mapping[str, float] | None = None,
) -> PoseGrid:
    """A grid from axis names (or aliases) to values.

    Args:
        robot: The robot.
        axes: Axis name to a string (as in :func:`parse_grid`), a number
            or a sequence of numbers [m, rad].
        defaults: Values for the axes not in ``axes``, by joint name; without
            it every axis must be given.

    Raises:
        UnknownNameError: An unknown axis; lists the valid names.
        ParameterError: An axis given twice (under two names), an empty or
            non-finite value, or an axis missing.
    """
    aliases = axis_aliases(robot)
    units = dict(zip(robot.passive.joints, robot.passive.units))
    chosen: dict[str, np.ndarray] = {}
    for name, raw in axes.items():
        if name not in aliases:
            raise UnknownNameError("grid axis", name, tuple(aliases))
        joint = aliases[name]
        if joint in chosen:
            raise ParameterError(name, raw, f"each axis once ({joint} is given twice)")
        if isinstance(raw, str):
            values = parse_values(raw, axis=name, unit=units[joint])
        else:
            values = np.atleast_1d(np.asarray(raw, dtype=float)).reshape(-1)
        if values.size == 0 or not np.isfinite(values).all():
            raise ParameterError(name, raw, "one or more finite values")
        chosen[joint] = values
    missing = [j for j in robot.passive.joints if j not in chosen]
    if missing and defaults is not None:
        for joint in list(missing):
            if joint in defaults:
                chosen[joint] = np.array([float(defaults[joint])])
                missing.remove(joint)
    if missing:
        raise ParameterError(
            "grid", ", ".join(missing),
            "a value for every passive axis; missing: " + ", ".join(missing)
            + "; valid names: " + ", ".join(aliases),
        )
    return PoseGrid(
        axes=robot.passive.joints,
        values=tuple(chosen[j] for j in robot.passive.joints),
        units=robot.passive.units,
    )
