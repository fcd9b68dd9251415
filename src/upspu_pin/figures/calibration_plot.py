r"""The calibration plot: normalised residuals, and confidence ellipses of pairs of parameters.

It takes any result with the attributes of :class:`upspu_pin.Calibration`
(``parameters.names``, ``parameters.units``, ``value``, ``covariance``, ``confidence``,
``residuals``, ``sigma``, ``measured``, ``axes``, ``chi2``, ``dof``,
``p_value``); it does not import the calibration itself.

The ellipse of parameters (i, j) is the region
:math:`(\theta - \hat\theta)^T \Sigma_{ij}^{-1} (\theta - \hat\theta) \le
\chi^2_{2}(c)`, the joint ``confidence`` region of the two (linearised).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from upspu_pin.errors import ParameterError
from upspu_pin.figures.style import pyplot, save_png

#: At most this many parameter pairs are drawn (the first ones, in parameter order).
MAX_PAIRS = 6


def confidence_ellipse(
    center: np.ndarray, covariance: np.ndarray, *, confidence: float = 0.95, points: int = 100
) -> np.ndarray:
    """(points, 2) the boundary of the joint ``confidence`` region of two estimates.

    Args:
        center: (2,) the estimates.
        covariance: (2, 2) their covariance (symmetric, positive definite).
        confidence: The level, in (0, 1).
        points: How many boundary points.

    Raises:
        ParameterError: A covariance that is not symmetric positive definite, or a bad level.
    """
    cov = np.asarray(covariance, dtype=float)
    if not 0 < confidence < 1:
        raise ParameterError("confidence", confidence, "a level in (0, 1)")
    if cov.shape != (2, 2) or not np.allclose(cov, cov.T) or not np.isfinite(cov).all():
        raise ParameterError("covariance", covariance, "a finite symmetric (2, 2) matrix")
    w, v = np.linalg.eigh(cov)
    if not w[0] > 0:
        raise ParameterError(
            "covariance", covariance, f"positive definite (its smallest eigenvalue is {w[0]:g})"
        )
    from scipy import stats  # here: scipy.stats costs 0.5 s at import

    radius = np.sqrt(stats.chi2.ppf(confidence, 2))
    t = np.linspace(0, 2 * np.pi, points)
    circle = np.stack([np.cos(t), np.sin(t)])
    out: np.ndarray = (v @ (np.sqrt(w)[:, None] * circle) * radius).T + np.asarray(center, dtype=float)
    return out


def plot_calibration(
    calibration: Any,
    path: str | os.PathLike[str] | None = None,
    *,
    truth: Sequence[float] | None = None,
) -> Any:
    """Draw the residuals and the confidence ellipses; write a PNG when ``path`` is given.

    Args:
        calibration: A :class:`upspu_pin.Calibration` (or anything with its attributes).
        path: The PNG to write (atomically); None: only return the figure.
        truth: The true parameter values, when known (synthetic data), drawn as crosses.

    Returns:
        The matplotlib figure (closed when written to ``path``).

    Raises:
        OutputError: matplotlib is missing, or the file cannot be written.
        ParameterError: ``truth`` is not one value per parameter.
    """
    names = list(calibration.parameters.names)
    p = len(names)
    if truth is not None and len(truth) != p:
        raise ParameterError("truth", truth, f"{p} values, one per parameter ({', '.join(names)})")
    plt = pyplot()
    pairs = [(i, j) for i in range(p) for j in range(i + 1, p)][:MAX_PAIRS]
    panels = 1 + max(len(pairs), 1)
    cols = min(panels, 3)
    rows = -(-panels // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    flat = axes.ravel()
    _residuals(flat[0], calibration)
    if pairs:
        for n, (ax, (i, j)) in enumerate(zip(flat[1:], pairs)):
            _ellipse(ax, calibration, i, j, truth, legend=n == 0)
    else:
        _interval(flat[1], calibration, truth)
    for ax in flat[1 + max(len(pairs), 1) :]:
        ax.set_visible(False)
    fig.tight_layout()
    if path is not None:
        save_png(fig, path)
    return fig


def _residuals(ax: Any, cal: Any) -> None:
    measured = np.asarray(cal.measured)
    sigma = np.where(measured, np.asarray(cal.sigma), 1.0)
    normalized = np.where(measured, np.asarray(cal.residuals) / sigma, np.nan)
    rows = np.arange(1, measured.shape[0] + 1)
    for c, axis in enumerate(cal.axes):
        if measured[:, c].any():
            ax.plot(rows[measured[:, c]], normalized[measured[:, c], c], "o", markersize=3, label=axis)
    for level in (-2, 2):
        ax.axhline(level, color="grey", linewidth=0.8, linestyle="--")
    ax.axhline(0, color="black", linewidth=0.6)
    ax.set_xlabel("measurement row")
    ax.set_ylabel("residual / sigma [1]")
    p_value = "no test (dof 0)" if cal.p_value is None else f"p = {cal.p_value:.3g}"
    ax.set_title(f"residuals: chi2 = {cal.chi2:.4g}, dof {cal.dof}, {p_value}", fontsize=9)
    ax.legend(fontsize=7, ncol=3)


def _ellipse(ax: Any, cal: Any, i: int, j: int, truth: Sequence[float] | None, *, legend: bool) -> None:
    value = np.asarray(cal.value)
    cov = np.asarray(cal.covariance)[np.ix_([i, j], [i, j])]
    boundary = confidence_ellipse(value[[i, j]], cov, confidence=cal.confidence)
    ax.plot(boundary[:, 0], boundary[:, 1], "-", color="C0", label=f"{100 * cal.confidence:g} % region")
    ax.plot(value[i], value[j], "o", color="C0", label="estimate")
    if truth is not None:
        ax.plot(truth[i], truth[j], "x", color="C3", markersize=8, label="truth")
    ax.set_xlabel(f"{cal.parameters.names[i]} [{cal.parameters.units[i]}]")
    ax.set_ylabel(f"{cal.parameters.names[j]} [{cal.parameters.units[j]}]")
    ax.ticklabel_format(useOffset=False)
    ax.locator_params(nbins=4)
    ax.tick_params(labelsize=7)
    if legend:
        ax.legend(fontsize=6, loc="upper right", framealpha=0.5)


def _interval(ax: Any, cal: Any, truth: Sequence[float] | None) -> None:
    value = float(np.asarray(cal.value)[0])
    std = float(np.sqrt(np.asarray(cal.covariance)[0, 0]))
    from scipy import stats

    z = float(stats.norm.ppf(0.5 + cal.confidence / 2))
    ax.errorbar(
        [0],
        [value],
        yerr=[[z * std], [z * std]],
        fmt="o",
        capsize=4,
        label=f"estimate, {100 * cal.confidence:g} % interval",
    )
    if truth is not None:
        ax.plot([0], [truth[0]], "x", color="C3", markersize=8, label="truth")
    ax.set_xticks([0], [cal.parameters.names[0]])
    ax.set_ylabel(f"[{cal.parameters.units[0]}]")
    ax.legend(fontsize=7)
