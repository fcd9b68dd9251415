"""Streaming reductions of a sweep: min, max, mean, argmin/argmax and histograms, with no storage.

:func:`sweep_reduce` runs a sweep chunk by chunk
(:func:`upspu_pin.batch.stream.sweep_chunks`) and folds every chunk into
running figures over the valid poses, so that memory does not grow with the
number of poses: a design study over 10⁹ poses needs no file. The quantities
are named as the CSV columns of :func:`upspu_pin.batch.export.columns`
(``kcm_C_trace``, ``kcm_C_diag_z``, ``sigma_min``, ``leg_length_1``,
``passive_pz``, ...). The figures equal the same reductions of the in-memory
sweep: min, max, argmin, argmax and the histogram counts exactly (the first
pose wins a tie, like :func:`numpy.argmin`), the mean to rounding.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from upspu_pin.batch.export import columns
from upspu_pin.batch.poses import Notify, Progress
from upspu_pin.batch.stream import Poses, sweep_chunks
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K

#: The quantities reduced when none are named.
DEFAULT_QUANTITIES = ("tsm_C_trace", "kcm_C_trace", "dsm_C_trace", "sigma_min", "condition")


@dataclass
class QuantityStats:
    """Figures of one quantity over the valid poses (NaN and -1 when there is none).

    Attributes:
        name: The quantity (a CSV column name).
        unit: Its unit.
        min: Smallest value.
        max: Largest value.
        mean: Mean.
        argmin: Index of the (first) pose of the smallest value, in sweep order, or -1.
        argmax: Index of the (first) pose of the largest value, or -1.
        q_argmin: (n,) that pose, or NaN.
        q_argmax: (n,) that pose, or NaN.
        edges: Histogram bin edges (as :func:`numpy.histogram`), or None.
        histogram: Counts per bin (values outside the edges are not counted), or None.
    """

    name: str
    unit: str
    min: float = float("nan")
    max: float = float("nan")
    mean: float = float("nan")
    argmin: int = -1
    argmax: int = -1
    q_argmin: np.ndarray = field(default_factory=lambda: np.full(0, np.nan))
    q_argmax: np.ndarray = field(default_factory=lambda: np.full(0, np.nan))
    edges: np.ndarray | None = None
    histogram: np.ndarray | None = None
    _sum: float = 0.0


@dataclass(frozen=True)
class SweepReduction:
    """The reductions of a sweep.

    Attributes:
        poses: Poses swept.
        valid: Valid poses (those reduced).
        kernel: The kernel used.
        passive_joints: Columns of ``q_argmin`` / ``q_argmax``.
        stats: Figures per quantity, in the order asked.
    """

    poses: int
    valid: int
    kernel: str
    passive_joints: tuple[str, ...]
    stats: dict[str, QuantityStats]

    def __getitem__(self, name: str) -> QuantityStats:
        return self.stats[name]


def sweep_reduce(
    robot: Robot,
    poses: Poses,
    *,
    quantities: Sequence[str] = DEFAULT_QUANTITIES,
    bins: Mapping[str, Sequence[float] | np.ndarray] | None = None,
    k: float | Sequence[float] = DEFAULT_K,
    c: float | Sequence[float] = DEFAULT_C,
    kernel: str = "auto",
    limits: bool = True,
    chunk_size: int | None = None,
    progress: Progress | None = None,
    max_poses: int | None = None,
    workers: int | None = None,
    notify: Notify | None = None,
) -> SweepReduction:
    """Min, max, mean, argmin/argmax and histograms of ``quantities`` over the valid poses.

    Args:
        robot: The robot.
        poses: (N, n) passive coordinates or a :class:`~upspu_pin.batch.grid.PoseGrid`
            (never materialised).
        quantities: CSV column names (:func:`upspu_pin.batch.export.columns`).
        bins: Histogram bin edges (increasing, at least 2) per quantity; the
            others get no histogram.
        k: As for :func:`upspu_pin.batch.poses.sweep`.
        c: Likewise.
        kernel: Likewise.
        limits: Likewise (which poses are valid).
        chunk_size: Likewise.
        progress: Likewise.
        max_poses: Likewise (the memory estimate counts no stored result).
        workers: Likewise.
        notify: Likewise.

    Raises:
        UnknownNameError: An unknown quantity (lists the valid names).
        ParameterError: Bad bin edges, or a histogram of a quantity not reduced;
            and as :func:`upspu_pin.batch.poses.sweep`.
    """
    stream = sweep_chunks(robot, poses, k=k, c=c, kernel=kernel, limits=limits,
                          chunk_size=chunk_size, progress=progress, max_poses=max_poses,
                          workers=workers, notify=notify)
    wanted = list(dict.fromkeys(quantities))
    units = _units(robot, wanted)
    edges = {name: _edges(name, value) for name, value in (bins or {}).items()}
    if set(edges) - set(wanted):
        extra = sorted(set(edges) - set(wanted))
        raise ParameterError("bins", ", ".join(extra), "histograms of quantities that are reduced")
    stats = {name: QuantityStats(name, units[name], edges=edges.get(name),
                                 histogram=np.zeros(len(edges[name]) - 1, dtype=np.int64)
                                 if name in edges else None)
             for name in wanted}
    start = valid_count = 0
    for chunk in stream:
        table = {name: values for name, _, values in columns(chunk) if name in stats}
        index = np.flatnonzero(chunk.valid)
        valid_count += len(index)
        if len(index):
            for name, figure in stats.items():
                _fold(figure, np.asarray(table[name], dtype=float)[index], index, start, chunk.q)
        start += len(chunk)
    for figure in stats.values():
        if valid_count:
            figure.mean = figure._sum / valid_count
        else:
            figure.q_argmin = figure.q_argmax = np.full(robot.n, np.nan)
    return SweepReduction(stream.count, valid_count, stream.kernel, robot.passive_joints, stats)


def _fold(figure: QuantityStats, values: np.ndarray, index: np.ndarray, start: int,
          q: np.ndarray) -> None:
    """Fold a chunk's valid ``values`` (at chunk rows ``index``) into ``figure``."""
    low, high = int(np.argmin(values)), int(np.argmax(values))
    if figure.argmin < 0 or values[low] < figure.min:
        figure.min, figure.argmin = float(values[low]), start + int(index[low])
        figure.q_argmin = q[index[low]].copy()
    if figure.argmax < 0 or values[high] > figure.max:
        figure.max, figure.argmax = float(values[high]), start + int(index[high])
        figure.q_argmax = q[index[high]].copy()
    figure._sum += float(values.sum())
    if figure.edges is not None and figure.histogram is not None:
        figure.histogram += np.histogram(values, bins=figure.edges)[0]


def _edges(name: str, value: Sequence[float] | np.ndarray) -> np.ndarray:
    edges = np.asarray(value, dtype=float).reshape(-1)
    if len(edges) < 2 or not np.isfinite(edges).all() or not (np.diff(edges) > 0).all():
        raise ParameterError(f"bins[{name!r}]", value, "at least 2 finite, increasing edges")
    return edges


def _units(robot: Robot, wanted: list[str]) -> dict[str, str]:
    """The unit of each quantity in ``wanted``, checking its name (a sweep of no pose names them all)."""
    from upspu_pin.batch.poses import sweep

    table = {name: unit for name, unit, _ in
             columns(sweep(robot, np.empty((0, robot.n)), kernel="numpy", workers=1))}
    for name in wanted:
        if name not in table:
            raise UnknownNameError("quantity", name, tuple(table))
    return {name: table[name] for name in wanted}
