"""A pose grid's rows in compiled code (numba, the ``fast`` extra), without the GIL.

A stream over a :class:`~upspu_pin.batch.grid.PoseGrid` computes each chunk's
poses from the grid's axes (:meth:`PoseGrid.rows`: a few numpy calls per axis,
some 100 µs a chunk of 16 384 poses of 3ups_pu, holding the GIL for much of
it, beside a kernel of some 800 µs). With the numba kernel, the stream writes
them here instead (:func:`rows_into`): one pass that steps the grid's index
like an odometer, the last axis fastest, with the GIL released. The values
are copies of the axes' values, so the rows are the same bits.

Importing this module raises ImportError when numba is not installed.
"""

from __future__ import annotations

import numba
import numpy as np

from upspu_pin.batch.grid import PoseGrid


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _rows(flat: np.ndarray, offsets: np.ndarray, lengths: np.ndarray, start: int,
          out: np.ndarray) -> None:  # pragma: no cover - compiled
    """Write the grid's poses ``start:start + len(out)`` into ``out`` (the axes' values back to back)."""
    n = lengths.shape[0]
    digit = np.empty(n, np.int64)
    rest = start
    for j in range(n - 1, -1, -1):
        digit[j] = rest % lengths[j]
        rest //= lengths[j]
    for i in range(out.shape[0]):
        for j in range(n):
            out[i, j] = flat[offsets[j] + digit[j]]
        j = n - 1
        while j >= 0:
            digit[j] += 1
            if digit[j] < lengths[j]:
                break
            digit[j] = 0
            j -= 1


def rows_into(grid: PoseGrid, start: int, stop: int, out: np.ndarray) -> np.ndarray:
    """``grid.rows(start, stop, out=out)``, computed without the GIL: the same rows, bit for bit.

    Args:
        grid: The grid.
        start: The first pose.
        stop: One past the last.
        out: A C-contiguous float array of at least ``stop - start`` rows and n columns.

    Raises:
        ParameterError: ``out`` is too small (as :meth:`PoseGrid.rows`).
    """
    rows = grid.row_buffer(start, stop, out)
    if not (len(rows) and rows.flags.c_contiguous):
        return grid.rows(start, stop, out=out)
    _rows(*_packed(grid), start, rows)
    return rows


def _packed(grid: PoseGrid) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lengths = np.array([len(v) for v in grid.values], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    return np.concatenate([np.asarray(v, dtype=float) for v in grid.values]), offsets, lengths


def compile_rows() -> None:
    """Compile :func:`_rows` (or load it from numba's cache)."""
    _rows(np.zeros(2), np.zeros(1, np.int64), np.full(1, 2, np.int64), 0, np.zeros((1, 1)))
