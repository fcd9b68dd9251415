"""A design optimisation problem, as data: parameters with bounds, objectives, constraints, workspace.

Every field is checked when the problem is built (:meth:`DesignProblem.__post_init__`),
so that a bad problem fails with one clear error before any design is evaluated.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from upspu_pin.description.parameters import DesignParameters
from upspu_pin.description.registry import VARIANTS
from upspu_pin.design.indices import COMPLIANCE_MODELS
from upspu_pin.errors import ConfigurationError, ParameterError, UnknownNameError
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K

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
#: Constraints: name -> (``"min"`` (value >= bound) or ``"max"`` (value <= bound), what it is).
CONSTRAINTS: dict[str, tuple[str, str]] = {
    "valid_fraction": ("min", "share of the task poses that are reachable and regular"),
    "leg_clearance": ("min", "smallest leg-leg clearance over the valid poses [m]"),
    "column_clearance": ("min", "smallest leg-column clearance over the valid poses [m]"),
    "installation_radius": ("max", "installation-space radius over the valid poses [m]"),
}
#: Generator parameters that are not continuous (categorical choices are not optimised here).
_CATEGORICAL = ("m", "passive")


@dataclass(frozen=True)
class Parameter:
    """A continuous generator parameter and its bounds.

    Attributes:
        name: A :class:`~upspu_pin.DesignParameters` field (``rb``, ``rp``, ``base_angle``, ...).
        lower: Lower bound, in the field's unit [m or deg].
        upper: Upper bound.
    """

    name: str
    lower: float
    upper: float


@dataclass(frozen=True)
class Objective:
    """One objective.

    Attributes:
        name: One of :data:`OBJECTIVES`.
        model: The compliance model of the compliance objectives (``tsm``, ``kcm``, ``dsm``).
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


@dataclass(frozen=True)
class Constraint:
    """One constraint.

    Attributes:
        name: One of :data:`CONSTRAINTS`.
        bound: Its bound (a lower bound for ``"min"`` constraints, an upper one for ``"max"``).
    """

    name: str
    bound: float


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """A problem: which parameters vary, what is optimised, under which constraints, where.

    Attributes:
        variant: The registered variant whose other parameters are kept (fixes m and the passive code).
        parameters: The parameters that vary, with their bounds.
        objectives: One or more objectives.
        workspace: (N, n) task poses in the variant's passive coordinates [m, rad].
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
    workspace: np.ndarray
    constraints: tuple[Constraint, ...] = ()
    k: float = DEFAULT_K
    c: float = DEFAULT_C
    _base: DesignParameters = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.variant not in VARIANTS:
            raise UnknownNameError("variant", str(self.variant), tuple(VARIANTS))
        base = VARIANTS[self.variant].params
        object.__setattr__(self, "_base", base)
        names = [f.name for f in dataclasses.fields(DesignParameters) if f.name not in _CATEGORICAL]
        if not self.parameters:
            raise ParameterError("parameters", (), "at least one parameter with bounds")
        seen = set()
        for p in self.parameters:
            if p.name not in names:
                raise UnknownNameError("design parameter", str(p.name), names)
            if p.name in seen:
                raise ParameterError("parameters", p.name, "each parameter once")
            seen.add(p.name)
            if not (_real(p.lower) and _real(p.upper) and p.lower < p.upper):
                raise ParameterError(p.name, (p.lower, p.upper), "finite bounds with lower < upper")
            base.replace(**{p.name: float(p.lower)})  # the parameter's own checks, at both ends
            base.replace(**{p.name: float(p.upper)})
        if not self.objectives:
            raise ParameterError("objectives", (), "at least one objective")
        for o in self.objectives:
            if o.name not in OBJECTIVES:
                raise UnknownNameError("objective", str(o.name), tuple(OBJECTIVES))
            if o.model not in COMPLIANCE_MODELS:
                raise UnknownNameError("compliance model", str(o.model), COMPLIANCE_MODELS)
            if not (_real(o.percentile) and 0 <= o.percentile <= 100):
                raise ParameterError("percentile", o.percentile, "a level in [0, 100] [%]")
        for c in self.constraints:
            if c.name not in CONSTRAINTS:
                raise UnknownNameError("constraint", str(c.name), tuple(CONSTRAINTS))
            if not _real(c.bound):
                raise ParameterError(c.name, c.bound, "a finite bound")
        for name in ("k", "c"):
            value = getattr(self, name)
            if not (_real(value) and value > 0):
                raise ParameterError(name, value, "a positive number (one value for every leg)")
        try:
            workspace = np.array(self.workspace, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(self.workspace, f"(N, {base.n}) task poses") from None
        if workspace.ndim != 2 or workspace.shape[1] != base.n or not len(workspace) \
                or not np.isfinite(workspace).all():
            raise ConfigurationError(self.workspace, f"(N, {base.n}) finite task poses")
        workspace.flags.writeable = False
        object.__setattr__(self, "workspace", workspace)

    @property
    def lower(self) -> np.ndarray:
        """(d,) lower bounds, in ``parameters`` order."""
        return np.array([p.lower for p in self.parameters], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """(d,) upper bounds."""
        return np.array([p.upper for p in self.parameters], dtype=float)

    def design(self, x: np.ndarray) -> dict[str, float]:
        """The generator parameters of the design ``x`` (values in ``parameters`` order)."""
        return {p.name: float(v) for p, v in zip(self.parameters, x)}


def _real(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and bool(np.isfinite(value))
