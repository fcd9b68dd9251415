"""Batch sweeps: the stiffness models at many poses, and over many designs.

* :func:`sweep` evaluates TSM, KCM and DSM figures at N poses of one robot
  (:class:`SweepResult`);
* :func:`design_sweep` reduces a grid of designs, each over a pose grid, to
  summary figures (:class:`DesignSweepResult`), in-process or on a Dask cluster;
* :func:`parse_grid` and :func:`pose_grid` build pose grids over named axes.
"""

from upspu_pin.batch.design import DesignSummary, DesignSweepResult, design_sweep
from upspu_pin.batch.grid import PoseGrid, parse_grid, pose_grid
from upspu_pin.batch.poses import sweep
from upspu_pin.batch.result import SweepResult

__all__ = [
    "DesignSummary",
    "DesignSweepResult",
    "PoseGrid",
    "SweepResult",
    "design_sweep",
    "parse_grid",
    "pose_grid",
    "sweep",
]
