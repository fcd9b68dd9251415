"""Streaming reductions of a sweep: min, max, mean, argmin/argmax, histograms, percentiles.

:func:`sweep_reduce` runs a sweep chunk by chunk
(:func:`upspu_pin.batch.stream.sweep_chunks`) and folds every chunk into
running figures over the valid poses, so that memory does not grow with the
number of poses: a design study over 10⁹ poses needs no file. Each worker
folds the chunk it computed into that chunk's figures (:func:`chunk_figures`:
numpy calls on the chunk's arrays, or with the numba kernel one compiled pass
a quantity, :mod:`upspu_pin.batch.fold_numba`, beside the kernel, not in the
consumer's thread between kernel calls); the consumer merges them in chunk order
(:func:`merge_figures`), so the figures are the same bits whatever ``workers`` is.
With another chunk size they are the same bits too, but the mean: it is the
running sum, in chunk order, of each chunk's sum, rounded by chunk. The quantities
are named as the CSV columns of :func:`upspu_pin.batch.export.columns`
(``kcm_C_trace``, ``kcm_C_diag_z``, ``sigma_min``, ``leg_length_1``,
``passive_pz``, ...). The figures equal the same reductions of the in-memory
sweep: min, max, argmin, argmax and the histogram counts exactly (the first
pose wins a tie, like :func:`numpy.argmin`), the mean to rounding.

Percentiles are exact (those of :func:`numpy.percentile`, linear method), by
selection over extra passes of the stream (:func:`select_ranks`): the first
pass gives the count, min and max; a pass then counts the values in
:data:`SELECT_BINS` bins of the interval holding a wanted rank and narrows it
to the bin holding that rank, until at most :data:`SELECT_LIMIT` values lie in
it; a last pass collects those and sorts them. Each extra pass recomputes the
sweep (typically one for up to :data:`SELECT_LIMIT` valid poses, two beyond,
a few more if values cluster), and memory stays bounded by
:data:`SELECT_LIMIT` values per wanted rank.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from upspu_pin.batch.export import columns
from upspu_pin.batch.request import SweepRequest, request_of
from upspu_pin.batch.result import SweepResult
from upspu_pin.batch.stream import Poses, sweep_chunks
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.stiffness import registry

#: Values of one narrowed interval that a selection pass collects and sorts (8 MB).
SELECT_LIMIT = 1 << 20
#: Bins of an interval that a counting pass of the selection splits it into.
SELECT_BINS = 4096
#: Counting passes after which the selection collects whatever the interval holds.
SELECT_MAX_PASSES = 12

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
        percentiles: Exact percentiles asked for, ``{p: value}`` with p in [0, 100]
            (:func:`numpy.percentile`, linear method; NaN when no pose is valid).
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
    percentiles: dict[float, float] = field(default_factory=dict)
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
    request: SweepRequest | None = None,
    /,
    *,
    quantities: Sequence[str] = DEFAULT_QUANTITIES,
    bins: Mapping[str, Sequence[float] | np.ndarray] | None = None,
    percentiles: Mapping[str, Sequence[float]] | None = None,
    **options: Any,
) -> SweepReduction:
    """Min, max, mean, argmin/argmax and histograms of ``quantities`` over the valid poses.

    Args:
        robot: The robot.
        poses: (N, n) passive coordinates or a :class:`~upspu_pin.batch.grid.PoseGrid`
            (never materialised).
        request: The sweep's options (:class:`~upspu_pin.batch.request.SweepRequest`);
            ``limits`` says which poses are valid, and the memory estimate counts no
            stored result. A quantity of a model the request lacks (``"ksm_C_trace"``)
            adds the model.
        quantities: CSV column names (:func:`upspu_pin.batch.export.columns`).
        bins: Histogram bin edges (increasing, at least 2) per quantity; the
            others get no histogram.
        percentiles: Percentiles (in [0, 100]) per quantity, exact; each
            quantity with some costs extra passes of the sweep (see above).
        **options: Fields of the request to set or replace, by name.

    Raises:
        UnknownNameError: An unknown quantity (lists the valid names).
        ParameterError: Bad bin edges or percentiles, or a histogram or
            percentiles of a quantity not reduced; and as :func:`upspu_pin.batch.poses.sweep`.
    """
    req = request_of(request, options)
    if isinstance(quantities, str):
        quantities = (quantities,)
    needed = [m.name for m in map(registry.quantity_model, quantities) if m is not None]
    req = req.replace(models=(*req.models, *needed)) if needed else req
    stream = sweep_chunks(robot, poses, req)
    wanted = list(dict.fromkeys(quantities))
    units = _units(robot, wanted, req)
    edges = {name: _edges(name, value) for name, value in (bins or {}).items()}
    if set(edges) - set(wanted):
        extra = sorted(set(edges) - set(wanted))
        raise ParameterError("bins", ", ".join(extra), "histograms of quantities that are reduced")
    levels = {name: _levels(name, value) for name, value in (percentiles or {}).items()}
    if set(levels) - set(wanted):
        extra = sorted(set(levels) - set(wanted))
        raise ParameterError("percentiles", ", ".join(extra),
                             "percentiles of quantities that are reduced")
    stats = {name: QuantityStats(name, units[name], edges=edges.get(name),
                                 histogram=np.zeros(len(edges[name]) - 1, dtype=np.int64)
                                 if name in edges else None)
             for name in wanted}
    fold = partial(chunk_figures, tuple(wanted), edges, compiled=stream.kernel == "numba")
    valid_count = 0
    for count, figures in stream.map_chunks(fold, keeps_chunk=False):  # figures are copies
        valid_count += count
        for name, part in figures.items():
            merge_figures(stats[name], part)
    for figure in stats.values():
        if valid_count:
            figure.mean = figure._sum / valid_count
        else:
            figure.q_argmin = figure.q_argmax = np.full(robot.n, np.nan)
    for name, wanted_levels in levels.items():
        figure = stats[name]
        if not valid_count:
            figure.percentiles = dict.fromkeys(wanted_levels, float("nan"))
            continue

        def passes(name: str = name) -> Iterator[np.ndarray]:
            again = sweep_chunks(robot, poses, req, progress=None, notify=None)
            return again.map_chunks(partial(_valid_values, name), keeps_chunk=False)

        figure.percentiles = exact_percentiles(passes, wanted_levels, valid_count,
                                               figure.min, figure.max)
    return SweepReduction(stream.count, valid_count, stream.kernel, robot.passive_joints, stats)


def exact_percentiles(passes: Callable[[], Iterator[np.ndarray]], levels: Sequence[float],
                      count: int, low: float, high: float) -> dict[float, float]:
    """:func:`numpy.percentile` (linear method) of values streamed by ``passes()``, exactly.

    Args:
        passes: Each call streams all ``count`` values again, in chunks.
        levels: Percentiles in [0, 100].
        count: Number of values (> 0).
        low: Their minimum.
        high: Their maximum.
    """
    positions = {p: (count - 1) * (p / 100.0) for p in levels}
    ranks = sorted({r for h in positions.values()
                    for r in (int(np.floor(h)), min(count - 1, int(np.floor(h)) + 1))})
    value = select_ranks(passes, ranks, count, low, high)
    result = {}
    for p, h in positions.items():
        below = int(np.floor(h))
        a, b, t = value[below], value[min(count - 1, below + 1)], h - below
        # numpy's _lerp, for the same rounding.
        result[p] = float(b - (b - a) * (1.0 - t) if t >= 0.5 else a + (b - a) * t)
    return result


def select_ranks(passes: Callable[[], Iterator[np.ndarray]], ranks: Sequence[int], count: int,
                 low: float, high: float) -> dict[int, float]:
    """The values of 0-based ``ranks`` in the sorted stream of ``passes()``, exactly.

    An interval is ``(lo, hi, closed)``: the values v with ``lo <= v < hi``
    (``<= hi`` if closed). Each pass either counts the values of every open
    interval in :data:`SELECT_BINS` bins (edges by :func:`numpy.linspace`,
    membership by :func:`numpy.searchsorted` against the same edges, so that a
    bin and the interval it becomes hold the same values), or, once an
    interval holds at most :data:`SELECT_LIMIT` values, collects and sorts them.
    """
    # Per interval: (below, size, ranks); below = values under lo.
    intervals: dict[tuple[float, float, bool], tuple[int, int, list[int]]] = {
        (low, high, True): (0, count, list(ranks))}
    found: dict[int, float] = {}
    for round_ in range(SELECT_MAX_PASSES + 1):
        if not intervals:
            break
        collect = {key for key, (_, size, _) in intervals.items()
                   if size <= SELECT_LIMIT or round_ == SELECT_MAX_PASSES or key[0] == key[1]}
        edges = {key: np.unique(np.linspace(key[0], key[1], SELECT_BINS + 1))
                 for key in intervals if key not in collect}
        counts = {key: np.zeros(len(e) - 1, dtype=np.int64) for key, e in edges.items()}
        kept: dict[tuple[float, float, bool], list[np.ndarray]] = {key: [] for key in collect}
        for values in passes():
            for key in intervals:
                lo, hi, closed = key
                inside = values[(values >= lo) & ((values <= hi) if closed else (values < hi))]
                if key in collect:
                    kept[key].append(inside)
                else:
                    index = np.searchsorted(edges[key], inside, side="right") - 1
                    np.minimum(index, len(edges[key]) - 2, out=index)  # hi itself: last bin
                    counts[key] += np.bincount(index, minlength=len(counts[key]))
        narrowed: dict[tuple[float, float, bool], tuple[int, int, list[int]]] = {}
        for key, (below, _, wanted) in intervals.items():
            if key in collect:
                ordered = np.sort(np.concatenate(kept[key]))
                for rank in wanted:
                    found[rank] = float(ordered[rank - below])
                continue
            cumulative = np.cumsum(counts[key])
            for rank in wanted:
                j = int(np.searchsorted(cumulative, rank - below, side="right"))
                e = edges[key]
                last = j == len(e) - 2
                sub = (float(e[j]), float(e[j + 1]), key[2] and last)
                start = below + (int(cumulative[j - 1]) if j else 0)
                entry = narrowed.setdefault(sub, (start, int(counts[key][j]), []))
                entry[2].append(rank)
        intervals = narrowed
    return found


@dataclass(frozen=True)
class ChunkFigures:
    """One chunk's figures of one quantity over its valid poses: what a worker folds it into.

    Attributes:
        low: Smallest value (the first of ties, as :func:`numpy.argmin`; NaN if one is NaN).
        low_at: Index in the sweep of its pose.
        q_low: (n,) that pose.
        high: Largest value (the first of ties).
        high_at: Index in the sweep of its pose.
        q_high: (n,) that pose.
        total: ``values.sum()``, the chunk's valid values in pose order (numpy's pairwise sum).
        histogram: Counts per bin of the quantity's edges, or None.
    """

    low: float
    low_at: int
    q_low: np.ndarray
    high: float
    high_at: int
    q_high: np.ndarray
    total: float
    histogram: np.ndarray | None


def chunk_figures(names: tuple[str, ...], edges: Mapping[str, np.ndarray], start: int,
                  chunk: SweepResult, *, compiled: bool = False) -> tuple[int, dict[str, ChunkFigures]]:
    """The valid poses of ``chunk`` (poses ``start:``), and the figures of each of ``names`` over them.

    Runs in the worker that computed the chunk (:meth:`ChunkStream.map_chunks`);
    :func:`merge_figures` folds the figures into the running ones, in chunk order.
    With ``compiled`` (numba installed), each quantity is folded by
    :func:`upspu_pin.batch.fold_numba.fold`, without the GIL: the same bits and counts.
    """
    index = np.flatnonzero(chunk.valid)
    if not len(index):
        return 0, {}
    table = {name: values for name, _, values in columns(chunk, only=names)}
    figures = {}
    for name in names:
        column = np.asarray(table[name], dtype=float)
        bins = edges.get(name)
        if compiled:
            edges_or_none = bins if bins is not None else _NO_EDGES
            added = np.zeros(max(len(edges_or_none) - 1, 0), dtype=np.int64)
            low, high, total = _compiled_fold()(column, index, edges_or_none, added)
            low_value, high_value = float(column[index[low]]), float(column[index[high]])
            counts = added if bins is not None else None
        else:
            values = column[index]
            low, high = int(np.argmin(values)), int(np.argmax(values))
            low_value, high_value, total = float(values[low]), float(values[high]), float(values.sum())
            counts = bin_counts(values, bins) if bins is not None else None
        figures[name] = ChunkFigures(
            low_value, start + int(index[low]), chunk.q[index[low]].copy(),
            high_value, start + int(index[high]), chunk.q[index[high]].copy(), float(total), counts)
    return len(index), figures


_NO_EDGES = np.empty(0)


def _compiled_fold() -> Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], tuple[int, int, float]]:
    from upspu_pin.batch.fold_numba import fold

    return fold  # type: ignore[no-any-return]


def merge_figures(figure: QuantityStats, part: ChunkFigures) -> None:
    """Fold the figures of the next chunk into ``figure`` (in chunk order: an earlier pose wins a tie).

    The sum is the running sum of the chunks' sums, in chunk order: the same
    additions, in the same order, whatever the number of workers.
    """
    if figure.argmin < 0 or part.low < figure.min:
        figure.min, figure.argmin, figure.q_argmin = part.low, part.low_at, part.q_low
    if figure.argmax < 0 or part.high > figure.max:
        figure.max, figure.argmax, figure.q_argmax = part.high, part.high_at, part.q_high
    figure._sum += part.total
    if part.histogram is not None and figure.histogram is not None:
        figure.histogram += part.histogram


def bin_counts(values: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """``numpy.histogram(values, bins=edges)[0]``, by a binary search of each value among the edges.

    The same counts: bin i holds ``edges[i] <= v < edges[i + 1]``, the last
    also ``v == edges[-1]``; values outside the edges (and NaN) are not counted.
    numpy's own sorts each block of values first, which took as long as the
    kernel computing them.
    """
    index = np.searchsorted(edges, values, side="right") - 1
    index[values == edges[-1]] = len(edges) - 2
    inside = (index >= 0) & (index < len(edges) - 1)
    return np.bincount(index[inside], minlength=len(edges) - 1)


def _valid_values(name: str, start: int, chunk: SweepResult) -> np.ndarray:
    """The values of quantity ``name`` at the valid poses of ``chunk`` (a percentile pass)."""
    table = {key: values for key, _, values in columns(chunk, only=(name,))}
    values: np.ndarray = np.asarray(table[name], dtype=float)[chunk.valid]
    return values


def _edges(name: str, value: Sequence[float] | np.ndarray) -> np.ndarray:
    edges = np.asarray(value, dtype=float).reshape(-1)
    if len(edges) < 2 or not np.isfinite(edges).all() or not (np.diff(edges) > 0).all():
        raise ParameterError(f"bins[{name!r}]", value, "at least 2 finite, increasing edges")
    return edges


def _levels(name: str, value: Sequence[float]) -> list[float]:
    levels = [float(p) for p in np.asarray(value, dtype=float).reshape(-1)]
    if not levels or not all(0.0 <= p <= 100.0 for p in levels):
        raise ParameterError(f"percentiles[{name!r}]", value, "numbers in [0, 100]")
    return levels


def _units(robot: Robot, wanted: list[str], request: SweepRequest) -> dict[str, str]:
    """The unit of each quantity in ``wanted``, checking its name (a sweep of no pose names them all)."""
    from upspu_pin.batch.poses import sweep

    empty = sweep(robot, np.empty((0, robot.n)), request, kernel="numpy", workers=1, progress=None,
                  notify=None)
    table = {name: unit for name, unit, _ in columns(empty)}
    for name in wanted:
        if name not in table:
            raise UnknownNameError("quantity", name, tuple(table))
    return {name: table[name] for name in wanted}
