"""Scratch space that belongs to one caller: a per-thread pool of Pinocchio datas.

A :class:`Robot` (and each of its passive-leg chains) holds one Pinocchio
``Model``, built once and never changed, and hands out scratch space (a
``Data``, constraint datas, a configuration vector) through a pool. Each
thread has its own free list, and a nested call in the same thread gets a
second scratch space rather than the one its caller is using, so no two
computations ever write into the same ``Data``. This is Pinocchio's rule:
the model is shared, the data belongs to one caller.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from types import TracebackType
from typing import Generic, TypeVar

T = TypeVar("T")


class ScratchPool(Generic[T]):
    """Per-thread free lists of scratch spaces made by ``factory``.

    Use as ``with pool.acquire() as ws: ...``, one ``with`` per
    ``acquire()``. A scratch space is created the first time a thread needs one
    (about 30 µs for a Pinocchio ``Data``) and reused by that thread
    afterwards. The free list holds leases (a scratch space and the list it
    returns to), so lending one costs a pop and an append, with no allocation.
    """

    def __init__(self, factory: Callable[[], T]) -> None:
        self._factory = factory
        self._local = threading.local()

    def acquire(self) -> _Lease[T]:
        """A context manager that lends one scratch space to the calling thread.

        The scratch space is this lease's alone from here until its ``with``
        block exits (then the thread's next ``acquire`` may lend it again).
        """
        try:
            free: list[_Lease[T]] = self._local.free
        except AttributeError:
            free = self._local.free = []
        lease = free.pop() if free else _Lease(self._factory(), free)
        lease._ready = True
        return lease

    def __reduce__(self) -> tuple[object, ...]:
        # Scratch space is never shipped: a copy (pickle, Dask) gets a fresh pool.
        return (ScratchPool, (self._factory,))


class _Lease(Generic[T]):
    """One scratch space and the free list of the thread it belongs to; back on that list on exit."""

    __slots__ = ("_free", "_item", "_ready")  # _ready: acquired and not yet entered

    def __init__(self, item: T, free: list[_Lease[T]]) -> None:
        self._item = item
        self._free = free
        self._ready = False

    def __enter__(self) -> T:
        if not self._ready:
            raise RuntimeError("a scratch lease is entered once, right after pool.acquire()")
        self._ready = False  # the with block owns it now; entering again is refused
        return self._item

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._free.append(self)
