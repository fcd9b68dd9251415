r"""The chunk pipeline of a sweep: kernel, validity masks and NaN masking of one chunk of poses.

A sweep is a sequence of chunks of poses; each chunk is independent of the
others (its own leg-vector buffer, its own slice of the outputs, or, in a
stream whose consumer keeps no chunk, the buffers of the one thread that
computes it, :class:`ChunkScratch`), so chunks can run in threads: the numba
kernel releases the GIL (``nogil=True``) and numpy's ufuncs release it on big
arrays. :func:`ordered_map` runs them on a
:class:`concurrent.futures.ThreadPoolExecutor` and hands the results back in
chunk order, with a bounded number of chunks in flight, so that progress is
reported in order and a streamed sweep holds only a few chunks at a time.

The chunk boundaries depend on the number of poses and the chunk size only
(:func:`upspu_pin.batch.poses.default_chunk`), never on the number of
workers, and every chunk is computed by the same code on the same inputs: the
results are the same bit for bit whatever ``workers`` is. (Each pose's values
do not depend on the chunks at all: the tests compare chunk sizes bit for bit.)
"""

from __future__ import annotations

import contextlib
import os
import threading
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from typing import NamedTuple, TypeVar

import numpy as np

from upspu_pin.batch.fallback import PerPoseModels
from upspu_pin.batch.geometry import Attachments, KernelGeometry, kernel_geometry
from upspu_pin.batch.kernels import Actuators, Kernel
from upspu_pin.batch.outputs import Outputs
from upspu_pin.batch.result import COMPUTED_FULL_KEYS
from upspu_pin.description.geometry import RobotGeometry
from upspu_pin.errors import ParameterError
from upspu_pin.kinematics.validity import u_limits_at

#: The model arrays that are NaN at an invalid pose, with COMPUTED_FULL_KEYS when the full
#: matrices are computed (the DSM's are the TSM's times sigma_sq_sum, so NaN there too).
_MODEL_KEYS = ("tsm_C_diag", "kcm_C_diag", "tsm_C_trace", "kcm_C_trace")

T = TypeVar("T")
R = TypeVar("R")


def resolve_workers(workers: int | None) -> int:
    """The number of threads: ``None`` is every core (:func:`os.cpu_count`).

    Raises:
        ParameterError: ``workers`` is not None or a whole number >= 1.
    """
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ParameterError("workers", workers, "None (every core) or a whole number >= 1")
    return workers


def chunk_bounds(count: int, step: int) -> list[tuple[int, int]]:
    """``(start, stop)`` of every chunk of ``step`` poses (the last may be shorter)."""
    return [(start, min(count, start + step)) for start in range(0, count, step)]


def even_bounds(count: int, step: int) -> list[tuple[int, int]]:
    """As many chunks as :func:`chunk_bounds`, of sizes that differ by one pose at most.

    For the in-memory sweep, whose chunks need not line up with a file's:
    20 000 poses in chunks of 16 384 become two of 10 000, which two threads
    finish in about half the time of the 16 384 (the 3 616 left over kept the
    second thread idle).
    """
    parts = -(-count // step)
    size, extra = divmod(count, parts) if parts else (0, 0)
    stops = [(i + 1) * size + min(i + 1, extra) for i in range(parts)]
    return list(zip([0, *stops[:-1]], stops))


class _SharedPool:
    """The sweeps' worker threads, started once and shared by every sweep of the process.

    Starting threads costs about 0.5 ms each, which a small sweep notices. A
    task that itself maps (a sweep run from a sweep's worker) runs its map
    serially, so the pool never waits on itself. After a fork the child starts
    a pool of its own.
    """

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._pool: ThreadPoolExecutor | None = None
        self._size = 0
        self._local = threading.local()

    def _mark(self) -> None:
        self._local.worker = True

    def inside(self) -> bool:
        """Whether the calling thread is one of the pool's."""
        return bool(getattr(self._local, "worker", False))

    def get(self, workers: int) -> ThreadPoolExecutor:
        """The pool, with at least ``workers`` threads."""
        with self._lock:
            if self._pool is None or self._size < workers:
                old = self._pool
                self._pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="upspu-sweep",
                                                initializer=self._mark)
                self._size = workers
                if old is not None:
                    old.shutdown(wait=False)
            return self._pool

    def reset(self) -> None:
        """Forget the pool (in a forked child, whose copy has no threads)."""
        self._lock = threading.Lock()
        self._pool, self._size = None, 0


_POOL = _SharedPool()
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_POOL.reset)


def ordered_map(
    fn: Callable[[T], R], items: Iterable[T], *, workers: int, ahead: int | None = None
) -> Iterator[R]:
    """``map(fn, items)`` on ``workers`` threads, results in order, at most ``ahead`` in flight.

    With one worker, or when called from one of the sweeps' own worker
    threads, it is the plain serial ``map`` (no thread). ``ahead`` (default
    ``2 * workers``) bounds the results computed but not yet consumed, hence
    the memory of a streamed sweep.
    """
    if workers <= 1 or _POOL.inside():
        yield from map(fn, items)
        return
    limit = ahead if ahead is not None else 2 * workers
    pool = _POOL.get(workers)
    pending: deque[Future[R]] = deque()
    try:
        for item in items:
            pending.append(pool.submit(fn, item))
            if len(pending) >= limit:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
    finally:
        for future in pending:
            future.cancel()
        for future in pending:  # those already running: wait, so no chunk outlives the map
            if not future.cancelled():
                with contextlib.suppress(Exception):
                    future.result()


