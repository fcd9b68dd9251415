"""Batch work on a Dask cluster: tasks mapped onto a ``distributed.Client``, results in order.

:func:`map_ordered` is the one place that maps work onto a client: one task
per item, the outcomes gathered in item order (a failed task is an outcome,
not the end), progress reported after each. :func:`design_sweep
<upspu_pin.design.sweep.design_sweep>` sends its chunks of designs through
it, and so does the workspace sweep to a Zarr store:

:func:`write_zarr_on` writes the store of a :class:`ChunkStream` with the
cluster's workers. The client creates the store, empty, with its final
shapes, chunks and attributes (:func:`~upspu_pin.batch.writers.zarr_layout`,
the layout of the local writer), in a hidden folder beside the destination.
Each task gets a run of consecutive chunks of the sweep (the spans, with the
pose grid when the poses come from one, else the slice of the pose array),
computes them on its worker exactly as the local stream does
(:meth:`ChunkStream.chunk`, one thread) and writes their regions straight
into the store. The Zarr chunks are the chunks the tasks compute
(:meth:`ChunkStream.store_bounds`: a grid's blocks of whole rows, else the
sweep's chunks), so no two tasks write one. When every task has succeeded
the folder takes the destination's place
(:func:`~upspu_pin.batch.writers.staged_folder`: only a store of this writer,
or an empty folder, is replaced; a link is followed); so the store is the
one :func:`~upspu_pin.batch.writers.write_zarr_stream` writes locally, file
for file. When a task fails, the store is abandoned:
the tasks still running write nothing more, the client waits for them, the
folder is removed, the destination is left as it was and the task's error is
raised.

The store's folder must be visible to the workers at the same path (one
machine, or a shared filesystem).
"""

from __future__ import annotations

import contextlib
import logging
import os
from collections.abc import Callable, Generator, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

import numpy as np

from upspu_pin.batch.grid import PoseGrid
from upspu_pin.batch.pipeline import resolve_workers
from upspu_pin.batch.request import Progress, SweepRequest, request_of
from upspu_pin.batch.stream import ChunkStream, Poses, sweep_chunks
from upspu_pin.batch.writers import (
    ZARR_METADATA,
    WriteSummary,
    open_zarr_arrays,
    staged_folder,
    write_zarr_chunk,
    write_zarr_stream,
    zarr_layout,
    zarr_module,
)
from upspu_pin.description.robot import Robot
from upspu_pin.errors import MissingDependencyError, ParameterError

#: Poses per task by default: about 0.25 s of the numba kernel, 1 s of numpy's (3ups_pu).
TASK_POSES = 1 << 20

T = TypeVar("T")
R = TypeVar("R")


@dataclass(frozen=True)
class Outcome(Generic[R]):
    """What one task gave: its value, or the exception it raised (then ``value`` is None).

    Attributes:
        value: The task's return value.
        error: The exception (the task's own, or the client's for a lost worker).
    """

    value: R | None
    error: Exception | None = None


def check_client(client: Any, *, feature: str) -> None:
    """Refuse a ``client`` that is not a Dask client, before any work.

    Args:
        client: A ``distributed.Client`` (anything with ``map`` and ``gather``).
        feature: What needs it, for the message of a missing dependency.

    Raises:
        MissingDependencyError: dask.distributed is not installed (the ``dask`` extra).
        ParameterError: ``client`` lacks ``map`` or ``gather``.
    """
    try:
        import distributed  # noqa: F401
    except ImportError as exc:
        raise MissingDependencyError("distributed", "dask", feature) from exc
    if not (callable(getattr(client, "map", None)) and callable(getattr(client, "gather", None))):
        raise ParameterError("client", client, "a dask.distributed.Client (with map and gather), or None")


def map_ordered(
    client: Any,
    fn: Callable[..., R],
    items: Sequence[T],
    *,
    weights: Sequence[int] | None = None,
    progress: Progress | None = None,
    **options: Any,
) -> Generator[Outcome[R], None, None]:
    """``fn(item, **options)`` for every item, one task each on ``client``; outcomes in item order.

    Every task is submitted at once (``client.map``, ``pure=False``: each
    runs), then gathered in order. A task that fails gives an
    :class:`Outcome` with ``error`` set and the others are still gathered.
    After each outcome, ``progress(done, total)`` with ``done`` the sum of the
    ``weights`` (default 1 each) of the items so far. Closing the iterator
    early cancels the tasks not yet gathered.
    """
    sizes = list(weights) if weights is not None else [1] * len(items)
    total = sum(sizes)
    futures = client.map(fn, list(items), pure=False, **options)
    done = 0
    gathered = 0
    try:
        for future, size in zip(futures, sizes):
            try:
                outcome: Outcome[R] = Outcome(client.gather(future))
            except Exception as exc:  # the task's error, a lost worker...: keep the others
                outcome = Outcome(None, exc)
            gathered += 1
            done += size
            yield outcome
            if progress is not None:
                progress(done, total)
    finally:
        cancel = getattr(client, "cancel", None)
        if gathered < len(futures) and callable(cancel):
            cancel(futures[gathered:])


