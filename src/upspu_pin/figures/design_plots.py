"""Drawing a design optimisation: the Pareto front and the parameter traces.

The functions take plain arrays (what :class:`upspu_pin.design.OptimizationResult`
holds: ``objectives``, ``feasible``, ``front``, ``X`` and the names), so that
figures need nothing of the design package:

* :func:`plot_pareto_front`: every evaluated design in objective space (grey:
  infeasible; light: feasible; dark line and points: the Pareto front), with
  the front's indices, for two objectives or more (the first two drawn);
* :func:`plot_parameter_traces`: each parameter against the evaluation number,
  the front's designs marked: how the search narrowed;
* :func:`save_chosen_map`: the chosen design's stiffness map, titled with
  what it is (its parameters), not its generated name.

Axis labels are the names given (the CLI passes names with units,
``worst_compliance [m/N]``). The front's points are labelled with their
evaluation index, at most :data:`MAX_LABELS` of them, spread along the front
and never two closer than :data:`LABEL_SPACING` of the axes: labels do not
pile up on a dense front.

matplotlib is imported lazily (the ``plots`` extra).
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from upspu_pin.figures.style import figure_and_axes, pyplot, save_png

if TYPE_CHECKING:
    from upspu_pin.figures.maps import StiffnessMap

#: The most points of a front labelled with their index.
MAX_LABELS = 8
#: The least distance between two labelled points, as a fraction of the axes.
LABEL_SPACING = 0.08


def plot_pareto_front(
    objectives: np.ndarray,
    feasible: np.ndarray,
    front: np.ndarray,
    names: Sequence[str],
    *,
    reference: dict[str, Sequence[float]] | None = None,
    ax: Any = None,
) -> Any:
    """Draw the evaluated designs and the front in the plane of the first two objectives.

    Args:
        objectives: (E, k) objective values, k >= 1 (one objective: against the evaluation number).
        feasible: (E,) feasible designs.
        front: Indices of the front's designs (into ``objectives``).
        names: The objectives' names (axis labels).
        reference: Labelled points to mark (for example a known design's objectives).
        ax: Axes to draw into; default a new figure.

    Returns:
        The matplotlib figure.

    Raises:
        OutputError: matplotlib is not installed.
    """
    fig, ax = figure_and_axes(ax, figsize=(5.5, 4.2))
    F = np.asarray(objectives, dtype=float)
    ok = np.asarray(feasible, dtype=bool)
    front = np.asarray(front, dtype=int)
    if F.ndim != 2 or F.shape[1] < 1:
        raise ValueError("objectives must be (E, k)")
    if F.shape[1] == 1:
        x_all, y_all = np.arange(len(F)), F[:, 0]
        ax.set_xlabel("evaluation")
        ax.set_ylabel(names[0])
    else:
        x_all, y_all = F[:, 0], F[:, 1]
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
    ax.scatter(x_all[~ok], y_all[~ok], s=6, color="0.75", label="infeasible")
    ax.scatter(x_all[ok], y_all[ok], s=6, color="#9ecae1", label="evaluated")
    order = front[np.argsort(x_all[front], kind="stable")]
    ax.plot(x_all[order], y_all[order], "o-", color="#08519c", markersize=3.5, linewidth=1,
            label=f"Pareto front ({len(front)})")
    extent = (ax.get_xlim(), ax.get_ylim())  # the axes, with every evaluated design drawn
    for n, i in enumerate(labelled_points(x_all[order], y_all[order], extent=extent)):
        ax.annotate(str(int(order[i])), (x_all[order[i]], y_all[order[i]]), fontsize=6,
                    xytext=(4, 4) if n % 2 == 0 else (4, -9), textcoords="offset points")
    for label, point in (reference or {}).items():
        ax.plot(*point[:2], "*", color="#d62728", markersize=10, label=label)
    ax.legend(fontsize=7, frameon=False)
    ax.set_title(f"{len(F)} designs evaluated (labels: evaluation index)", fontsize=9)
    return fig


def labelled_points(x: np.ndarray, y: np.ndarray, *,
                    extent: tuple[tuple[float, float], tuple[float, float]] | None = None) -> list[int]:
    """Which of the points (x, y) (a front, in order) get a label: few, spread, none too close.

    At most :data:`MAX_LABELS`, taken evenly along the order (the first and the
    last included), skipping any within :data:`LABEL_SPACING` of one already
    labelled, as fractions of ``extent`` (the axes' ``(xlim, ylim)``; default
    the points' own ranges).
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if not len(x):
        return []
    limits = extent or tuple((float(np.nanmin(v)), float(np.nanmax(v))) if np.isfinite(v).any()
                             else (0.0, 1.0) for v in (x, y))
    scaled = np.column_stack([(v - lo) / ((hi - lo) if hi > lo else 1.0)
                              for v, (lo, hi) in zip((x, y), limits)])
    candidates = np.unique(np.linspace(0, len(x) - 1, min(len(x), MAX_LABELS)).round().astype(int))
    chosen: list[int] = []
    for i in candidates:
        if all(np.hypot(*(scaled[i] - scaled[j])) >= LABEL_SPACING for j in chosen):
            chosen.append(int(i))
    return chosen


def plot_parameter_traces(
    X: np.ndarray,
    feasible: np.ndarray,
    front: np.ndarray,
    names: Sequence[str],
) -> Any:
    """Draw each parameter against the evaluation number, one panel per parameter.

    Args:
        X: (E, d) evaluated designs (a categorical parameter's choice index).
        feasible: (E,) feasible designs.
        front: Indices of the front's designs.
        names: The parameters' names.

    Returns:
        The matplotlib figure.

    Raises:
        OutputError: matplotlib is not installed.
    """
    plt = pyplot()
    X = np.asarray(X, dtype=float)
    ok = np.asarray(feasible, dtype=bool)
    d = X.shape[1]
    fig, axes = plt.subplots(d, 1, figsize=(6, 1.6 * d + 0.6), sharex=True, squeeze=False)
    n = np.arange(len(X))
    for j, ax in enumerate(axes[:, 0]):
        ax.scatter(n[~ok], X[~ok, j], s=4, color="0.75")
        ax.scatter(n[ok], X[ok, j], s=4, color="#9ecae1")
        ax.scatter(n[front], X[front, j], s=9, color="#08519c")
        ax.set_ylabel(names[j], fontsize=8)
    axes[-1, 0].set_xlabel("evaluation")
    axes[0, 0].set_title("parameters by evaluation (dark: the Pareto front; grey: infeasible)", fontsize=9)
    return fig


def save_design_plots(
    folder: str | os.PathLike[str],
    *,
    X: np.ndarray,
    objectives: np.ndarray,
    feasible: np.ndarray,
    front: np.ndarray,
    parameter_names: Sequence[str],
    objective_names: Sequence[str],
) -> list[str]:
    """Write ``front.png`` and ``traces.png`` into ``folder`` atomically; return their paths.

    Raises:
        OutputError: The folder cannot be written, or matplotlib is missing.
    """
    paths = [os.path.join(folder, "front.png"), os.path.join(folder, "traces.png")]
    save_png(plot_pareto_front(objectives, feasible, front, objective_names), paths[0])
    save_png(plot_parameter_traces(X, feasible, front, parameter_names), paths[1])
    return paths


def save_chosen_map(result: StiffnessMap, path: str | os.PathLike[str], *, title: str) -> None:
    """Draw a stiffness map (:func:`upspu_pin.figures.maps.stiffness_map`) titled ``title``; write a PNG.

    ``title`` says which design it is; the map's quantity and fixed axes follow
    on the next lines (the generated design name is dropped).

    Raises:
        OutputError: The folder cannot be written, or matplotlib is missing.
    """
    from upspu_pin.figures.map_plot import plot_stiffness_map

    fig = plot_stiffness_map(result)
    ax = fig.axes[0]
    rest = ax.get_title().split("\n")[1:]  # the fixed axes, a note on the contour levels
    ax.set_title("\n".join([title, f"{result.label} [{result.unit}]", *rest]), fontsize=8)
    save_png(fig, path)