class Buffers(NamedTuple):
    """The arrays one chunk (or a whole sweep) is computed into.

    Attributes:
        out: What the kernel writes (:class:`~upspu_pin.batch.outputs.Outputs`).
        extra: The models computed per pose, by key (:mod:`upspu_pin.batch.fallback`).
    """

    out: Outputs
    extra: dict[str, np.ndarray]

    def rows(self, start: int, stop: int) -> Buffers:
        """Views of the poses ``start:stop``."""
        return Buffers(self.out.rows(start, stop), {key: a[start:stop] for key, a in self.extra.items()})


class ChunkScratch(NamedTuple):
    """One thread's buffers for chunk after chunk of a stream whose consumer keeps no chunk.

    Reusing them saves, per chunk, the allocation of every output array and
    the first touch of its pages, which hold the GIL or the process's memory
    map: what kept two workers from twice the speed of one.

    Attributes:
        q: (B, n) the poses of a chunk of a grid.
        buffers: (B rows) the outputs.
        vectors: (B, m, 3) the leg vectors of :meth:`Pipeline.fill`.
        near: (B,) its flags.
    """

    q: np.ndarray
    buffers: Buffers
    vectors: np.ndarray
    near: np.ndarray


@dataclass(frozen=True)
class Pipeline:
    """What every chunk of one sweep shares (read only): geometry, kernel, actuators, options.

    Attributes:
        geometry: The robot's geometry (for the validity rule).
        packed: The same, packed for the kernels.
        actuators: The legs' actuators.
        evaluate: The kernel.
        kernel: Its name, ``"numba"`` or ``"numpy"``.
        full: Whether the full matrices are computed.
        limits: Whether the limit masks make a pose invalid (else only ``singular`` does).
        per_pose: The models computed per pose, or None.
    """

    geometry: RobotGeometry
    packed: KernelGeometry
    actuators: Actuators
    evaluate: Kernel
    kernel: str
    full: bool
    limits: bool
    per_pose: PerPoseModels | None = None

    @classmethod
    def create(cls, geometry: RobotGeometry, actuators: Actuators, kernel: str, evaluate: Kernel,
               *, full: bool, limits: bool, per_pose: PerPoseModels | None = None) -> Pipeline:
        """The pipeline of a sweep of the robot of ``geometry``."""
        packed = kernel_geometry(geometry)
        return cls(geometry, packed, actuators, evaluate, kernel, full, limits, per_pose)

    @property
    def n(self) -> int:
        """Passive joints."""
        return self.packed.n

    @property
    def m(self) -> int:
        """Legs."""
        return self.packed.m

    def allocate(self, count: int) -> Buffers:
        """Empty outputs (and masks) for ``count`` poses."""
        extra = self.per_pose.allocate(count) if self.per_pose is not None else {}
        return Buffers(Outputs.allocate(count, self.n, self.m, full=self.full), extra)

    def scratch(self, count: int) -> ChunkScratch:
        """Every buffer a chunk of up to ``count`` poses is computed in, for one thread to reuse."""
        return ChunkScratch(np.empty((count, self.n)), self.allocate(count), np.empty((count, self.m, 3)),
                            np.empty(count, dtype=bool))

    def fill(self, q: np.ndarray, buffers: Buffers, *, scratch: ChunkScratch | None = None,
             attachments: Attachments | None = None) -> None:
        """Compute one chunk of poses ``q`` (B, n) into ``buffers`` (B rows).

        The kernel (values, and the validity rule's screen), then part 3 of
        the rule at the poses the screen leaves open, then NaN at the invalid
        poses, then the models computed per pose at the valid ones. Every
        value of ``buffers`` is written, whatever it held before. The leg
        vectors and flags live in buffers of this call, or in ``scratch``,
        one thread's own (:meth:`scratch`): no scratch is shared between threads.

        ``attachments`` (B poses, :class:`~upspu_pin.batch.geometry.Attachments`)
        moves the legs' attachments pose by pose, for many designs of this
        robot in one chunk (:mod:`upspu_pin.batch.attached`); the numpy kernel only.
        """
        packed, frames = self.packed, None
        if attachments is not None:
            if self.kernel != "numpy" or self.per_pose is not None:
                raise ParameterError("attachments", f"per pose, with the {self.kernel} kernel",
                                     "the numpy kernel and no model computed per pose")
            packed = packed._replace(base_points=attachments.base_points,
                                     socket_points=attachments.socket_points)
            frames = attachments.u_frames
        out = buffers.out
        count = q.shape[0]
        if scratch is None:
            vectors = np.empty((count, self.m, 3))  # written at the u_near poses (those read)
            near = np.empty(count, dtype=bool)
        else:
            vectors, near = scratch.vectors[:count], scratch.near[:count]
        self.evaluate(packed, q, self.actuators, out, vectors, near)
        out.outside_u_limits[:] = u_limits_at(self.geometry, vectors, out.leg_lengths, near, u_frames=frames)
        invalid = out.singular.copy()
        if self.limits:
            invalid |= out.outside_joint_limits
            invalid |= out.outside_strokes
            invalid |= out.outside_u_limits
        if invalid.any():
            keys = _MODEL_KEYS + (COMPUTED_FULL_KEYS if self.full else ())
            for key in keys:
                getattr(out, key)[invalid] = np.nan
        if self.per_pose is not None:
            self.per_pose.fill(q, buffers.extra, invalid)
