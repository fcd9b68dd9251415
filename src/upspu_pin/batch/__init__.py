"""Batch sweeps: the stiffness models at many poses of one robot.

* :func:`sweep` evaluates TSM, KCM and DSM figures (and any other registered
  model asked for) at N poses of one robot (:class:`SweepResult`); every sweep
  takes one :class:`SweepRequest` (or its fields as keywords); sweeps over many designs are
  :func:`upspu_pin.design.sweep.design_sweep`, built on these;
* :func:`parse_grid` and :func:`pose_grid` build pose grids over named axes;
* :func:`sweep_chunks` streams a sweep chunk by chunk, :func:`write_stream`
  writes it to CSV, NPZ or Zarr as it is computed, and :func:`sweep_reduce`
  reduces it (min, max, mean, argmin/argmax, histograms) with no storage;
* :func:`sweep_to_zarr` sweeps into a Zarr store, in-process or chunk by
  chunk on a Dask cluster (the same store).
"""

from upspu_pin.batch.cluster import sweep_to_zarr
from upspu_pin.batch.grid import PoseGrid, parse_grid, pose_grid
from upspu_pin.batch.poses import sweep
from upspu_pin.batch.reduce import QuantityStats, SweepReduction, sweep_reduce
from upspu_pin.batch.request import SweepRequest
from upspu_pin.batch.result import SweepResult
from upspu_pin.batch.stream import ChunkStream, sweep_chunks
from upspu_pin.batch.writers import WriteSummary, write_stream

__all__ = [
    "ChunkStream",
    "PoseGrid",
    "QuantityStats",
    "SweepReduction",
    "SweepRequest",
    "SweepResult",
    "WriteSummary",
    "parse_grid",
    "pose_grid",
    "sweep",
    "sweep_chunks",
    "sweep_reduce",
    "sweep_to_zarr",
    "write_stream",
]
