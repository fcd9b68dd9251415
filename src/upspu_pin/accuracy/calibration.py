r"""Elastostatic calibration: identify the stiffness from measured displacements under known loads.

:func:`calibrate` fits the parameters :math:`\theta` (per-leg k, the passive
leg's springs, a hybrid arm's joint stiffness; see
:mod:`upspu_pin.accuracy.identification`) by weighted nonlinear least squares
(:func:`scipy.optimize.least_squares`, trust-region reflective, within
bounds) on the nonlinear statics, so that large deflections are not biased:

.. math::
    \min_\theta \sum_{i,c} \left(\frac{d_{ic}^{meas} - d_{ic}(\theta)}{\sigma_{ic}}\right)^2 .

**Statistics.** With the weighted Jacobian :math:`A` at the estimate, the
covariance is :math:`(A^TA)^{-1}` (the standard deviations :math:`\sigma`
are taken as known, not rescaled by the fit), the intervals are
:math:`\hat\theta \pm z_{(1+c)/2}\,\mathrm{std}`, and :math:`\chi^2 = \sum e^2`
with :math:`N - p` degrees of freedom tests the fit (a small p-value: the
model or the stated :math:`\sigma` are wrong).

**Identifiability.** :func:`identifiability` reads the singular values of
:math:`A` in relative units (columns scaled by the start values). A
combination whose singular value is below :data:`RANK_RTOL` times the largest,
or whose relative standard error exceeds :data:`MAX_RELATIVE_STD`, is not
identified: :func:`calibrate` raises :class:`~upspu_pin.errors.UnidentifiableError`
naming it and the combinations the data do identify. It never fits it silently.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from upspu_pin.accuracy.identification import (
    IdentificationModel,
    ParameterSet,
    Prediction,
    identification_model,
    predict,
)
from upspu_pin.accuracy.measurements import DISPLACEMENT_COLUMNS, Machine, Measurements, machine_coordinates
from upspu_pin.errors import ConvergenceError, MissingOptionError, ParameterError, UnidentifiableError
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness

if TYPE_CHECKING:
    from scipy import optimize  # imported where it runs: scipy.optimize and .stats cost 0.5 s at import

#: A combination with a singular value below this times the largest is not identified (numerical rank).
RANK_RTOL = 1e-8
#: A combination whose relative standard error exceeds this is not identified (the data cannot see it).
MAX_RELATIVE_STD = 1.0
#: Terms below this size are left out of a combination's description.
_TERM = 1e-3


@dataclass(frozen=True)
class Identifiability:
    """What the measurements can identify, from the weighted identification Jacobian.

    Attributes:
        parameters: The parameter names.
        rank: The number of identified combinations.
        singular_values: The Jacobian's singular values (relative units), largest first.
        condition: Largest over smallest singular value (inf when the smallest is 0).
        directions: (p, p) the combinations (rows; relative changes of the parameters).
        relative_std: The standard error of each combination (relative) [1].
        identified: The identified combinations, as text.
        unidentified: Those the data cannot see, as text.
    """

    parameters: tuple[str, ...]
    rank: int
    singular_values: np.ndarray
    condition: float
    directions: np.ndarray
    relative_std: np.ndarray
    identified: tuple[str, ...]
    unidentified: tuple[str, ...]

    @property
    def identifiable(self) -> bool:
        """True when every parameter is identified."""
        return self.rank == len(self.parameters)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready data (a condition of inf is written as null)."""
        return {
            "identifiable": self.identifiable,
            "rank": self.rank,
            "parameters": list(self.parameters),
            "singular_values": self.singular_values.tolist(),
            "condition": self.condition if np.isfinite(self.condition) else None,
            "relative_std": [v if np.isfinite(v) else None for v in self.relative_std.tolist()],
            "identified": list(self.identified),
            "unidentified": list(self.unidentified),
        }

    def error(self) -> UnidentifiableError:
        """The error that refuses a fit of these parameters."""
        return UnidentifiableError(
            self.parameters,
            self.rank,
            self.singular_values.tolist(),
            self.identified,
            self.unidentified,
            self.condition,
        )


def identifiability(A: np.ndarray, names: Sequence[str]) -> Identifiability:
    """The identifiability report of a weighted Jacobian ``A`` (residuals per relative parameter change)."""
    _, s, vt = np.linalg.svd(A, full_matrices=True)
    p = len(names)
    s = np.concatenate([s, np.zeros(p - s.size)]) if s.size < p else s[:p]
    with np.errstate(divide="ignore"):
        rel = np.where(s > 0, 1 / np.where(s > 0, s, 1), np.inf)
    ok = (s > RANK_RTOL * s[0]) & (rel <= MAX_RELATIVE_STD) if s[0] > 0 else np.zeros(p, bool)
    text = [_combination(v, names) for v in vt]
    return Identifiability(
        tuple(names),
        int(ok.sum()),
        s,
        float(s[0] / s[-1]) if s[-1] > 0 else np.inf,
        vt,
        rel,
        tuple(t for t, g in zip(text, ok) if g),
        tuple(t for t, g in zip(text, ok) if not g),
    )


