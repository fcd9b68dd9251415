"""Scratch space that belongs to one caller: a per-thread pool of Pinocchio datas.

A :class:`Robot` (and each of its passive-leg chains) holds one Pinocchio
``Model``, built once and never changed, and hands out scratch space (a
``Data``, constraint datas, a configuration vector) through a pool. Each
thread has its own free list, and a nested call in the same thread gets a
second workspace rather than the one its caller is using, so no two
computations ever write into the same ``Data``. This is Pinocchio's rule:
the model is shared, the data belongs to one caller.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from types import TracebackType
from typing import Generic, TypeVar

T = TypeVar("T")


class WorkspacePool(Generic[T]):
    """Per-thread free lists of workspaces made by ``factory``.

    Use as ``with pool.acquire() as ws: ...``. A workspace is created the
    first time a thread needs one (about 30 µs for a Pinocchio ``Data``) and
    reused by that thread afterwards.
    """

    def __init__(self, factory: Callable[[], T]) -> None:
        self._factory = factory
        self._local = threading.local()

    def acquire(self) -> _Lease[T]:
        """A context manager that lends one workspace to the calling thread."""
        free: list[T] | None = getattr(self._local, "free", None)
        if free is None:
            free = []
            self._local.free = free
        return _Lease(free, self._factory)

    def __reduce__(self) -> tuple[object, ...]:
        # Scratch space is never shipped: a copy (pickle, Dask) gets a fresh pool.
        return (WorkspacePool, (self._factory,))


class _Lease(Generic[T]):
    """Takes a workspace from a thread's free list and gives it back on exit."""

    __slots__ = ("_factory", "_free", "_item")

    def __init__(self, free: list[T], factory: Callable[[], T]) -> None:
        self._free = free
        self._factory = factory

    def __enter__(self) -> T:
        self._item = self._free.pop() if self._free else self._factory()
        return self._item

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._free.append(self._item)
