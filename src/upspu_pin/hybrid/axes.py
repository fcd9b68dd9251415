"""The pose grammar of a hybrid machine: ``NAME=VALUES`` over passive and arm coordinates.

The one grammar of :mod:`upspu_pin.description.axes` (``START:STOP:COUNT``
or one value, SI units, ``deg`` on angles), extended to the machine's
coordinates: a name is a passive joint or alias, or an arm joint
(:func:`~upspu_pin.hybrid.kinematics.resolve_coordinate`), and its values
are in that coordinate's unit (``hybrid.units``). ``map --mount`` and
``sweep --mount`` read their axes, grids and fixed values with it.

Every function here is safe to call from several threads (no shared state).
"""

from __future__ import annotations

from collections.abc import Iterable

from upspu_pin.description.axes import AxisValues, parse_named, parse_named_items
from upspu_pin.hybrid.kinematics import resolve_coordinate
from upspu_pin.hybrid.mount import HybridRobot


def coordinate_unit(hybrid: HybridRobot, coordinate: str) -> str:
    """``"m"`` or ``"rad"``: the SI unit of one of ``hybrid.coordinates``."""
    return hybrid.units[hybrid.coordinates.index(coordinate)]


def parse_coordinate(hybrid: HybridRobot, text: str, *, option: str, min_count: int = 1,
                     allow_single: bool = True, allow_range: bool = True) -> tuple[str, AxisValues]:
    """``"NAME=VALUES"`` to ``(coordinate, values)`` [m or rad].

    Args:
        hybrid: The machine.
        text: For example ``"J1=-90deg:90deg:61"``, ``"theta3=-30:30:41deg"`` or ``"J2=0.6"``.
        option: The option's name, for the error message.
        min_count: The smallest ``COUNT`` accepted.
        allow_single: Whether one value (not a range) is accepted.
        allow_range: Whether a range is accepted (False: exactly one value).

    Raises:
        ParameterError: No ``=`` or no name, or values not of the grammar (see
            :func:`~upspu_pin.description.axes.parse_values`), or a name that
            both a passive alias and an arm joint answer to.
        UnknownNameError: Neither a passive joint or alias nor an arm joint.
    """
    def resolve(name: str) -> tuple[str, str]:
        coordinate = resolve_coordinate(hybrid, name)
        return coordinate, coordinate_unit(hybrid, coordinate)

    return parse_named(text, resolve, option=option, min_count=min_count, allow_single=allow_single,
                       allow_range=allow_range, forms=("NAME=VALUE", "NAME=VALUES", "NAME=LO:HI:N"),
                       examples=("J2=0.6", "J1=-90deg:90deg:61"))


def parse_coordinates(hybrid: HybridRobot, items: Iterable[str], *, option: str,
                      allow_range: bool = True) -> dict[str, AxisValues]:
    """Several ``NAME=VALUES`` to ``{coordinate: values}`` in the given order.

    Raises:
        ParameterError: A malformed item (see :func:`parse_coordinate`), or one
            coordinate given twice (under any names).
        UnknownNameError: An unknown name.
    """
    return parse_named_items(
        items, lambda item: parse_coordinate(hybrid, item, option=option, allow_range=allow_range),
        option=option, what="coordinate")
