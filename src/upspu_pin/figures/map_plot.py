r"""Drawing a :class:`StiffnessMap`: a heat map, near-singular contours, flagged regions.

What a drawn map shows:

* the quantity as a heat map (a logarithmic colour scale when it spans more
  than two decades, or when asked), angles in degrees on the axes;
* black contour lines of the condition number of :math:`J_{rigid}` at
  ``condition_levels`` (default 100 and 1000): the approach to the singular
  set, where :math:`\sigma_{min} / \sigma_{max}` falls to 1 % and 0.1 %.
  Levels outside the map's range of the condition number draw nothing; when
  none of them lies inside, the map draws three levels chosen inside that
  range instead (:func:`contour_levels`) and says so under the title;
* unreachable poses (outside the passive joint limits, or a leg outside its
  stroke or U limits) in grey with ``//`` hatching;
* singular poses (:math:`\sigma_{min} \le 10^{-9} \sigma_{max}`, where the
  models raise) in dark red with ``xx`` hatching.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from upspu_pin.figures.maps import StiffnessMap
from upspu_pin.figures.style import figure_and_axes, pyplot, save_png

#: The default condition numbers at which contour lines are drawn.
CONDITION_LEVELS = (100.0, 1000.0)

_UNREACHABLE = {"facecolor": "0.78", "hatch": "//", "label": "unreachable / out of limits"}
_SINGULAR = {"facecolor": "#7f1010", "hatch": "xx", "label": "singular (σmin ≤ 1e-9 σmax)"}


def plot_stiffness_map(
    result: StiffnessMap,
    *,
    ax: Any = None,
    log: bool | None = None,
    condition_levels: Sequence[float] = CONDITION_LEVELS,
    cmap: str = "viridis",
) -> Any:
    """Draw ``result`` and return the matplotlib figure.

    Args:
        result: From :func:`stiffness_map`.
        ax: Axes to draw into; default a new figure.
        log: Logarithmic colour scale; default: when the values span more
            than two decades.
        condition_levels: Condition numbers [1] at which to draw contour lines
            (empty for none); levels outside the map's range are skipped, and
            when all are, levels inside the range are drawn instead (the
            figure says so).
        cmap: A matplotlib colour map name.

    Raises:
        OutputError: matplotlib is not installed.
    """
    fig, ax = figure_and_axes(ax, figsize=(5.6, 4.6))
    plt = pyplot()
    from matplotlib.colors import LogNorm
    from matplotlib.patches import Patch

    X0, Y0 = result.grid()
    X, Yd = _display(result.x.unit, X0), _display(result.y.unit, Y0)
    values = np.ma.masked_invalid(result.values)
    finite = values.compressed()
    positive = finite[finite > 0]
    if log is None:
        log = positive.size == finite.size > 0 and positive.max() > 100 * positive.min()
    norm = LogNorm(positive.min(), positive.max()) if log and positive.size else None
    ax.set_facecolor("white")
    mesh = ax.pcolormesh(X, Yd, values, shading="nearest", cmap=cmap, norm=norm)
    fig.colorbar(mesh, ax=ax, label=f"{result.label} [{result.unit}]")
    handles: list[Any] = []
    for mask, style in ((result.unreachable, _UNREACHABLE), (result.singular, _SINGULAR)):
        if mask.any():
            ax.contourf(X, Yd, mask.astype(float), levels=[0.5, 1.5], colors=[style["facecolor"]],
                        hatches=[style["hatch"]])
            handles.append(Patch(facecolor=style["facecolor"], hatch=style["hatch"],
                                 edgecolor="black", label=style["label"]))
    cond = np.where(np.isfinite(result.condition), result.condition, np.nan)
    levels, note = contour_levels(cond, condition_levels)
    if levels:
        lines = ax.contour(X, Yd, np.log10(np.ma.masked_invalid(cond)),
                           levels=np.log10(levels), colors="black", linewidths=1.0)
        ax.clabel(lines, fmt=lambda v: f"κ = {10**v:.3g}", fontsize=7)
        handles.append(plt.Line2D([], [], color="black", linewidth=1.0,
                                  label="condition number κ of J_rigid"))
    ax.set_xlabel(_axis_label(result, result.x.joint, result.x.unit))
    ax.set_ylabel(_axis_label(result, result.y.joint, result.y.unit))
    fixed = ", ".join(f"{_name(result, j)} = {_format(result, j, v)}" for j, v in result.fixed.items())
    ax.set_title(f"{result.robot_name}: {result.quantity}" + (f"\n{fixed}" if fixed else "")
                 + (f"\n{note}" if note else ""), fontsize=9)
    if handles:
        ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2,
                  fontsize=7, frameon=False)
    return fig


def save_stiffness_map(result: StiffnessMap, path: str | os.PathLike[str], **options: Any) -> None:
    """Draw ``result`` (options as :func:`plot_stiffness_map`) and write a PNG atomically.

    Raises:
        OutputError: The folder cannot be written, or matplotlib is missing.
    """
    save_png(plot_stiffness_map(result, **options), path)


def contour_levels(condition: np.ndarray, requested: Sequence[float]) -> tuple[list[float], str]:
    """The condition numbers to draw contours at, and a note for the figure ("" when none is due).

    The ``requested`` levels strictly inside the range of the finite values
    of ``condition``; if there are some requested but none is inside, three
    levels inside it instead (at 1/4, 1/2 and 3/4 of its logarithmic span,
    rounded to two significant digits), and a note that says which levels
    fell outside. A map with no finite condition number, or a flat one, gets
    no contours and a note when levels were requested.
    """
    finite = condition[np.isfinite(condition)]
    if not len(requested):
        return [], ""
    asked = ", ".join(f"{v:g}" for v in sorted(requested))
    if finite.size == 0 or not finite.max() > finite.min():
        return [], f"no κ contour: κ is {'undefined' if finite.size == 0 else 'constant'} here"
    lo, hi = float(finite.min()), float(finite.max())
    inside = sorted(v for v in requested if lo < v < hi)
    if inside:
        return inside, ""
    span = np.log10(hi) - np.log10(lo)
    picks = [float(f"{10 ** (np.log10(lo) + f * span):.2g}") for f in (0.25, 0.5, 0.75)]
    chosen = sorted({v for v in picks if lo < v < hi})
    shown = ", ".join(f"{v:g}" for v in chosen)
    return chosen, f"κ spans {lo:.3g}–{hi:.3g}: no κ = {asked} here; contours at κ = {shown}"


def _display(unit: str, values: np.ndarray) -> np.ndarray:
    """Angles in degrees for the axes; lengths in metres."""
    return np.degrees(values) if unit == "rad" else values


def _name(result: StiffnessMap, joint: str) -> str:
    paper = result.paper_names.get(joint)
    return f"{joint} ({paper.replace('theta', 'θ')})" if paper else joint


def _axis_label(result: StiffnessMap, joint: str, unit: str) -> str:
    return f"{_name(result, joint)} [{'deg' if unit == 'rad' else unit}]"


def _format(result: StiffnessMap, joint: str, value: float) -> str:
    if result.units.get(joint) == "rad":
        return f"{math.degrees(value):.4g}°"
    return f"{value:.4g} m"
