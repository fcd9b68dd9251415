"""Compile the numba kernels ahead of time, into numba's disk cache, so that a sweep starts at once.

A robot structure's kernel (:mod:`upspu_pin.batch.codegen`) is compiled by
its first sweep with ``kernel="numba"`` (seconds), then loaded from numba's
cache by every later process (a fraction of a second). :func:`warm_up` does
that first sweep now -- of one pose (the middle of the passive limits), through the sweep's own
pipeline, so that the compiled signature is the one every sweep calls -- for
a user, a notebook's first cell, or an install step
(``upspu-pin warmup [VARIANT...]``).

It changes nothing else: the kernel that ``kernel="auto"`` picks depends on
the sweep's size and on numba being installed only
(:func:`upspu_pin.batch.kernels.auto_kernel`), never on what is compiled.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from upspu_pin.batch.geometry import kernel_geometry
from upspu_pin.batch.kernels import numba_available, numba_state
from upspu_pin.batch.poses import sweep
from upspu_pin.description.robot import Robot
from upspu_pin.errors import MissingDependencyError

_LOCK = threading.Lock()


@dataclass(frozen=True)
class WarmUp:
    """What :func:`warm_up` did for one robot.

    Attributes:
        structure: The structure's name (:attr:`upspu_pin.batch.codegen.Structure.key`):
            robots of one structure share one compiled kernel.
        before: Where the kernel of a default sweep would have come from:
            ``"loaded"`` (in this process already), ``"cached"`` (numba's disk
            cache) or ``"compile"``.
        after: The same, afterwards (``"loaded"``).
        seconds: Time taken [s].
    """

    structure: str
    before: str
    after: str
    seconds: float


def warm_up(robot: Robot) -> WarmUp:
    """Compile (or load from numba's cache) the numba kernels of ``robot``'s structure.

    Both: the kernel of sweeps without full matrices (the default) and that
    of sweeps with them (``full=True``); and what every structure shares: the
    streamed reductions' fold (:mod:`upspu_pin.batch.fold_numba`) and a
    stream's grid rows (:mod:`upspu_pin.batch.grid_numba`).

    Safe to call from several threads (one at a time compiles); a structure
    already loaded costs microseconds.

    Raises:
        MissingDependencyError: numba is not installed (the ``fast`` extra).
    """
    require_numba()
    from upspu_pin.batch import codegen, fold_numba, grid_numba, kernel_numba
    geom = kernel_geometry(robot.geometry)
    start = time.perf_counter()
    with _LOCK:
        before = numba_state(geom)
        pose = middle_pose(robot)[None, :]
        for full in (False, True):  # two kernels: without and with the full matrices
            if numba_state(geom, full=full) != "loaded":
                sweep(robot, pose, kernel="numba", workers=1, full=full)
        after = kernel_numba.state(geom)
        fold_numba.compile_fold()  # the reductions' fold
        grid_numba.compile_rows()  # a stream's grid rows
    return WarmUp(structure=codegen.structure_of(geom).key, before=before, after=after,
                  seconds=time.perf_counter() - start)


def require_numba() -> None:
    """Refuse to warm up without numba.

    Raises:
        MissingDependencyError: numba is not installed (the ``fast`` extra).
    """
    if not numba_available():
        raise MissingDependencyError("numba", "fast", "warming up the numba kernel")


def middle_pose(robot: Robot) -> np.ndarray:
    """(n,) the middle of each passive coordinate's limits (0 where a limit is not finite)."""
    lower = np.asarray(robot.geometry.lower, dtype=float)
    upper = np.asarray(robot.geometry.upper, dtype=float)
    middle = 0.5 * (lower + upper)
    return np.where(np.isfinite(middle), middle, 0.0)
