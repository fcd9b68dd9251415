"""Figures: the paper's Figures 2-8 and stiffness maps over workspace slices.

Computing a figure's data needs only NumPy (:func:`paper_curves`,
:func:`stiffness_map`); drawing it needs matplotlib (the ``plots`` extra),
imported lazily by the plotting functions with an install hint when missing.
"""

from upspu_pin.figures.compensation_plot import plot_compensation, save_compensation_plot
from upspu_pin.figures.curves import PaperCurves, paper_curves
from upspu_pin.figures.design_plots import plot_parameter_traces, plot_pareto_front, save_design_plots
from upspu_pin.figures.hybrid_maps import (
    HYBRID_MAP_QUANTITIES,
    HybridStiffnessMap,
    hybrid_stiffness_map,
    plot_hybrid_map,
    save_hybrid_map,
)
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
    "HYBRID_MAP_QUANTITIES",
    "MAP_QUANTITIES",
    "PAPER_FIGURES",
    "HybridStiffnessMap",
    "MapAxis",
    "PaperCurves",
    "PaperFigure",
    "StiffnessMap",
    "figure_curves",
    "hybrid_stiffness_map",
    "paper_curves",
    "plot_compensation",
    "plot_hybrid_map",
    "plot_paper_figure",
    "plot_parameter_traces",
    "plot_pareto_front",
    "plot_stiffness_map",
    "save_compensation_plot",
    "save_design_plots",
    "save_hybrid_map",
    "save_stiffness_map",
    "stiffness_map",
    "write_paper_figures",
]