@contextlib.contextmanager
def connect(scheduler: str, *, workers: int | None = None) -> Iterator[Any]:
    """A client of the Dask scheduler at ``scheduler``, closed at the end of the block.

    Args:
        scheduler: A scheduler's address (``tcp://host:8786`` or ``host:8786``;
            other schemes such as ``tls://`` and ``ucx://`` are refused), or ``"local"``
            for a new ``distributed.LocalCluster`` on this machine, closed with
            the client.
        workers: With ``"local"``: worker processes of one thread each (None:
            every core).

    Raises:
        MissingDependencyError: dask.distributed is not installed (the ``dask`` extra).
        ParameterError: ``scheduler`` is not an address, or ``workers`` is not
            None or a whole number >= 1.
        OSError: The scheduler cannot be reached (distributed's message, after
            distributed's connect timeout, 30 s by default).
    """
    try:
        import distributed
    except ImportError as exc:
        raise MissingDependencyError("distributed", "dask", "a sweep on a Dask cluster") from exc
    if scheduler == "local":
        with distributed.LocalCluster(  # type: ignore[no-untyped-call]
            n_workers=resolve_workers(workers), threads_per_worker=1, dashboard_address=":0",
            silence_logs=logging.ERROR,
        ) as cluster, distributed.Client(cluster) as client:  # type: ignore[no-untyped-call]
            yield client
    else:
        scheme = scheduler.partition("://")[0] if "://" in scheduler else "tcp"
        if scheme.lower() != "tcp":  # tls needs certificates, ucx its own packages: neither is set up here
            raise ParameterError("scheduler", scheduler,
                                 f"a Dask scheduler's address tcp://host:port (or host:port) or 'local'; "
                                 f"the {scheme}:// scheme is not supported")
        try:
            client = distributed.Client(scheduler)  # type: ignore[no-untyped-call]
        except ValueError as exc:  # not an address (no port, an unknown protocol...)
            raise ParameterError("scheduler", scheduler,
                                 f"a Dask scheduler's address (tcp://host:8786) or 'local' ({exc})") from exc
        with client:
            yield client


def sweep_to_zarr(
    robot: Robot,
    poses: Poses,
    path: str | os.PathLike[str],
    request: SweepRequest | None = None,
    /,
    *,
    client: Any = None,
    chunks_per_task: int | None = None,
    **options: Any,
) -> WriteSummary:
    """Sweep ``poses`` into the Zarr store ``path``, here or on a Dask cluster: the same store.

    Args:
        robot: The robot.
        poses: (N, n) passive coordinates, or a :class:`PoseGrid` (never materialised).
        path: The store, a folder (by convention ``NAME.zarr``).
        client: A ``distributed.Client``: the chunks are computed and written
            by its workers (:func:`write_zarr_on`); None: in this process, on
            ``workers`` threads.
        chunks_per_task: Consecutive chunks per task with a client (None:
            about :data:`TASK_POSES` poses per task).
        request: The sweep's options (:class:`~upspu_pin.batch.request.SweepRequest`): on
            a cluster the kernel chosen here runs on the workers; ``chunk_size`` also bounds
            the Zarr chunks (a grid's: blocks of whole rows of at most that many poses);
            ``progress`` is called after each chunk (each task with a client); ``workers`` are
            threads here (each task runs on one thread).
        **options: Fields of the request to set or replace, by name.

    Returns:
        Counts over the poses written.

    Raises:
        ConfigurationError: Bad ``poses``.
        ParameterError: Bad options, or a ``client`` that is not a Dask client.
        UnknownNameError: Unknown kernel.
        MissingDependencyError: zarr (or, with a client, dask.distributed) not installed.
        SizeLimitError: More poses than the limit.
        OutputError: The store cannot be written.
    """
    if client is not None:
        check_client(client, feature="a sweep on a Dask cluster")
        _tasks_of(chunks_per_task, 1)
    zarr_module()
    stream = sweep_chunks(robot, poses, request_of(request, options))
    if client is None:
        return write_zarr_stream(stream, path)
    return write_zarr_on(client, stream, path, chunks_per_task=chunks_per_task)


