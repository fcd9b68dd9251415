"""Design parameters of the nUPS-passive family, checked as data before xacro sees them."""

from __future__ import annotations

import dataclasses
import math
import numbers
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass

from upspu_pin.errors import ParameterError, UnknownNameError

#: The central passive leg's joint codes: the passive joints in chain order.
#: ``p*`` joints are prismatic along the base axis, ``r*`` revolute about the
#: moving axis; the platform's rotation is the product of the rotations in order.
PASSIVE_CODES: dict[str, tuple[str, ...]] = {
    "PU": ("pz", "rx", "ry"),
    "PS": ("pz", "rx", "ry", "rz"),
    "PPPU": ("px", "py", "pz", "rx", "ry"),
    "PPPS": ("px", "py", "pz", "rx", "ry", "rz"),
}

_CODE_RE = re.compile(r"^[A-Za-z]+$", re.ASCII)
#: A plain decimal number: ASCII digits, an optional sign, point and exponent.
#: No ``_`` separators, no other scripts' digits, no ``inf``/``nan``, no expressions.
DECIMAL = re.compile(r"^[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?$", re.ASCII)
_WHOLE = re.compile(r"^[+-]?[0-9]+$", re.ASCII)

#: The default largest number of legs the generator accepts. The family xacro
#: unrolls one macro per leg: m = 200 takes about a minute and m = 1000
#: exhausts xacro's recursion. Raise it on purpose with ``UPSPU_MAX_LEGS``.
MAX_LEGS = 24
#: The environment variable that raises :data:`MAX_LEGS` (at most :data:`HARD_MAX_LEGS`).
MAX_LEGS_ENV = "UPSPU_MAX_LEGS"
#: Past this xacro's recursion fails, whatever the user asks.
HARD_MAX_LEGS = 200

#: Ranges of the parameters (inclusive), wide enough for any real machine and
#: narrow enough that no derived quantity (masses, inertias, positions)
#: overflows or loses all precision. Lengths [m], angles [deg], density
#: [kg/m^3], effort [N].
RANGES: dict[str, tuple[float, float]] = {
    **dict.fromkeys(("rb", "rp", "leg_min", "leg_max", "leg_radius", "housing_length",
                     "rod_length", "lateral_limit"), (1e-6, 100.0)),
    "z_min": (-100.0, 100.0),
    "z_max": (-100.0, 100.0),
    "base_angle": (-360.0, 360.0),
    "platform_angle": (-360.0, 360.0),
    "base_stagger": (-180.0, 180.0),
    "platform_stagger": (-180.0, 180.0),
    "u_limit": (1e-6, 90.0),
    "tilt_limit": (1e-6, 90.0),
    "density": (1e-3, 1e5),
    "actuator_effort": (1e-6, 1e9),
}


@dataclass(frozen=True)
class DesignParameters:
    """The generator's parameters. Lengths in [m], angles in [deg], density in [kg/m^3].

    Attributes:
        m: Number of actuated UPS legs (m >= 3 and m >= the passive leg's DOF).
        passive: The passive leg's joint code, one of :data:`PASSIVE_CODES`.
        rb: Radius of the circle of base attachment points [m].
        rp: Radius of the circle of platform attachment points [m].
        base_angle: Angle of the first base attachment point B_1 [deg].
        platform_angle: Angle of the first platform attachment point [deg].
            Points are spaced 360/m degrees apart, starting from these angles.
        base_stagger: Extra angle of the even-numbered legs' base points [deg]
            (0: evenly spaced). With m = 6 and evenly spaced points on both
            circles every pose is singular (the six leg lines are images of one
            line under rotations about z); a stagger pairs the points.
        platform_stagger: The same for the platform points [deg].
        leg_min: Shortest leg length (actuator retracted) [m].
        leg_max: Longest leg length (actuator extended) [m].
        u_limit: Limit of each leg U joint's angles, +/- [deg].
        tilt_limit: Limit of the passive revolute joints, +/- [deg].
        z_min: Lower limit of the passive z joint [m].
        z_max: Upper limit of the passive z joint [m].
        lateral_limit: Limit of the passive x and y joints, +/- [m].
        leg_radius: Outer radius of a leg's housing (visual and inertia) [m].
        housing_length: Length of a leg's housing, from the U [m].
        rod_length: Length of a leg's rod, back from the S [m].
        density: Material density for the inertias [kg/m^3].
        actuator_effort: Effort limit of the actuated joints [N].
    """

    m: int = 3
    passive: str = "PU"
    rb: float = 0.16
    rp: float = 0.07
    base_angle: float = 30.0
    platform_angle: float = 90.0
    base_stagger: float = 0.0
    platform_stagger: float = 0.0
    leg_min: float = 0.15
    leg_max: float = 1.45
    u_limit: float = 80.0
    tilt_limit: float = 60.0
    z_min: float = 0.1
    z_max: float = 1.5
    lateral_limit: float = 0.3
    leg_radius: float = 0.016
    housing_length: float = 0.42
    rod_length: float = 0.42
    density: float = 2700.0
    actuator_effort: float = 2000.0

    def __post_init__(self) -> None:
        _check(self)

    @property
    def n(self) -> int:
        """Degrees of freedom of the platform, set by the passive leg."""
        return len(PASSIVE_CODES[self.passive])

    def replace(self, **changes: object) -> DesignParameters:
        """Return a copy with ``changes`` parsed and applied."""
        return parse_parameters(changes, base=self)

    def xacro_args(self) -> dict[str, str]:
        """The xacro arguments, each a canonical number or code string."""
        out: dict[str, str] = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = value if isinstance(value, str) else repr(value)
        return out


