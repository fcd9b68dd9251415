r"""Figures 2-8 of Zhang and Wei (2014), drawn with matplotlib from :func:`paper_curves`.

Each figure is data (:class:`PaperFigure` in :data:`PAPER_FIGURES`): which
quantity, which models, which actuator stiffness for the TSM, the paper's
axis label, caption and y range. The drawings use the paper's labels
("Compliance in Z", "z (m)", legend TSM/KCM/DSM, caption "Fig. 2. Compliance
in Z.") so that they can be held beside the paper's.

Axis mapping (see :mod:`upspu_pin.figures.curves`): TSM and DSM "θx" and
"θy" are the passive coordinates theta2 and theta3. For the KCM the paper's
"θx" is the world-aligned theta_y entry and its "θy" the theta_x entry; this
is the default (``kcm_axes="paper"``) and each figure says so in a footnote.
``kcm_axes="physical"`` draws the KCM's theta_x under "θx" instead.

Figures 2-5 compare TSM (k = 1000 N/m), KCM (c = 0.001 m/N) and DSM
(k = 1000 N/m); Figures 6-8 compare the TSM with k = 2000 N/m against the
KCM with c = 0.001 m/N and mark the gap "Difference", as the paper does.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from upspu_pin.description.load import load
from upspu_pin.description.robot import Robot
from upspu_pin.errors import UnknownNameError
from upspu_pin.figures.curves import PaperCurves, paper_curves
from upspu_pin.figures.style import FIGSIZE, pyplot, save_png
from upspu_pin.io.target import make_folder


@dataclass(frozen=True)
class PaperFigure:
    """One of the paper's figures.

    Attributes:
        number: The figure's number in the paper (2 ... 8).
        quantity: ``"z"``, ``"theta_x"``, ``"theta_y"`` or ``"sum"`` (see
            :meth:`PaperCurves.curve`).
        models: The models drawn, in legend order.
        k_tsm: The TSM's actuator stiffness [N/m] (the DSM always uses 1000).
        ylabel: The paper's y label (matplotlib mathtext).
        caption: The paper's caption.
        ylim: The paper's y range, read from its tick labels.
        difference: Whether the paper marks the TSM-KCM gap "Difference".
    """

    number: int
    quantity: str
    models: tuple[str, ...]
    k_tsm: float
    ylabel: str
    caption: str
    ylim: tuple[float, float]
    difference: bool = False

    @property
    def filename(self) -> str:
        """The PNG's file name, ``fig<number>.png``."""
        return f"fig{self.number}.png"


_ALL = ("TSM", "KCM", "DSM")
_TWO = ("TSM", "KCM")

#: Figures 2-8 by number.
PAPER_FIGURES: dict[int, PaperFigure] = {
    f.number: f
    for f in (
        PaperFigure(2, "z", _ALL, 1000.0, "Compliance in Z", "Fig. 2. Compliance in Z.",
                    (3e-4, 12e-4)),
        PaperFigure(3, "theta_x", _ALL, 1000.0, r"Compliance in $\theta_x$",
                    r"Fig. 3. Compliance in $\theta_x$.", (0.1, 0.5)),
        PaperFigure(4, "theta_y", _ALL, 1000.0, r"Compliance in $\theta_y$",
                    r"Fig. 4. Compliance in $\theta_y$.", (0.1, 0.45)),
        PaperFigure(5, "sum", _ALL, 1000.0, "Compliance sum", "Fig. 5. Global Compliance.",
                    (0.2, 0.9)),
        PaperFigure(6, "z", _TWO, 2000.0, "Compliance in Z", "Fig. 6. Compliance in Z.",
                    (1.5e-4, 5e-4), difference=True),
        PaperFigure(7, "theta_x", _TWO, 2000.0, r"Compliance in $\theta_x$",
                    r"Fig. 7. Compliance in $\theta_x$.", (0.06, 0.22), difference=True),
        PaperFigure(8, "theta_y", _TWO, 2000.0, r"Compliance in $\theta_y$",
                    r"Fig. 8. Compliance in $\theta_y$.", (0.06, 0.22), difference=True),
    )
}

_STYLE = {
    "TSM": {"color": "tab:blue", "linestyle": "-", "linewidth": 1.6},
    "KCM": {"color": "tab:red", "linestyle": "--", "linewidth": 1.6},
    "DSM": {"color": "tab:green", "linestyle": "-.", "linewidth": 1.6},
}

#: The actuator stiffness of the DSM and of the TSM of Figures 2-5 [N/m].
BASE_K = 1000.0

#: Where, along z [m], the "Difference" arrow of Figures 6-8 is drawn.
DIFFERENCE_AT = 0.7


def figure_curves(robot: Robot, *, kcm_axes: str = "paper", c: float = 1e-3) -> dict[float, PaperCurves]:
    """The curves every figure needs, one :class:`PaperCurves` per TSM stiffness.

    Args:
        robot: A robot with passive joints (z, theta2, theta3), such as ``3ups_pu``.
        kcm_axes: ``"paper"`` (the paper's KCM axis mapping) or ``"physical"``.
        c: Actuator compliance of KCM [m/N].

    Returns:
        ``{k: curves}`` for k = 1000 and 2000 N/m. The KCM and DSM curves of
        every figure come from the k = 1000 N/m entry (as in the paper).
    """
    ks = sorted({BASE_K, *(f.k_tsm for f in PAPER_FIGURES.values())})
    return {kt: paper_curves(robot, k=kt, c=c, kcm_axes=kcm_axes) for kt in ks}