def _combination(v: np.ndarray, names: Sequence[str]) -> str:
    """``v`` as text: scaled so its largest term is 1 and its first term is positive.

    The sign is fixed by the first term, not by the largest: terms of equal size (a self-stress
    pattern, ``k1 - k2 + k3 - k4``) differ by rounding, and which is "largest" would then depend
    on the LAPACK build that computed ``v``.
    """
    v = v / np.abs(v).max()
    first = next((c for c in v if abs(c) > _TERM), 1.0)
    v = v * np.sign(first)
    terms = [(c, n) for c, n in zip(v, names) if abs(c) > _TERM]
    out = " ".join(f"{'-' if c < 0 else '+'} {abs(c):.3g} {n}" for c, n in terms)
    return out.removeprefix("+ ")


@dataclass(frozen=True)
class Calibration:
    """The identified parameters, their uncertainty and the fit.

    Attributes:
        parameters: The fitted parameters, as the fit had them: ``names`` (``k[leg1]``, ``lateral``,
            ``joint_stiffness[J1]``), ``groups`` (their ``fit`` entries), ``units``, ``start``
            and the bounds ``lower``, ``upper`` [their units] (read-only).
        value: Estimates [their units].
        std: Standard errors [their units].
        covariance: (p, p) covariance of the estimates.
        interval: (p, 2) the ``confidence`` intervals [low, high].
        confidence: The intervals' level (0.95).
        at_bound: True for an estimate on a bound: its std and interval then assume it free, and
            :func:`calibrate` warns (widen the bounds).
        residuals: (N, 6) measured minus predicted displacement [m, rad], 0 where not measured.
        sigma: (N, 6) the standard deviation used for each component [m, rad] (NaN where not measured).
        measured: (N, 6) which components were measured.
        chi2: Sum of squared weighted residuals [1].
        dof: Its degrees of freedom (measured components minus parameters).
        p_value: P(chi2 >= the value) for a correct model and correct sigma; None when dof = 0
            (as many measured components as parameters: no test).
        identifiability: What the data identify at the estimate.
        k: The actuator stiffness per leg with the estimates put in [N/m].
        passive: The passive leg's springs with the estimates put in (None: rigid).
        robot: The machine; a hybrid machine carries the identified arm joint stiffness.
        evaluations: Forward-model evaluations of the fit (each solves every row's statics).
        axes: The columns of ``residuals``.
    """

    parameters: ParameterSet
    value: np.ndarray
    std: np.ndarray
    covariance: np.ndarray
    interval: np.ndarray
    confidence: float
    at_bound: np.ndarray
    residuals: np.ndarray
    sigma: np.ndarray
    measured: np.ndarray
    chi2: float
    dof: int
    p_value: float | None
    identifiability: Identifiability
    k: np.ndarray
    passive: PassiveLegStiffness | None
    robot: Machine
    evaluations: int
    axes: tuple[str, ...] = DISPLACEMENT_COLUMNS

    @property
    def normalized_residuals(self) -> np.ndarray:
        """(N, 6) residuals over their sigma [1], 0 where not measured."""
        out: np.ndarray = np.where(
            self.measured, self.residuals / np.where(self.measured, self.sigma, 1.0), 0.0
        )
        return out

    @property
    def model_options(self) -> dict[str, Any]:
        """``k`` per leg, and ``passive`` when there is a compliant passive leg, as the statics takes them.

        ``loaded_equilibrium(cal.robot, q, **cal.model_options)``; the other models take ``k=cal.k``.
        """
        options: dict[str, Any] = {"k": self.k.tolist()}
        if self.passive is not None:
            options["passive"] = self.passive
        return options

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready data: ``parameters.<group>.value/.std/.interval`` (one entry per leg or joint)."""
        params = self.parameters
        groups: dict[str, Any] = {}
        for c, group in enumerate(params.groups):
            entry = groups.setdefault(
                group,
                {
                    "names": [],
                    "unit": params.units[c],
                    "value": [],
                    "std": [],
                    "interval": [],
                    "start": [],
                    "bounds": [],
                    "at_bound": [],
                },
            )
            entry["names"].append(params.names[c])
            entry["value"].append(float(self.value[c]))
            entry["std"].append(float(self.std[c]))
            entry["interval"].append(self.interval[c].tolist())
            entry["start"].append(float(params.start[c]))
            entry["bounds"].append([float(params.lower[c]), float(params.upper[c])])
            entry["at_bound"].append(bool(self.at_bound[c]))
        return {
            "parameters": groups,
            "covariance": self.covariance.tolist(),
            "covariance_axes": list(params.names),
            "confidence": self.confidence,
            "fit": {
                "chi2": self.chi2,
                "dof": self.dof,
                "p_value": self.p_value,
                "measured_components": int(self.measured.sum()),
                "rows": int(self.measured.shape[0]),
                "rms_normalized_residual": float(np.sqrt(self.chi2 / max(int(self.measured.sum()), 1))),
                "evaluations": self.evaluations,
            },
            "identifiability": self.identifiability.as_dict(),
            "k": self.k.tolist(),
            "passive_stiffness": None if self.passive is None else self.passive.as_dict(),
        }


def component_sigma(table: Measurements, sigma: tuple[float | None, float | None] | None) -> np.ndarray:
    """(N, 6) the standard deviation of each measured component [m, rad]: the row's own, else ``sigma``.

    Args:
        table: The measurements.
        sigma: (sigma_m, sigma_rad) [m, rad] for rows without their own; either may be None
            (then only rows that give their own may measure that kind).

    Raises:
        MissingOptionError: A measured component has no standard deviation (neither the row's nor ``sigma``).
        ParameterError: ``sigma`` is not two numbers > 0 (or None).
    """
    expected = "(sigma_m, sigma_rad): two finite numbers > 0 [m, rad], either may be None"
    if sigma is None:
        sigma = (None, None)
    if isinstance(sigma, (str, bytes)) or not isinstance(sigma, (tuple, list)) or len(sigma) != 2:
        raise ParameterError("sigma", sigma, expected)
    default = np.full(2, np.nan)
    for j, value in enumerate(sigma):
        if value is None:
            continue
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float, np.floating))
            or not 0 < value < np.inf
        ):
            raise ParameterError("sigma", sigma, expected)
        default[j] = float(value)
    per_row = np.where(np.isnan(table.sigma), default, table.sigma)
    out = np.repeat(per_row, 3, axis=1)
    missing = table.measured & np.isnan(out)
    if missing.any():
        i, c = (int(v) for v in np.argwhere(missing)[0])
        which = ("sigma_m", "position") if c < 3 else ("sigma_rad", "rotation")
        raise MissingOptionError(
            "sigma",
            f"the standard deviation of the {which[1]} measurements ({source_row(table, i)} "
            f"measures {DISPLACEMENT_COLUMNS[c]}): a {which[0]} column, or sigma=(sigma_m, sigma_rad) "
            "(--sigma-m / --sigma-rad)",
        )
    return np.where(table.measured, out, np.nan)


def source_row(table: Measurements, i: int) -> str:
    """``"<source> row <i+1>"``."""
    return f"{table.source} row {i + 1}"


def calibrate(
    robot: Machine,
    measurements: Measurements,
    *,
    fit: Sequence[str] = ("k",),
    k: float | Sequence[float] = DEFAULT_K,
    passive: PassiveLegStiffness | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    sigma: tuple[float | None, float | None] | None = None,
    progress: Callable[[int, float], None] | None = None,
) -> Calibration:
    """Identify stiffness parameters from measurements, by weighted nonlinear least squares on the statics.

    Args:
        robot: The robot, or a hybrid machine (then the wrench and displacement are at the tool tip).
        measurements: The table (:func:`~upspu_pin.accuracy.measurements.measurement_table`,
            :func:`~upspu_pin.accuracy.csv_table.read_measurements`).
        fit: The parameters to fit (see :mod:`upspu_pin.accuracy.identification`).
        k: Actuator stiffness [N/m]: the start value of a fitted ``k`` (one, or one per leg), else fixed.
        passive: The passive leg's springs: start values of ``lateral``/``torsion``, else fixed; None: rigid.
        bounds: Per ``fit`` entry, (lower, upper) [its unit]; default 1/100 to 100 times the start.
        sigma: (sigma_m, sigma_rad) [m, rad], for rows without their own standard deviations.
        progress: Called after each evaluation with (evaluations, chi2).

    Raises:
        UnidentifiableError: The data cannot separate the parameters (names the combinations).
        MissingOptionError: A measured component without a standard deviation.
        MeasurementError: A row whose pose or load the statics cannot hold at the start values.
        ConvergenceError: The least-squares fit did not converge.
        ParameterError, UnknownNameError: A bad ``fit``, ``k``, ``passive``, ``bounds`` or ``sigma``.
    """
    model = identification_model(robot, fit=fit, k=k, passive=passive, bounds=bounds)
    if not isinstance(measurements, Measurements) or measurements.coordinates != machine_coordinates(robot):
        raise ParameterError(
            "measurements",
            type(measurements).__name__,
            f"a Measurements table of this machine (pose columns {list(machine_coordinates(robot))})",
        )
    sd = component_sigma(measurements, sigma)
    weights = np.where(measurements.measured, 1 / np.where(measurements.measured, sd, 1.0), 0.0)
    scale = model.parameters.start
    first = predict(model, measurements, scale)
    assert first is not None
    report = identifiability(_weighted(first, weights, measurements.measured, scale), model.parameters.names)
    if not report.identifiable:
        raise report.error()
    fitted = _fit(model, measurements, weights, first, progress)
    result = predict(model, measurements, fitted.x * scale)
    assert result is not None
    return _calibration(model, measurements, result, sd, weights, fitted)


def _weighted(pred: Prediction, weights: np.ndarray, measured: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """The weighted Jacobian, rows of the measured components, columns per relative parameter change."""
    A: np.ndarray = (pred.sensitivity * (weights[..., None] * scale))[measured]
    return A


def _fit(
    model: IdentificationModel,
    table: Measurements,
    weights: np.ndarray,
    first: Prediction,
    progress: Callable[[int, float], None] | None,
) -> optimize.OptimizeResult:
    scale = model.parameters.start
    measured = table.measured
    cache: dict[bytes, Prediction | None] = {scale.tobytes(): first}
    count = [0]

    def evaluate(u: np.ndarray) -> Prediction | None:
        key = np.asarray(u * scale).tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = predict(model, table, u * scale, strict=False)
            count[0] += 1
        return cache[key]

    def residual(u: np.ndarray) -> np.ndarray:
        pred = evaluate(u)
        if pred is None:  # a trial step the statics cannot hold: the trust region shrinks
            return np.full(int(measured.sum()), np.inf)
        e: np.ndarray = ((pred.displacement - table.displacement) * weights)[measured]
        if progress is not None:
            progress(count[0], float(e @ e))
        return e

    def jacobian(u: np.ndarray) -> np.ndarray:
        pred = evaluate(u)
        assert pred is not None  # least_squares asks only at accepted points
        return _weighted(pred, weights, measured, scale)

    lo = model.parameters.lower / scale
    hi = model.parameters.upper / scale
    from scipy import optimize

    try:
        fitted = optimize.least_squares(
            residual,
            np.ones(scale.size),
            jac=jacobian,
            bounds=(lo, hi),
            method="trf",
            x_scale=1.0,
            ftol=1e-12,
            xtol=1e-12,
            gtol=1e-12,
            max_nfev=200,
        )
    except ValueError as exc:  # scipy's own complaints (never expected): ours, from theirs
        raise ConvergenceError("calibration (least squares)", float("nan"), count[0], str(exc)) from exc
    if fitted.status <= 0:
        raise ConvergenceError(
            "calibration (least squares)",
            float(2 * fitted.cost),
            int(fitted.nfev),
            "raise the number of measurements or give start values closer to the truth",
        )
    fitted.evaluations = count[0] + 1
    return fitted


def _calibration(
    model: IdentificationModel,
    table: Measurements,
    pred: Prediction,
    sd: np.ndarray,
    weights: np.ndarray,
    fitted: optimize.OptimizeResult,
) -> Calibration:
    from scipy import stats

    params = model.parameters
    scale = params.start
    theta = fitted.x * scale
    A = _weighted(pred, weights, table.measured, scale)
    report = identifiability(A, params.names)
    if not report.identifiable:
        raise report.error()
    _, s, vt = np.linalg.svd(A, full_matrices=False)
    cov_u = (vt.T / s**2) @ vt
    cov = cov_u * np.outer(scale, scale)
    std = np.sqrt(np.diag(cov))
    confidence = 0.95
    z = float(stats.norm.ppf(0.5 + confidence / 2))
    residuals = np.where(table.measured, table.displacement - pred.displacement, 0.0)
    e = (residuals * weights)[table.measured]
    chi2 = float(e @ e)
    dof = int(table.measured.sum()) - params.size
    p_value = float(stats.chi2.sf(chi2, dof)) if dof > 0 else None
    k, passive, machine = model.values(theta)
    at_bound = (np.abs(fitted.x - params.lower / scale) < 1e-9) | (
        np.abs(fitted.x - params.upper / scale) < 1e-9
    )
    if at_bound.any():
        warnings.warn(
            f"calibration: {', '.join(n for n, b in zip(params.names, at_bound) if b)} ended on a bound; "
            "its standard error and interval assume it free (widen the bounds)",
            UserWarning,
            stacklevel=3,
        )
    return Calibration(
        parameters=params,
        value=theta,
        std=std,
        covariance=cov,
        interval=np.column_stack([theta - z * std, theta + z * std]),
        confidence=confidence,
        at_bound=at_bound,
        residuals=residuals,
        sigma=sd,
        measured=np.array(table.measured),
        chi2=chi2,
        dof=dof,
        p_value=p_value,
        identifiability=report,
        k=k,
        passive=passive,
        robot=machine,
        evaluations=int(fitted.evaluations),
    )
