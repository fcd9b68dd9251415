"""A design optimisation problem, as data: parameters with bounds, objectives, constraints, workspace.

Every field is checked when the problem is built (:meth:`DesignProblem.__post_init__`),
so that a bad problem fails with one clear error before any design is evaluated.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from upspu_pin.description.parameters import PASSIVE_CODES, DesignParameters
from upspu_pin.description.registry import VARIANTS
from upspu_pin.design.indices import check_compliance_model, compliance_measures, compliance_unit
from upspu_pin.errors import ConfigurationError, ParameterError, UnknownNameError
from upspu_pin.kinematics.coordinates import real_vector
from upspu_pin.mechanics.actuators import ACTUATOR_RANGE, DEFAULT_C, DEFAULT_K
from upspu_pin.stiffness import registry

#: Objectives: name -> (``"min"`` or ``"max"``, what it is).
OBJECTIVES: dict[str, tuple[str, str]] = {
    "worst_compliance": ("min", "largest compliance over the valid poses"),
    "mean_compliance": ("min", "mean compliance over the valid poses"),
    "percentile_compliance": ("min", "percentile of the compliance over the valid poses"),
    "gci": ("max", "global condition index, mean of 1/cond(J) over the valid poses"),
    "valid_fraction": ("max", "share of the task poses that are reachable and regular"),
    "installation_radius": ("min", "radius of the vertical cylinder around legs and column [m]"),
    "lowest_frequency": ("max", "lowest natural frequency over the valid poses [Hz] (TSM)"),
}
#: Objectives that read a compliance model's ``measure`` (the others ignore it).
COMPLIANCE_OBJECTIVES = ("worst_compliance", "mean_compliance", "percentile_compliance")
#: Constraints: name -> (``"min"`` (value >= bound) or ``"max"`` (value <= bound), what it is).
CONSTRAINTS: dict[str, tuple[str, str]] = {
    "valid_fraction": ("min", "share of the task poses that are reachable and regular"),
    "leg_clearance": ("min", "smallest leg-leg clearance over the valid poses [m]"),
    "column_clearance": ("min", "smallest leg-column clearance over the valid poses [m]"),
    "installation_radius": ("max", "installation-space radius over the valid poses [m]"),
}
#: Units of the figures that have one fixed unit ("1": a ratio); compliance units
#: follow the model and measure (:attr:`Objective.unit`).
FIGURE_UNITS: dict[str, str] = {
    "gci": "1", "valid_fraction": "1", "installation_radius": "m", "lowest_frequency": "Hz",
    "leg_clearance": "m", "column_clearance": "m",
}
#: Units of the generator parameters (:class:`~upspu_pin.DesignParameters`' fields);
#: ``m`` (a count) and ``passive`` (a code) have none.
PARAMETER_UNITS: dict[str, str] = {
    **dict.fromkeys(("rb", "rp", "leg_min", "leg_max", "leg_radius", "housing_length", "rod_length",
                     "lateral_limit", "z_min", "z_max"), "m"),
    **dict.fromkeys(("base_angle", "platform_angle", "base_stagger", "platform_stagger", "u_limit",
                     "tilt_limit"), "deg"),
    "density": "kg/m³", "actuator_effort": "N", "m": "", "passive": "",
}
#: Generator parameters that can only be categorical (given by their ``choices``).
CATEGORICAL_ONLY = ("m", "passive")
#: Objectives that need the bodies' inertias (no fast build, see :mod:`upspu_pin.design.builder`).
INERTIAL_OBJECTIVES = ("lowest_frequency",)


@dataclass(frozen=True)
class Parameter:
    """A generator parameter: continuous with bounds, or categorical with its choices.

    Attributes:
        name: A :class:`~upspu_pin.DesignParameters` field (``rb``, ``rp``, ``base_angle``, ...,
            and ``m`` or ``passive``, which must be categorical).
        lower: Lower bound of a continuous parameter, in the field's unit [m or deg].
        upper: Upper bound.
        choices: The values of a categorical parameter (for example ``m``: ``(3, 4, 6)``,
            ``passive``: ``("PU", "PS")``); empty for a continuous one.

    A categorical parameter is searched as a continuous variable in
    [0, len(choices)) whose integer part is the index of the choice
    (:meth:`decode`); evaluations and results carry that index.
    """

    name: str
    lower: float | None = None
    upper: float | None = None
    choices: tuple[object, ...] = ()

    @property
    def categorical(self) -> bool:
        """Whether the parameter is categorical."""
        return bool(self.choices)

    @property
    def bounds(self) -> tuple[float, float]:
        """The search interval: (lower, upper), or (0, len(choices)) for a categorical parameter."""
        if self.categorical:
            return 0.0, float(len(self.choices))
        return float(self.lower), float(self.upper)  # type: ignore[arg-type]

    def index(self, value: float) -> int:
        """The choice index of a search value of a categorical parameter (its integer part, clipped)."""
        return min(max(math.floor(value), 0), len(self.choices) - 1)

    def decode(self, value: float) -> object:
        """The generator value of a search value: the value itself, or the chosen choice."""
        return self.choices[self.index(value)] if self.categorical else float(value)


@dataclass(frozen=True)
class Objective:
    """One objective.

    Attributes:
        name: One of :data:`OBJECTIVES`.
        model: The compliance model of the compliance objectives, a registered name
            (``tsm``, ``kcm``, ``dsm``, ``ksm``, ...; :mod:`upspu_pin.stiffness.registry`).
        measure: ``"trace"`` or an axis (see :func:`upspu_pin.design.indices_from_sweep`).
        percentile: The level of ``percentile_compliance`` [%].
    """

    name: str
    model: str = "tsm"
    measure: str = "trace"
    percentile: float = 95.0

    @property
    def sense(self) -> str:
        """``"min"`` or ``"max"``."""
        return OBJECTIVES[self.name][0]

    @property
    def unit(self) -> str:
        """The unit of its values (a compliance's follows ``model`` and ``measure``)."""
        if self.name in COMPLIANCE_OBJECTIVES:
            return compliance_unit(self.model, self.measure)
        return FIGURE_UNITS[self.name]

    @property
    def label(self) -> str:
        """Its name and unit, as column headers and axes show it: ``"installation_radius [m]"``."""
        return f"{self.name} [{self.unit}]"


@dataclass(frozen=True)
class Constraint:
    """One constraint.

    Attributes:
        name: One of :data:`CONSTRAINTS`.
        bound: Its bound (a lower bound for ``"min"`` constraints, an upper one for ``"max"``).
    """

    name: str
    bound: float

    @property
    def unit(self) -> str:
        """The unit of its values and bound."""
        return FIGURE_UNITS[self.name]

    @property
    def label(self) -> str:
        """Its name and unit: ``"leg_clearance [m]"``."""
        return f"{self.name} [{self.unit}]"


def parameter_label(name: str) -> str:
    """A generator parameter's name and unit: ``"rb [m]"``, ``"base_angle [deg]"``, ``"m"``."""
    unit = PARAMETER_UNITS.get(name, "")
    return f"{name} [{unit}]" if unit else name


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """A problem: which parameters vary, what is optimised, under which constraints, where.

    Attributes:
        variant: The registered variant whose other parameters are kept (fixes m and the passive code).
        parameters: The parameters that vary, with their bounds.
        objectives: One or more objectives.
        workspace: (N, n) task poses in the variant's passive coordinates [m, rad]; when
            ``passive`` is a categorical parameter whose codes differ in n, a mapping
            from each passive code to its (N, n) poses.
        constraints: Constraints (may be empty).
        k: Actuator stiffness [N/m].
        c: Actuator compliance [m/N] (KCM).

    Raises:
        UnknownNameError: An unknown variant, parameter, objective or constraint.
        ParameterError: Bounds that are not finite, not ordered, or outside the
            parameter's own range; a bad model, measure, percentile or bound.
        ConfigurationError: A workspace that is not (N, n) finite poses.
    """

    variant: str
    parameters: tuple[Parameter, ...]
    objectives: tuple[Objective, ...]
    workspace: np.ndarray | Mapping[str, np.ndarray]
    constraints: tuple[Constraint, ...] = ()
    k: float = DEFAULT_K
    c: float = DEFAULT_C
    _base: DesignParameters = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise UnknownNameError("variant", str(self.variant), tuple(VARIANTS))
        base = VARIANTS[self.variant].params
        object.__setattr__(self, "_base", base)
        names = [f.name for f in dataclasses.fields(DesignParameters)]
        if not self.parameters:
            raise ParameterError("parameters", (), "at least one parameter with bounds")
        seen = set()
        for p in self.parameters:
            if not isinstance(p, Parameter) or p.name not in names:
                raise UnknownNameError("design parameter", str(getattr(p, "name", p)), names)
            if p.name in seen:
                raise ParameterError("parameters", p.name, "each parameter once")
            seen.add(p.name)
            if p.categorical:
                _check_choices(p, base)
            elif p.name in CATEGORICAL_ONLY:
                raise ParameterError(p.name, (p.lower, p.upper), "choices (a categorical parameter), "
                                     "for example choices=(3, 4, 6)")
            else:
                if not (_real(p.lower) and _real(p.upper) and p.lower < p.upper):  # type: ignore[operator]
                    raise ParameterError(p.name, (p.lower, p.upper), "finite bounds with lower < upper")
                base.replace(**{p.name: float(p.lower)})  # type: ignore[arg-type]  # own checks, both ends
                base.replace(**{p.name: float(p.upper)})  # type: ignore[arg-type]
        categorical = [p for p in self.parameters if p.categorical]
        for combo in _product([p.choices for p in categorical]):
            base.replace(**{p.name: v for p, v in zip(categorical, combo)})  # m with passive, ...
        if not self.objectives:
            raise ParameterError("objectives", (), "at least one objective")
        codes = self._passive_codes()
        for o in self.objectives:
            if not isinstance(o, Objective) or not isinstance(o.name, str) or o.name not in OBJECTIVES:
                raise UnknownNameError("objective", str(getattr(o, "name", o)), tuple(OBJECTIVES))
            check_compliance_model(o.model)
            if not (_real(o.percentile) and 0 <= o.percentile <= 100):
                raise ParameterError("percentile", o.percentile, "a level in [0, 100] [%]")
            _check_measure(o, self.variant, base, codes)
        for c in self.constraints:
            if not isinstance(c, Constraint) or not isinstance(c.name, str) or c.name not in CONSTRAINTS:
                raise UnknownNameError("constraint", str(getattr(c, "name", c)), tuple(CONSTRAINTS))
            if not _real(c.bound):
                raise ParameterError(c.name, c.bound, "a finite bound")
        lo, hi = ACTUATOR_RANGE
        for name in ("k", "c"):
            value = getattr(self, name)
            if not (_real(value) and lo <= value <= hi):
                raise ParameterError(name, value, f"a number in [{lo:g}, {hi:g}] (one value for every leg)")
        if isinstance(self.workspace, Mapping):
            missing = [c for c in codes if c not in self.workspace]
            if missing:
                raise ConfigurationError(dict(self.workspace), "task poses for every passive code of the "
                                         f"problem ({', '.join(codes)}; missing {', '.join(missing)})")
            spaces = {c: _poses(self.workspace[c], len(PASSIVE_CODES[c])) for c in codes}
            object.__setattr__(self, "workspace", spaces)
        else:
            widths = {len(PASSIVE_CODES[c]) for c in codes}
            if len(widths) > 1:
                raise ConfigurationError(self.workspace, "a mapping passive code -> (N, n) task poses "
                                         f"(the passive codes {', '.join(codes)} differ in n)")
            object.__setattr__(self, "workspace", _poses(self.workspace, widths.pop()))

    def _passive_codes(self) -> tuple[str, ...]:
        for p in self.parameters:
            if p.name == "passive":
                return tuple(str(c) for c in p.choices)
        return (self._base.passive,)

    def workspace_of(self, design: Mapping[str, object]) -> np.ndarray:
        """The (N, n) task poses of a design (its passive code's, when that is a parameter)."""
        if isinstance(self.workspace, Mapping):
            out: np.ndarray = self.workspace[str(design.get("passive", self._base.passive))]
            return out
        return self.workspace

    @property
    def workspaces(self) -> dict[str, np.ndarray]:
        """The task poses of each passive code of the problem."""
        if isinstance(self.workspace, Mapping):
            return dict(self.workspace)
        return {code: self.workspace for code in self._passive_codes()}

    @property
    def fast_build(self) -> bool:
        """Whether designs are built by moving a template's attachment points.

        True when every continuous parameter is an attachment parameter and no
        objective needs the inertias (:mod:`upspu_pin.design.builder`).
        """
        from upspu_pin.design.builder import fast_route

        continuous = tuple(p.name for p in self.parameters if not p.categorical)
        return fast_route(continuous, needs_inertia=any(o.name in INERTIAL_OBJECTIVES
                                                        for o in self.objectives))

    @property
    def base(self) -> DesignParameters:
        """The variant's generator parameters (those not varied)."""
        return self._base

    @property
    def lower(self) -> np.ndarray:
        """(d,) lower bounds of the search space, in ``parameters`` order (0 for categorical ones)."""
        return np.array([p.bounds[0] for p in self.parameters], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """(d,) upper bounds (the number of choices for categorical ones)."""
        return np.array([p.bounds[1] for p in self.parameters], dtype=float)

    def canonical(self, x: np.ndarray) -> np.ndarray:
        """``x`` with each categorical value replaced by its choice index."""
        return np.array([float(p.index(v)) if p.categorical else float(v)
                         for p, v in zip(self.parameters, x)])

    def design(self, x: np.ndarray) -> dict[str, object]:
        """The generator parameters of the design ``x`` (search values in ``parameters`` order)."""
        return {p.name: p.decode(float(v)) for p, v in zip(self.parameters, x)}


def _check_choices(p: Parameter, base: DesignParameters) -> None:
    if p.lower is not None or p.upper is not None:
        raise ParameterError(p.name, (p.lower, p.upper), "either bounds or choices, not both")
    if not isinstance(p.choices, tuple) or len(set(map(repr, p.choices))) != len(p.choices):
        raise ParameterError(p.name, p.choices, "a tuple of distinct choices")
    for value in p.choices:
        base.replace(**{p.name: value})  # each choice's own checks


def _product(lists: list[tuple[object, ...]]) -> list[tuple[object, ...]]:
    out: list[tuple[object, ...]] = [()]
    for values in lists:
        out = [(*combo, v) for combo in out for v in values]
    return out


def _check_measure(o: Objective, variant: str, base: DesignParameters, codes: tuple[str, ...]) -> None:
    """Refuse an objective's ``measure`` that its model does not have, for any passive code."""
    if o.name not in COMPLIANCE_OBJECTIVES:
        return
    if not isinstance(o.measure, str):
        raise UnknownNameError(f"{o.model} compliance measure", str(o.measure), ("trace", "an axis"))
    cartesian = registry.get(o.model).space == "cartesian"
    if o.measure == "trace" or (cartesian and o.measure in compliance_measures(o.model, ())):
        return
    from upspu_pin.description.load import load

    for code in codes:  # the passive joints: the sweep's axes of a model in passive coordinates
        joints = () if cartesian else load(
            variant, passive=code, m=max(base.m, len(PASSIVE_CODES[code]))).passive_joints
        choices = compliance_measures(o.model, joints)
        if o.measure not in choices:
            raise UnknownNameError(f"{o.model} compliance measure", o.measure, choices)


def _poses(value: object, n: int) -> np.ndarray:
    expected = f"(N, {n}) finite task poses: N >= 1 rows of {n} real numbers [m, rad] (no booleans, " \
        "complex numbers or strings)"
    if isinstance(value, np.ndarray):
        if isinstance(value, np.ma.MaskedArray) or value.dtype.kind not in "iuf" or value.ndim != 2 \
                or value.shape[1] != n:
            raise ConfigurationError(value, expected)
        workspace = np.array(value, dtype=float)
    elif isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise ConfigurationError(value, expected)
    else:  # rows checked one by one: numpy would turn True into 1.0
        workspace = np.array([real_vector(row, n, expected) for row in value], dtype=float).reshape(-1, n)
    if not len(workspace) or not np.isfinite(workspace).all():
        raise ConfigurationError(value, expected)
    workspace.flags.writeable = False
    return workspace


def _real(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and bool(np.isfinite(value))