def plot_paper_figure(
    number: int,
    curves: dict[float, PaperCurves],
    *,
    paper_ylim: bool = True,
    footnote: bool = True,
) -> Any:
    """Draw Figure ``number`` and return the matplotlib figure.

    Args:
        number: 2 ... 8.
        curves: From :func:`figure_curves`: ``{k: curves}`` with k = 1000 N/m
            (KCM, DSM and the TSM of Figures 2-5) and 2000 N/m (the TSM of 6-8).
        paper_ylim: Use the paper's y range (for side-by-side reading);
            otherwise let matplotlib choose.
        footnote: Add a footnote with the pose, the actuators and the KCM axis mapping.

    Raises:
        UnknownNameError: No such figure.
        KeyError: ``curves`` lacks the k = 1000 or 2000 N/m entry the figure needs.
        OutputError: matplotlib is not installed.
    """
    if number not in PAPER_FIGURES:
        raise UnknownNameError("figure", str(number), [str(n) for n in PAPER_FIGURES])
    spec = PAPER_FIGURES[number]
    plt = pyplot()
    base = curves[BASE_K]
    fig, ax = plt.subplots(figsize=FIGSIZE)
    for model in spec.models:
        source = curves[spec.k_tsm] if model == "TSM" else base
        ax.plot(source.z, source.curve(model, spec.quantity), label=model, **_STYLE[model])
    if spec.difference:
        _mark_difference(ax, curves[spec.k_tsm], base, spec.quantity)
    ax.set_xlim(base.z[0], base.z[-1])
    if paper_ylim:
        ax.set_ylim(*spec.ylim)
    if spec.ylim[1] < 1e-2:
        # the paper's "x 10^-4" offset
        ax.ticklabel_format(axis="y", style="sci", scilimits=(-4, -4), useMathText=True)
    ax.set_xlabel("z (m)")
    ax.set_ylabel(spec.ylabel)
    ax.legend(loc="best", frameon=True)
    ax.grid(alpha=0.3)
    fig.subplots_adjust(left=0.16, right=0.96, top=0.95, bottom=0.25 if footnote else 0.2)
    fig.text(0.5, 0.125 if footnote else 0.07, spec.caption, ha="center", va="top", fontsize=10)
    if footnote:
        fig.text(0.5, 0.01, _footnote(spec, curves[spec.k_tsm], base), ha="center",
                 va="bottom", fontsize=6.5, color="0.35", linespacing=1.3)
    return fig


def _mark_difference(ax: Any, tsm: PaperCurves, kcm: PaperCurves, quantity: str) -> None:
    i = int(abs(tsm.z - DIFFERENCE_AT).argmin())
    z = float(tsm.z[i])
    lo = float(tsm.curve("TSM", quantity)[i])
    hi = float(kcm.curve("KCM", quantity)[i])
    ax.annotate("", xy=(z, hi), xytext=(z, lo),
                arrowprops={"arrowstyle": "<->", "color": "black", "linewidth": 1.0})
    ax.text(z + 0.02, (lo + hi) / 2, "Difference", va="center", ha="left", fontsize=10)


def _footnote(spec: PaperFigure, tsm: PaperCurves, base: PaperCurves) -> str:
    parts = [
        f"upspu_pin, {base.robot_name}: θ2 = {math.degrees(base.theta2):.0f}°, "
        f"θ3 = {math.degrees(base.theta3):.0f}°",
        f"TSM k = {tsm.k:g} N/m",
        f"KCM c = {base.c:g} m/N" if "KCM" in spec.models else "",
        f"DSM k = {base.k:g} N/m" if "DSM" in spec.models else "",
    ]
    text = ", ".join(p for p in parts if p)
    if spec.quantity in ("theta_x", "theta_y"):
        theta = "θ2" if spec.quantity == "theta_x" else "θ3"
        kcm_entry = base.kcm_axes_entry(spec.quantity).replace("theta_", "θ")
        mapping = "the paper's mapping" if base.kcm_axes == "paper" else "physical mapping"
        text += (f"\nTSM{'/DSM' if 'DSM' in spec.models else ''}: C[{theta}, {theta}] "
                 f"in passive coordinates; KCM: world-aligned {kcm_entry} entry ({mapping})")
    elif spec.quantity == "sum":
        text += "\nsum = trace(C): 3 × 3 for TSM and DSM, 6 × 6 for KCM"
    else:
        text += "\nTSM/DSM: C[z, z] in passive coordinates; KCM: world-aligned z entry"
    return text


def write_paper_figures(
    out_dir: str | os.PathLike[str],
    *,
    robot: Robot | None = None,
    kcm_axes: str = "paper",
    paper_ylim: bool = True,
) -> list[Path]:
    """Write Figures 2-8 as ``fig2.png`` ... ``fig8.png`` into ``out_dir``.

    Args:
        out_dir: The folder, created (with its parents) if missing, as by
            ``upspu-pin figures --out``.
        robot: The robot; default the paper's ``3ups_pu``.
        kcm_axes: ``"paper"`` (the paper's KCM axis mapping) or ``"physical"``.
        paper_ylim: Use the paper's y ranges.

    Returns:
        The seven paths written, in figure order.

    Raises:
        OutputError: ``out_dir`` is not a folder (a file, a device, a dangling
            link...) or cannot be created, or matplotlib is missing.
    """
    folder = Path(out_dir)
    make_folder(folder)
    curves = figure_curves(robot if robot is not None else load("3ups_pu"), kcm_axes=kcm_axes)
    paths = []
    for number, spec in PAPER_FIGURES.items():
        path = folder / spec.filename
        save_png(plot_paper_figure(number, curves, paper_ylim=paper_ylim), path)
        paths.append(path)
    return paths
