"""A sweep as a stream of chunks: results computed, handed over and dropped one chunk at a time.

:func:`sweep_chunks` is :func:`upspu_pin.batch.poses.sweep` without the
result arrays of all N poses: it yields one :class:`SweepResult` per chunk, in
pose order, and holds only the chunks in flight (a few per worker). The poses
come from an (N, n) array or, without ever materialising it, from a
:class:`~upspu_pin.batch.grid.PoseGrid`. Writers
(:mod:`upspu_pin.batch.writers`) and reductions
(:mod:`upspu_pin.batch.reduce`) consume it, so their peak memory does not
grow with N. The chunks are those of the in-memory sweep, computed by the same
pipeline: concatenated, they are its arrays bit for bit.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from upspu_pin.batch import budget
from upspu_pin.batch.grid import GridBlocks, PoseGrid, check_grid
from upspu_pin.batch.kernels import numba_available
from upspu_pin.batch.pipeline import ChunkScratch, Pipeline, chunk_bounds, ordered_map, resolve_workers
from upspu_pin.batch.poses import assemble, checked_poses, prepare
from upspu_pin.batch.request import Progress, SweepRequest, request_of
from upspu_pin.batch.result import SweepResult
from upspu_pin.description.robot import Robot
from upspu_pin.errors import format_seconds

Poses = PoseGrid | Sequence[Sequence[float]] | np.ndarray
R = TypeVar("R")


@dataclass(frozen=True)
class ChunkStream:
    """The chunks of one sweep, to iterate once.

    Attributes:
        robot: The robot.
        count: Poses in all.
        pipeline: The chunk pipeline (kernel, actuators, options).
        chunk_size: Poses per chunk.
        workers: Threads.
        request: The request it was made from.
    """

    robot: Robot
    count: int
    pipeline: Pipeline
    chunk_size: int
    workers: int
    request: SweepRequest
    _rows: PoseGrid | np.ndarray
    _progress: Progress | None

    @property
    def kernel(self) -> str:
        """The kernel, ``"numba"`` or ``"numpy"``."""
        return self.pipeline.kernel

    @property
    def grid(self) -> PoseGrid | None:
        """The pose grid the poses come from, or None (an array of poses)."""
        return self._rows if isinstance(self._rows, PoseGrid) else None

    @property
    def progress(self) -> Progress | None:
        """The progress callback, ``progress(done, total)``, or None."""
        return self._progress

    def poses(self, start: int, stop: int) -> np.ndarray:
        """The poses ``start:stop``."""
        if isinstance(self._rows, PoseGrid):
            return self._rows.rows(start, stop)
        return self._rows[start:stop]

    def chunk(self, start: int, stop: int) -> SweepResult:
        """The results at the poses ``start:stop``, computed now (in the calling thread).

        With ``start:stop`` one of the stream's chunks
        (``chunk_bounds(count, chunk_size)``), it is that chunk bit for bit:
        this is how :meth:`__iter__` computes each one.
        """
        return self._computed(start, stop, None)

    def _computed(self, start: int, stop: int, scratch: ChunkScratch | None) -> SweepResult:
        """The chunk ``start:stop``, in new arrays or in the first rows of ``scratch``."""
        if scratch is None:
            q = self.poses(start, stop)
            out = self.pipeline.allocate(stop - start)
            self.pipeline.fill(q, out)
        else:
            if not isinstance(self._rows, PoseGrid):
                q = self._rows[start:stop]
            elif self.kernel == "numba":  # numba is loaded: the rows without the GIL, the same bits
                from upspu_pin.batch.grid_numba import rows_into

                q = rows_into(self._rows, start, stop, scratch.q)
            else:
                q = self._rows.rows(start, stop, out=scratch.q)
            out = scratch.buffers.rows(0, stop - start)
            self.pipeline.fill(q, out, scratch=scratch)
        return assemble(self.robot, self.pipeline, q, out)

    @property
    def blocks(self) -> GridBlocks | None:
        """For a grid, its blocks of whole rows of at most ``chunk_size`` poses; else None."""
        grid = self.grid
        return GridBlocks.of(grid.shape, self.chunk_size) if grid is not None else None

    def store_bounds(self) -> list[tuple[int, int]]:
        """The chunks of a labelled store (a Zarr store): ``(start, stop)`` of each, in pose order.

        For a grid, the blocks of :attr:`blocks` (each a box of the grid, one
        chunk of the store's arrays); for an array of poses, the stream's own chunks.
        """
        blocks = self.blocks
        return blocks.bounds() if blocks is not None else chunk_bounds(self.count, self.chunk_size)

    def __iter__(self) -> Iterator[SweepResult]:
        """The chunks in pose order; progress is reported after each."""
        return self.spans(chunk_bounds(self.count, self.chunk_size))

    def spans(self, bounds: list[tuple[int, int]]) -> Iterator[SweepResult]:
        """The results at the poses of each ``(start, stop)`` of ``bounds``, in order; progress after each."""
        return self.map_chunks(_chunk_itself, bounds)

    def map_chunks(self, fn: Callable[[int, SweepResult], R],
                   bounds: list[tuple[int, int]] | None = None, *,
                   keeps_chunk: bool = True) -> Generator[R, None, None]:
        """``fn(start, chunk)`` of each chunk, in order, each computed by the worker that computed the chunk.

        The per-chunk work of a consumer (a reduction's partial figures, a
        writer's bytes) then runs in the worker threads, beside the kernel,
        instead of in the consumer's thread between kernel calls; the
        consumer only merges what ``fn`` returned, in chunk order. Progress is
        reported after each result is handed over. ``fn`` runs on several
        threads at once: it must only read the chunk and write what it returns.

        Args:
            fn: Called as ``fn(start, chunk)``, ``start`` the index of the chunk's first pose.
            bounds: ``(start, stop)`` of each chunk (default: the stream's own chunks,
                ``chunk_bounds(count, chunk_size)``).
            keeps_chunk: Whether what ``fn`` returns may hold the chunk's arrays (or views
                of them). False: it holds copies only, and each worker then computes
                chunk after chunk into the same buffers of its own
                (:class:`~upspu_pin.batch.pipeline.ChunkScratch`), the same bits.
        """
        spans = bounds if bounds is not None else chunk_bounds(self.count, self.chunk_size)
        if keeps_chunk:
            results = ordered_map(lambda span: fn(span[0], self.chunk(*span)), spans,
                                  workers=self.workers)
        else:
            size = max((stop - start for start, stop in spans), default=0)
            local = threading.local()  # this map's buffers, one set per worker thread

            def reusing(span: tuple[int, int]) -> R:
                scratch = getattr(local, "scratch", None)
                if scratch is None:
                    scratch = local.scratch = self.pipeline.scratch(size)
                return fn(span[0], self._computed(*span, scratch))

            results = ordered_map(reusing, spans, workers=self.workers)
        for (_, stop), result in zip(spans, results):
            yield result
            if self._progress is not None:
                self._progress(stop, self.count)


def _chunk_itself(start: int, chunk: SweepResult) -> SweepResult:
    return chunk


def sweep_chunks(
    robot: Robot,
    poses: Poses,
    request: SweepRequest | None = None,
    /,
    **options: Any,
) -> ChunkStream:
    """The sweep of ``poses`` as a stream of chunks (see :func:`upspu_pin.batch.poses.sweep`).

    Everything is checked here, before any chunk is computed; the size guard
    (:func:`upspu_pin.batch.budget.check_poses`) counts the results as not
    held (``stored=False``).

    Args:
        robot: The robot.
        poses: (N, n) passive coordinates, or a :class:`PoseGrid` (never materialised).
        request: The options (:class:`~upspu_pin.batch.request.SweepRequest`); its
            ``progress`` is called after each chunk is handed over.
        **options: Fields of the request to set or replace, by name.

    Raises:
        ConfigurationError: ``poses`` is not an (N, n) array of finite numbers
            (or a grid of another robot's axes).
        ParameterError: Bad ``k``, ``c``, ``chunk_size`` or ``workers``.
        UnknownNameError: Unknown kernel, model or option.
        MissingDependencyError: ``kernel="numba"`` without numba installed.
        SizeLimitError: More poses than the limit.
    """
    req = request_of(request, options)
    rows: PoseGrid | np.ndarray
    if isinstance(poses, PoseGrid):
        check_grid(robot, poses)
        rows, count = poses, poses.size
    else:
        rows = checked_poses(robot, poses)
        count = rows.shape[0]
    budget.check_poses(count, n=robot.n, m=robot.m, full=req.full, max_poses=req.max_poses,
                       stored=False, kernel=req.kernel)
    pipe, step = prepare(robot, count, req)
    if req.notify is not None and req.kernel == "auto":
        hint = fast_hint(robot, count, pipe.kernel)
        if hint:
            req.notify(hint)
    threads = min(resolve_workers(req.workers), max(1, -(-count // step)))
    return ChunkStream(robot, count, pipe, step, threads, req, rows, req.progress)


#: From this many poses, a sweep that runs numpy because numba is missing says what numba would gain.
FAST_HINT_POSES = 1_000_000


def fast_hint(robot: Robot, count: int, kernel: str) -> str:
    """The line saying that the ``fast`` extra would speed up this sweep, or ``""``.

    Said when ``kernel`` is numpy for :data:`FAST_HINT_POSES` poses or more
    because numba is not installed; the times are the size guard's estimates
    (:func:`upspu_pin.batch.budget.seconds_per_pose`).
    """
    if kernel != "numpy" or count < FAST_HINT_POSES or numba_available():
        return ""
    numpy_s = budget.seconds_per_pose("numpy", n=robot.n, m=robot.m)
    numba_s = budget.seconds_per_pose("numba", n=robot.n, m=robot.m)
    return (f"numba is not installed, so the numpy kernel computes these {count:,} poses "
            f"(about {format_seconds(count * numpy_s)} on one core); pip install "
            f"'upspu-pin[fast]' would make it about {numpy_s / numba_s:.0f}x faster")