def write_zarr_on(
    client: Any, stream: ChunkStream, path: str | os.PathLike[str], *, chunks_per_task: int | None = None
) -> WriteSummary:
    """Write the Zarr store of ``stream`` to ``path`` with the workers of ``client`` (see the module).

    The store equals the one :func:`~upspu_pin.batch.writers.write_zarr_stream`
    writes for the same stream. The stream's progress callback is called
    after each task, in order.

    Args:
        client: A ``distributed.Client``.
        stream: The sweep (its poses, options, kernel and chunk size).
        path: The store; its folder must be visible to the workers at the same path.
        chunks_per_task: Consecutive chunks of the sweep per task (None: about
            :data:`TASK_POSES` poses per task).

    Raises:
        ParameterError: A bad ``client`` or ``chunks_per_task``.
        MissingDependencyError: zarr or dask.distributed not installed.
        OutputError: The store cannot be written.
        Exception: The error of the first task that failed (the destination
            is then left as it was).
    """
    check_client(client, feature="a sweep on a Dask cluster")
    per_task = _tasks_of(chunks_per_task, stream.chunk_size)
    zarr = zarr_module()
    bounds = stream.store_bounds()
    parts = [_part(stream, tuple(bounds[i:i + per_task])) for i in range(0, len(bounds), per_task)]
    recipe = _Recipe.of(stream)
    summary = WriteSummary()
    with staged_folder(path) as tmp:
        zarr_layout(zarr.open_group(str(tmp), mode="w"), stream)
        store = os.fspath(tmp.resolve())
        failure: Exception | None = None
        outcomes = map_ordered(client, _write_part, parts, weights=[p.size for p in parts],
                               progress=stream.progress, recipe=recipe, store=store)
        try:
            for outcome in outcomes:
                if outcome.error is not None:
                    if failure is None:
                        failure = outcome.error
                        _abandon(store)  # the other tasks stop at their next chunk
                elif failure is None and outcome.value is not None:
                    summary.merge(outcome.value)
        except BaseException:
            _abandon(store)
            raise
        finally:
            outcomes.close()
        if failure is not None:
            raise failure
    return summary


def _tasks_of(chunks_per_task: int | None, chunk_size: int) -> int:
    """Chunks per task, checked (None: about :data:`TASK_POSES` poses)."""
    if chunks_per_task is None:
        return max(1, TASK_POSES // chunk_size)
    if isinstance(chunks_per_task, bool) or not isinstance(chunks_per_task, int) or chunks_per_task < 1:
        raise ParameterError("chunks_per_task", chunks_per_task, "None or a whole number >= 1")
    return chunks_per_task


def _abandon(store: str) -> None:
    """Mark the store abandoned: the tasks that have not written a chunk yet will not."""
    with contextlib.suppress(OSError):
        Path(store, ZARR_METADATA).unlink()


@dataclass(frozen=True)
class _Recipe:
    """What every task of one sweep shares: the robot and the checked options of the stream.

    The robot travels pickled (:meth:`Robot.__reduce__`: rebuilt on the worker
    from its model, the same geometry bit for bit).
    """

    robot: Robot
    request: SweepRequest

    @classmethod
    def of(cls, stream: ChunkStream) -> _Recipe:
        # The kernel chosen here, the chunks of the stream; no callbacks travel.
        request = stream.request.replace(kernel=stream.kernel, chunk_size=stream.chunk_size, workers=1,
                                         progress=None, notify=None)
        return cls(stream.robot, request)


@dataclass(frozen=True)
class _Part:
    """One task's work: consecutive chunks ``spans`` of the sweep, and their poses.

    Attributes:
        spans: ``(start, stop)`` of each chunk, in the sweep's pose numbering.
        rows: The sweep's pose grid, or the poses ``offset:`` of its array.
        offset: The sweep's index of ``rows[0]`` (0 for a grid).
    """

    spans: tuple[tuple[int, int], ...]
    rows: PoseGrid | np.ndarray
    offset: int

    @property
    def size(self) -> int:
        """Poses."""
        return self.spans[-1][1] - self.spans[0][0]


def _part(stream: ChunkStream, spans: tuple[tuple[int, int], ...]) -> _Part:
    grid = stream.grid
    if grid is not None:
        return _Part(spans, grid, 0)
    start, stop = spans[0][0], spans[-1][1]
    return _Part(spans, stream.poses(start, stop), start)


def _write_part(part: _Part, *, recipe: _Recipe, store: str) -> WriteSummary:
    """The task: compute the chunks of ``part`` on this worker and write them into ``store``."""
    robot = recipe.robot
    count = part.rows.size if isinstance(part.rows, PoseGrid) else part.rows.shape[0]
    stream = sweep_chunks(robot, part.rows, recipe.request,
                          max_poses=max(1, count))  # the client checked the size
    summary = WriteSummary()
    if _abandoned(store):
        return summary
    arrays = open_zarr_arrays(store)
    for start, stop in part.spans:
        if _abandoned(store):
            break
        chunk = stream.chunk(start - part.offset, stop - part.offset)
        write_zarr_chunk(arrays, start, chunk, blocks=stream.blocks)
        summary.add(chunk)
    return summary


def _abandoned(store: str) -> bool:
    """Whether the client abandoned the store (a task failed): write nothing more.

    A chunk being written when it does so still lands in the store's folder:
    the client waits for every task before it removes the folder.
    """
    return not Path(store, ZARR_METADATA).exists()
