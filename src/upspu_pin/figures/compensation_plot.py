"""The deflection along a path before and after compensation (matplotlib, imported only to draw).

:func:`plot_compensation` takes plain arrays, or anything with the arrays of an
``upspu_pin.accuracy.Compensation`` (``uncompensated`` and ``residual``, (N, 6)
[m, rad]; figures do not import :mod:`upspu_pin.accuracy`, which sits above
them). Two panels against the point's index: the position error [m] and the
rotation error [rad], each uncompensated and after compensation, on a log
scale (the residual is some 1e-14 m against millimetres). An error below
:data:`FLOOR` (an exact 0) is drawn at it, so that the log axis can show it;
the axis label says so.
"""

from __future__ import annotations

import os
from typing import Any, Protocol

import numpy as np

from upspu_pin.errors import ParameterError
from upspu_pin.figures.style import pyplot, save_png

#: Errors below this are drawn at it [m or rad] (a log axis cannot show 0).
FLOOR = 1e-17


class CompensationArrays(Protocol):
    """What :func:`plot_compensation` reads from a result."""

    @property
    def uncompensated(self) -> np.ndarray | None:
        """(N, 6) the error without compensation [m, rad]."""

    @property
    def residual(self) -> np.ndarray:
        """(N, 6) the error after compensation [m, rad]."""


def _errors(values: object, name: str, count: int | None) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 6 or len(arr) < 1 or (count is not None and len(arr) != count):
        raise ParameterError(name, f"array of shape {arr.shape}",
                             "(N, 6) errors [m, rad], N >= 1, one per point")
    if not np.isfinite(arr).all():
        raise ParameterError(name, "values that are not finite", "finite errors [m, rad]")
    return arr


def plot_compensation(
    result: CompensationArrays | None = None,
    *,
    uncompensated: np.ndarray | None = None,
    residual: np.ndarray | None = None,
    title: str = "",
) -> Any:
    """The figure of the error along a path, before and after compensation.

    Args:
        result: A compensation result (its ``uncompensated`` and ``residual``), or None
            and the two arrays.
        uncompensated: (N, 6) error without compensation [m, rad] (instead of ``result``).
        residual: (N, 6) error after compensation [m, rad] (instead of ``result``).
        title: The figure's title.

    Returns:
        The matplotlib figure (two panels: position [m], rotation [rad]).

    Raises:
        ParameterError: Neither a result nor the arrays, arrays of the wrong
            shape, or a result without its uncompensated error.
        OutputError: matplotlib is not installed.
    """
    if result is not None:
        uncompensated, residual = result.uncompensated, result.residual
    if uncompensated is None or residual is None:
        raise ParameterError("uncompensated", None, "the error without compensation (compensate(..., "
                             "uncompensated=True)) and the residual, (N, 6) each")
    before = _errors(uncompensated, "uncompensated", None)
    after = _errors(residual, "residual", len(before))
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(6.0, 5.0), sharex=True)
    index = np.arange(len(before))
    for ax, part, unit, what in ((axes[0], slice(0, 3), "m", "position"),
                                 (axes[1], slice(3, 6), "rad", "rotation")):
        ax.semilogy(index, np.maximum(np.linalg.norm(before[:, part], axis=1), FLOOR), color="#d62728",
                    label="uncompensated")
        ax.semilogy(index, np.maximum(np.linalg.norm(after[:, part], axis=1), FLOOR), color="#2ca02c",
                    label="compensated (residual)")
        ax.set_ylabel(f"{what} error [{unit}]")
        ax.grid(True, which="major", alpha=0.3)
    axes[0].legend(loc="center right", fontsize=8)
    axes[1].set_xlabel(f"point along the path (errors below {FLOOR:g} drawn at {FLOOR:g})")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def save_compensation_plot(
    result: CompensationArrays, path: str | os.PathLike[str], *, title: str = ""
) -> None:
    """Write :func:`plot_compensation` of ``result`` to ``path`` as a PNG, atomically.

    Raises:
        ParameterError: As :func:`plot_compensation`.
        OutputError: The file cannot be written, or matplotlib is missing.
    """
    save_png(plot_compensation(result, title=title), path)