def parameter_names() -> tuple[str, ...]:
    """The names of the generator's parameters."""
    return tuple(f.name for f in dataclasses.fields(DesignParameters))


def max_legs() -> int:
    """The largest m accepted: :data:`MAX_LEGS`, or ``UPSPU_MAX_LEGS`` (at most :data:`HARD_MAX_LEGS`).

    Raises:
        ParameterError: ``UPSPU_MAX_LEGS`` is not a whole number in [3, HARD_MAX_LEGS].
    """
    text = os.environ.get(MAX_LEGS_ENV, "").strip()
    if not text:
        return MAX_LEGS
    if not _WHOLE.match(text) or not 3 <= int(text) <= HARD_MAX_LEGS:
        raise ParameterError(MAX_LEGS_ENV, text, f"a whole number in [3, {HARD_MAX_LEGS}]")
    return int(text)


def parse_parameters(
    raw: Mapping[str, object], *, base: DesignParameters | None = None
) -> DesignParameters:
    """Parse user-given parameters (numbers or strings) into :class:`DesignParameters`.

    Strings are parsed as plain decimal numbers (:data:`DECIMAL`; or, for
    ``passive``, as a known code) without evaluating anything: ``0_2``,
    Arabic or full-width digits, ``inf``, ``nan`` and expressions such as
    ``pi+e`` or ``rb`` are refused.

    Args:
        raw: Parameter names to values.
        base: Parameters to start from; the defaults if omitted.

    Raises:
        UnknownNameError: A name is not a parameter.
        ParameterError: A value is not a valid number or code.
    """
    base = base or DesignParameters()
    names = parameter_names()
    values: dict[str, object] = {}
    for name, value in raw.items():
        if name not in names:
            raise UnknownNameError("parameter", name, names)
        if name == "m":
            values[name] = _parse_int(name, value)
        elif name == "passive":
            values[name] = _parse_code(value)
        else:
            values[name] = _parse_float(name, value)
    return dataclasses.replace(base, **values)  # type: ignore[arg-type]


def _is_bool(value: object) -> bool:
    return isinstance(value, bool) or type(value).__name__ == "bool_"  # numpy's too


def _parse_int(name: str, value: object) -> int:
    if _is_bool(value):
        raise ParameterError(name, value, "a whole number")
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real) and float(value).is_integer():
        return int(float(value))
    if isinstance(value, str) and _WHOLE.match(value.strip()):
        return int(value)
    raise ParameterError(name, value, "a whole number (ASCII digits)")


def _parse_float(name: str, value: object) -> float:
    expected = "a plain decimal number such as 0.2 or 1e-3 (ASCII digits)"
    if _is_bool(value):
        raise ParameterError(name, value, expected)
    if isinstance(value, numbers.Real) or (isinstance(value, str) and DECIMAL.match(value.strip())):
        number = float(value)
    else:
        raise ParameterError(name, value, expected)
    if not math.isfinite(number):
        raise ParameterError(name, value, "a finite number")
    return number


def _parse_code(value: object) -> str:
    if not isinstance(value, str) or not _CODE_RE.match(value):
        raise UnknownNameError("passive code", str(value), tuple(PASSIVE_CODES))
    code = value.upper()
    if code not in PASSIVE_CODES:
        raise UnknownNameError("passive code", value, tuple(PASSIVE_CODES))
    return code


def _check(p: DesignParameters) -> None:
    """Check the relations between parameters; raise ParameterError on the first bad one."""
    if not isinstance(p.m, int) or isinstance(p.m, bool):
        raise ParameterError("m", p.m, "a whole number >= 3")
    if p.passive not in PASSIVE_CODES:
        raise UnknownNameError("passive code", str(p.passive), tuple(PASSIVE_CODES))
    for f in dataclasses.fields(p):
        value = getattr(p, f.name)
        if f.name not in ("m", "passive") and (
            not isinstance(value, (int, float)) or not math.isfinite(value)
        ):
            raise ParameterError(f.name, value, "a finite number")
    if p.m < 3:
        raise ParameterError("m", p.m, "a whole number >= 3")
    if p.m > max_legs():
        raise ParameterError(
            "m", p.m, f"at most {max_legs()} legs (the generator's time grows with m: "
            f"raise the limit on purpose with {MAX_LEGS_ENV}=N, N <= {HARD_MAX_LEGS})",
        )
    n = len(PASSIVE_CODES[p.passive])
    if p.m < n:
        raise ParameterError(
            "m", p.m, f"at least {n} legs, the DOF of passive leg {p.passive}"
        )
    positive = ("rb", "rp", "leg_min", "leg_radius", "housing_length", "rod_length",
                "density", "actuator_effort", "lateral_limit")
    for name in positive:
        if getattr(p, name) <= 0:
            raise ParameterError(name, getattr(p, name), "a number > 0")
    if p.leg_max <= p.leg_min:
        raise ParameterError("leg_max", p.leg_max, f"a length > leg_min = {p.leg_min}")
    if not 0 < p.u_limit < 90:
        raise ParameterError("u_limit", p.u_limit, "an angle in (0, 90) degrees")
    if not 0 < p.tilt_limit < 90:
        raise ParameterError("tilt_limit", p.tilt_limit, "an angle in (0, 90) degrees")
    if p.z_max <= p.z_min:
        raise ParameterError("z_max", p.z_max, f"a height > z_min = {p.z_min}")
    for name, (lo, hi) in RANGES.items():
        value = getattr(p, name)
        if not lo <= value <= hi:
            raise ParameterError(name, value, f"a number in [{lo:g}, {hi:g}]")
