"""Figures: the paper's Figures 2-8 and stiffness maps over workspace slices.

Computing a figure's data needs only NumPy (:func:`paper_curves`,
:func:`stiffness_map`); drawing it needs matplotlib (the ``plots`` extra),
imported lazily by the plotting functions with an install hint when missing.
"""

from upspu_pin.figures.curves import PaperCurves, paper_curves
from upspu_pin.figures.map_plot import plot_stiffness_map, save_stiffness_map
from upspu_pin.figures.maps import MAP_QUANTITIES, MapAxis, StiffnessMap, stiffness_map
from upspu_pin.figures.paper_figures import (
    PAPER_FIGURES,
    PaperFigure,
    figure_curves,
    plot_paper_figure,
    write_paper_figures,
)

__all__ = [
    "MAP_QUANTITIES",
    "PAPER_FIGURES",
    "MapAxis",
    "PaperCurves",
    "PaperFigure",
    "StiffnessMap",
    "figure_curves",
    "paper_curves",
    "plot_paper_figure",
    "plot_stiffness_map",
    "save_stiffness_map",
    "stiffness_map",
    "write_paper_figures",
]
