r"""The one grammar of passive coordinates: axis names, values, ranges and poses.

Every subcommand that takes a pose or an axis (``stiffness``, ``statics``,
``view``, ``sweep``, ``map``, ``design``) and the Python helpers that read
strings (:func:`upspu_pin.batch.parse_grid`, ``design_sweep``'s ``q_grid``,
:func:`upspu_pin.viewer.parse_sweep`) parse them here.

**Names.** A passive coordinate is named by its joint (``passive_pz``) or, for
joints named ``<prefix>_<code>`` with ``code`` one of ``px py pz rx ry rz``:

========================  ==========================================================
name                      means
========================  ==========================================================
``pz``, ``rx`` ...        the joint with that code
``x``, ``y``, ``z``       the prismatic ``px``, ``py``, ``pz``
``theta_x`` ...           the revolute ``rx``, ``ry``, ``rz`` (also ``thetax`` ...)
``theta2``, ``theta3``    the paper's names of the U angles: ``rx``, ``ry``
========================  ==========================================================

Names are case-insensitive. An alias that two joints would answer to is
refused (the joint names always work). ``theta_x`` here is the *joint* angle
about x; the Cartesian ``theta_x`` of a KCM axis is another thing, named only
in ``--quantity kcm_C_diag:theta_x``.

**Values.** A number in the joint's SI unit (m or rad), ASCII digits only
(``1``, ``-0.5``, ``.25``, ``1e-3``; no ``_``, no other scripts, no ``inf``
or ``nan``), optionally followed by a unit: ``deg`` (or ``°``) or ``rad`` on
a revolute axis, ``m`` on a prismatic one. Blanks between number and unit
are allowed (``-5 deg``).

**Ranges.** ``START:STOP:COUNT``: ``COUNT`` evenly spaced values, both ends
included. A unit is written either on both bounds (``-10deg:10deg:21``) or
once after the whole range (``-10:10:21deg``, which applies to both bounds).
A range whose parts carry different units is refused: ``0deg:30:7`` (is 30
in degrees or radians?) and ``0deg:0.5rad:3`` are errors.

**Axes left unset.** Wherever axes are given by name (``--grid``,
``--fixed``, ``--sweep``, ``--q NAME=VALUE``), an axis not given takes its
value from the *home pose*: the ``home`` of the registered variant whose
passive joints have the same codes (every registered home has x = y = 0,
z = 0.66 m, rx = 10°, ry = rz = 0). A robot whose passive joints match no
registered variant must give every axis. Commands that fill axes say so.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.registry import VARIANTS
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, ParameterError, UnknownNameError

#: The joint codes that have short aliases.
CODES = ("px", "py", "pz", "rx", "ry", "rz")
#: The paper's names of the U angles of the central leg.
PAPER_NAMES = {"rx": "theta2", "ry": "theta3"}
#: The units a value may carry, by the axis's SI unit.
UNITS = {"rad": ("deg", "°", "rad"), "m": ("m",)}

_NUMBER = r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?"
_VALUE = re.compile(rf"^\s*({_NUMBER})\s*(deg|°|rad|m)?\s*$", re.ASCII)
_COUNT = re.compile(r"^\s*([0-9]+)\s*(deg|°|rad|m)?\s*$", re.ASCII)
#: A command-line word that is a value, not an option, although it starts with ``-``:
#: ``-15deg``, ``-1e-3``, ``-0.5m``, ``-inf`` (refused later, with a clear message).
NEGATIVE_VALUE = re.compile(r"^-(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\s*(deg|°|rad|m)?$"
                            r"|^-(inf|infinity|nan)$", re.I | re.ASCII)


def code_aliases(code: str) -> tuple[str, ...]:
    """The short names of a joint code (``"rx"`` -> ``("rx", "theta_x", "thetax", "theta2")``)."""
    if code not in CODES:
        return ()
    names = [code]
    if code[0] == "p":
        names.append(code[1])
    else:
        names += [f"theta_{code[1]}", f"theta{code[1]}"]
    if code in PAPER_NAMES:
        names.append(PAPER_NAMES[code])
    return tuple(names)


def joint_code(joint: str) -> str | None:
    """The code of a joint named ``<prefix>_<code>`` (``"passive_rx"`` -> ``"rx"``), else None."""
    prefix, sep, code = joint.rpartition("_")
    return code.lower() if sep and prefix and code.lower() in CODES else None


def axis_names(robot: Robot) -> dict[str, str]:
    """Every accepted spelling (lower case) to its joint: joint names, then unambiguous aliases."""
    names = {joint.lower(): joint for joint in robot.passive_joints}
    candidates: dict[str, list[str]] = {}
    for joint in robot.passive_joints:
        code = joint_code(joint)
        for alias in code_aliases(code) if code else ():
            candidates.setdefault(alias, []).append(joint)
    for alias, joints in candidates.items():
        if len(joints) == 1 and alias not in names:
            names[alias] = joints[0]
    return names


def resolve_axis(robot: Robot, name: str) -> str:
    """The passive joint that ``name`` means (see the module's table).

    Raises:
        UnknownNameError: No joint answers to ``name``; the error lists the names.
        ParameterError: An alias that more than one joint answers to.
    """
    key = name.strip().lower()
    names = axis_names(robot)
    if key in names:
        return names[key]
    hits = [j for j in robot.passive_joints if key in code_aliases(joint_code(j) or "")]
    if len(hits) > 1:
        raise ParameterError("axis", name, "one of " + ", ".join(hits) + f" ({name} is ambiguous)")
    raise UnknownNameError("passive coordinate", name, tuple(names))


def axis_unit(robot: Robot, joint: str) -> str:
    """``"m"`` or ``"rad"``: the SI unit of a passive joint."""
    return robot.passive.units[robot.passive_joints.index(joint)]


def parse_number(text: str, *, unit: str, axis: str = "value") -> float:
    """One value in ``unit`` (``"m"`` or ``"rad"``) from ``0.5``, ``-15deg``, ``0.2 rad``...

    Raises:
        ParameterError: Not a number of the grammar, not finite, or a unit
            that does not fit the axis (``deg`` on a length).
    """
    value, suffix = _number(text, unit=unit, axis=axis)
    return _convert(value, suffix, text=text, unit=unit, axis=axis)


@dataclass(frozen=True)
class AxisValues:
    """The values of one axis: one value, or ``count`` evenly spaced ones from ``start`` to ``stop``.

    Attributes:
        start: The first value [m or rad].
        stop: The last value [m or rad] (``start`` for one value).
        count: The number of values.
        unit: ``"m"`` or ``"rad"``.
        is_range: Written as ``START:STOP:COUNT``.
    """

    start: float
    stop: float
    count: int
    unit: str
    is_range: bool

    @property
    def values(self) -> np.ndarray:
        """(count,) the values [m or rad], both ends included."""
        if not self.is_range:
            return np.array([self.start])
        return np.linspace(self.start, self.stop, self.count)


def parse_values(text: str, *, unit: str, axis: str = "axis", min_count: int = 1,
                 allow_single: bool = True) -> AxisValues:
    """One axis's values from ``START:STOP:COUNT`` or one value (see the module's rules).

    Args:
        text: For example ``"0.2:1.2:101"``, ``"-10:10:5deg"`` or ``"10deg"``.
        unit: The axis's SI unit, ``"m"`` or ``"rad"``.
        axis: The axis's name, for the error message.
        min_count: The smallest ``COUNT`` accepted.
        allow_single: Whether one value (not a range) is accepted.

    Raises:
        ParameterError: Not of the grammar, mixed units, a unit that does not
            fit, non-finite bounds, or ``COUNT`` < ``min_count``.
    """
    degrees = ", 'deg' for degrees (0:30:7deg or 0deg:30deg:7)" if unit == "rad" else ""
    expected = "START:STOP:COUNT" + (" or one value" if allow_single else "") + f" in {unit}{degrees}"
    parts = text.split(":")
    if len(parts) == 1:
        if not allow_single:
            raise ParameterError(axis, text, expected)
        value = parse_number(text, unit=unit, axis=axis)
        return AxisValues(value, value, 1, unit, is_range=False)
    if len(parts) != 3:
        raise ParameterError(axis, text, expected)
    try:
        (lo, u_lo), (hi, u_hi) = (_number(p, unit=unit, axis=axis) for p in parts[:2])
    except ParameterError as exc:
        raise ParameterError(axis, text, f"START and STOP: {exc.expected}") from None
    match = _COUNT.match(parts[2])
    if not match:
        raise ParameterError(axis, text, "a whole number COUNT (ASCII digits) after the second ':'")
    count, u_count = int(match.group(1)), _canonical(match.group(2))
    u_lo, u_hi = _canonical(u_lo), _canonical(u_hi)
    if u_count is not None:
        if {u_lo, u_hi} - {None, u_count}:
            raise ParameterError(axis, text, f"one unit for the whole range ({_mixed(u_lo, u_hi, u_count)})")
        u_lo = u_hi = u_count
    elif u_lo != u_hi:
        raise ParameterError(axis, text, "the same unit on START and STOP, or one unit after the "
                             f"whole range ({_mixed(u_lo, u_hi)}), for example 0deg:30deg:7 or 0:30:7deg")
    start = _convert(lo, u_lo, text=text, unit=unit, axis=axis)
    stop = _convert(hi, u_hi, text=text, unit=unit, axis=axis)
    if count < min_count:
        raise ParameterError(axis, text, f"COUNT >= {min_count} after the second ':'")
    return AxisValues(start, stop, count, unit, is_range=True)


def parse_named(
    text: str, resolve: Callable[[str], tuple[str, str]], *, option: str, min_count: int = 1,
    allow_single: bool = True, allow_range: bool = True,
    forms: tuple[str, str, str] = ("AXIS=VALUE", "AXIS=VALUES", "AXIS=VALUES"),
    examples: tuple[str, str] = ("z=0.66", "z=0.2:1.2:51"),
) -> tuple[str, AxisValues]:
    """``"NAME=VALUES"`` to ``(name, values)``: the one grammar of every named item.

    Args:
        text: For example ``"z=0.2:1.2:51"``.
        resolve: A name as written to ``(its canonical name, its SI unit)``
            (raises UnknownNameError for an unknown one).
        option: The option's name, for the error message.
        min_count: The smallest ``COUNT`` accepted.
        allow_single: Whether one value (not a range) is accepted.
        allow_range: Whether a range is accepted (False: exactly one value).
        forms: The form the message shows for one value, for values, and for a range only.
        examples: An example of one value and of a range.

    Raises:
        ParameterError: No ``=``, or bad values (see :func:`parse_values`).
        UnknownNameError: An unknown name (from ``resolve``).
    """
    name, sep, rest = text.partition("=")
    if not sep or not name.strip():
        form = forms[0] if not allow_range else forms[1] if allow_single else forms[2]
        example = examples[1] if allow_range else examples[0]
        raise ParameterError(option, text, f"{form}, for example {example}")
    canonical, unit = resolve(name)
    if not allow_range:
        value = parse_number(rest, unit=unit, axis=name.strip())
        return canonical, AxisValues(value, value, 1, unit, is_range=False)
    return canonical, parse_values(rest, unit=unit, axis=name.strip(), min_count=min_count,
                                   allow_single=allow_single)


def parse_named_items(
    items: Iterable[str], parse_one: Callable[[str], tuple[str, AxisValues]], *, option: str, what: str,
) -> dict[str, AxisValues]:
    """Several named items (each through ``parse_one``) to ``{name: values}``, in the given order.

    Raises:
        ParameterError: One name given twice (under any of its names): ``each {what} once``.
    """
    out: dict[str, AxisValues] = {}
    for item in items:
        name, values = parse_one(item)
        if name in out:
            raise ParameterError(option, item, f"each {what} once ({name} is given twice)")
        out[name] = values
    return out


def parse_assignment(robot: Robot, text: str, *, option: str, min_count: int = 1,
                     allow_single: bool = True, allow_range: bool = True) -> tuple[str, AxisValues]:
    """``"AXIS=VALUES"`` to ``(joint, values)`` (:func:`parse_named` over the robot's axes).

    Raises:
        ParameterError: No ``=``, or bad values (see :func:`parse_values`).
        UnknownNameError: An unknown axis.
    """
    def resolve(name: str) -> tuple[str, str]:
        joint = resolve_axis(robot, name)
        return joint, axis_unit(robot, joint)

    return parse_named(text, resolve, option=option, min_count=min_count, allow_single=allow_single,
                       allow_range=allow_range)


def parse_assignments(robot: Robot, items: Iterable[str], *, option: str,
                      allow_range: bool = True) -> dict[str, AxisValues]:
    """Several ``AXIS=VALUES`` to ``{joint: values}`` in the given order.

    Raises:
        ParameterError: A malformed item, or one axis given twice (under any names).
        UnknownNameError: An unknown axis.
    """
    return parse_named_items(
        items, lambda item: parse_assignment(robot, item, option=option, allow_range=allow_range),
        option=option, what="axis")


def home_pose(robot: Robot) -> dict[str, float] | None:
    """The home pose by joint name, or None if no registered variant has these passive joints.

    A registered variant's own home if ``robot.name`` is one; else the home
    of the first variant whose passive joint codes are those of ``robot``.
    """
    variant = VARIANTS.get(robot.name)
    if variant is not None and len(variant.home) == robot.n:
        return dict(zip(robot.passive_joints, variant.home))
    codes = tuple(joint_code(j) for j in robot.passive_joints)
    if None in codes:
        return None
    from upspu_pin.description.parameters import PASSIVE_CODES

    for variant in VARIANTS.values():
        if PASSIVE_CODES[variant.params.passive] == codes:
            return dict(zip(robot.passive_joints, variant.home))
    return None


def fill_unset(robot: Robot, given: Mapping[str, object], *, option: str) -> dict[str, float]:
    """The home values of the joints not in ``given`` (the rule of the module doc).

    Raises:
        ParameterError: Some joints are missing and the robot has no home pose.
    """
    missing = [j for j in robot.passive_joints if j not in given]
    if not missing:
        return {}
    home = home_pose(robot)
    if home is None:
        raise ParameterError(option, ", ".join(missing),
                             f"a value for every passive axis ({robot.name} has no home pose); "
                             f"missing: {', '.join(missing)}")
    return {j: home[j] for j in missing}


def parse_pose(robot: Robot, items: Sequence[str], *, option: str = "--q") -> np.ndarray:
    """A pose from ``n`` values in joint order, or from ``AXIS=VALUE`` items (others at home).

    Args:
        robot: The robot.
        items: Either ``robot.n`` values (``["0.66", "10deg", "-5deg"]``) or
            named values (``["z=0.66", "theta2=10deg"]``); not a mix.
        option: The option's name, for messages.

    Raises:
        ConfigurationError: Not ``robot.n`` values.
        ParameterError: A mix of both forms, or a bad value.
        UnknownNameError: An unknown axis.
    """
    named = ["=" in item for item in items]
    if any(named) and not all(named):
        raise ParameterError(option, " ".join(items), "either all values in joint order or all AXIS=VALUE")
    if items and all(named):
        named_values = parse_assignments(robot, items, option=option, allow_range=False)
        given = {joint: values.start for joint, values in named_values.items()}
        given |= fill_unset(robot, given, option=option)
        return np.array([given[j] for j in robot.passive_joints])
    if len(items) != robot.n:
        raise ConfigurationError(list(items), f"{robot.n} values ({', '.join(robot.passive_joints)}) "
                                 "or AXIS=VALUE items")
    return np.array([parse_number(text, unit=unit, axis=joint)
                     for text, unit, joint in zip(items, robot.passive.units, robot.passive_joints)])


def describe(joint: str, value: float, unit: str) -> str:
    """``"passive_rx = 0.174533 rad (10 deg)"``: a value as the user may read it back."""
    text = f"{joint} = {value:.6g} {unit}"
    return text + (f" ({math.degrees(value):.6g} deg)" if unit == "rad" and value else "")


def _number(text: str, *, unit: str, axis: str) -> tuple[float, str | None]:
    match = _VALUE.match(text)
    if not match and text.strip().lower().lstrip("+-") in ("inf", "infinity", "nan"):
        raise ParameterError(axis, text, f"all finite values [{unit}]")
    if not match:
        hint = ", or degrees like -15deg" if unit == "rad" else ""
        raise ParameterError(axis, text, f"a number [{unit}]{hint}")
    value = float(match.group(1))
    if not math.isfinite(value):
        raise ParameterError(axis, text, f"all finite values [{unit}]")
    return value, match.group(2)


def _canonical(suffix: str | None) -> str | None:
    return "deg" if suffix == "°" else suffix


def _convert(value: float, suffix: str | None, *, text: str, unit: str, axis: str) -> float:
    suffix = _canonical(suffix)
    if suffix is None or suffix == unit:
        return value
    if suffix == "deg" and unit == "rad":
        return math.radians(value)
    kind = "a length in m (a prismatic axis; no 'deg' or 'rad')" if unit == "m" else "an angle in rad or deg"
    raise ParameterError(axis, text, kind)


def _mixed(*units: str | None) -> str:
    return "got " + ", ".join(u or "no unit" for u in units)
