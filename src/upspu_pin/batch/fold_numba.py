"""A reduction's per-chunk fold in compiled code (numba, the ``fast`` extra), without the GIL.

:func:`upspu_pin.batch.reduce.chunk_figures` folds each chunk of a streamed
reduction into the figures of each quantity over the chunk's valid poses:
the smallest and largest values with their first positions, and their sum.
In numpy that is a gather, an argmin, an argmax, a sum and perhaps a
histogram a quantity, calls
that hold the GIL long enough that two workers reduced at 1.2x one (the
stream alone, without the fold, at 1.6x, 2·10⁶ poses of 3ups_pu). :func:`fold`
does it in one compiled pass with the GIL released, and gives the same bits:

* the positions are :func:`numpy.argmin`'s and :func:`numpy.argmax`'s (the
  first of ties; the first NaN if there is one);
* the sum is ``values.sum()`` of the gathered values: numpy's pairwise
  summation (blocks of up to 128 values in eight accumulators, halved at
  multiples of 8 above that; ``0.0 +`` the pairwise sum, as numpy's add
  reduction starts from its identity), which ``tests/test_reduce.py``
  compares bit for bit with numpy on random arrays of every size class;
* the histogram is :func:`upspu_pin.batch.reduce.bin_counts`'s (a binary
  search of each value among the edges: comparisons only, the same counts).

Importing this module raises ImportError when numba is not installed.
"""

from __future__ import annotations

import numba
import numpy as np

#: numpy's block of pairwise summation (``PW_BLOCKSIZE``).
PAIRWISE_BLOCK = 128


@numba.njit(cache=True, nogil=True, error_model="numpy")
def _block_sum(a: np.ndarray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """The sum of a block of ``n <= PAIRWISE_BLOCK`` values ``a[lo:lo + n]``."""
    if n < 8:
        res = 0.0
        for i in range(lo, lo + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    whole = n - n % 8
    while i < whole:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res  # type: ignore[no-any-return]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def pairwise_sum(a: np.ndarray, lo: int, n: int) -> float:  # pragma: no cover - compiled
    """The pairwise sum of ``a[lo:lo + n]``: numpy's ``pairwise_sum_DOUBLE``, without recursion.

    numpy splits ``n > PAIRWISE_BLOCK`` values at ``half = n // 2`` rounded down
    to a multiple of 8 and adds the sums of the two halves; this walks the same
    tree with a stack (numba's cache cannot load a recursive function: it crashed
    the process), so every addition has the same operands.
    """
    if n <= PAIRWISE_BLOCK:
        return _block_sum(a, lo, n)
    los = np.empty(64, np.int64)
    ns = np.empty(64, np.int64)
    stage = np.zeros(64, np.int64)  # 0 new, 1 left half being summed, 2 right half
    left = np.empty(64)
    top = 0
    los[0], ns[0] = lo, n
    while True:
        if ns[top] <= PAIRWISE_BLOCK:
            value = _block_sum(a, los[top], ns[top])
            top -= 1
            while top >= 0 and stage[top] == 2:  # a right half: add it to its left one
                value = left[top] + value
                top -= 1
            if top < 0:
                return value
            left[top] = value  # a left half: now the right one
            stage[top] = 2
            half = ns[top] // 2
            half -= half % 8
            los[top + 1], ns[top + 1], stage[top + 1] = los[top] + half, ns[top] - half, 0
            top += 1
        else:
            half = ns[top] // 2
            half -= half % 8
            stage[top] = 1
            los[top + 1], ns[top + 1], stage[top + 1] = los[top], half, 0
            top += 1


@numba.njit(cache=True, nogil=True, error_model="numpy")
def fold(column: np.ndarray, index: np.ndarray, edges: np.ndarray,
         counts: np.ndarray) -> tuple[int, int, float]:  # pragma: no cover - compiled
    """``(argmin, argmax, sum)`` of ``values = column[index]``, as numpy computes them, and its histogram.

    Args:
        column: (B,) float64 values of one quantity over a chunk (any stride).
        index: (V,) int64 positions of the valid poses, increasing, V >= 1.
        edges: (E,) increasing bin edges, or none (E = 0: no histogram).
        counts: (E - 1,) int64, zeros: the counts of :func:`~upspu_pin.batch.reduce.bin_counts`
            are added to it (bin i holds ``edges[i] <= v < edges[i + 1]``, the last also
            ``v == edges[-1]``; values outside and NaN are not counted).

    Returns:
        The positions in ``values`` of its first smallest and first largest
        value (both the first NaN, if any), and ``values.sum()``.
    """
    count = index.shape[0]
    values = np.empty(count)
    low = 0
    high = 0
    nan_at = -1
    bins = edges.shape[0] - 1
    for i in range(count):
        v = column[index[i]]
        values[i] = v
        if nan_at < 0:
            if v != v:
                nan_at = i
            else:
                if v < values[low]:
                    low = i
                if v > values[high]:
                    high = i
        if bins > 0 and edges[0] <= v <= edges[bins]:
            lo, hi = 0, bins  # the last edge <= v: edges[lo] <= v < edges[hi]
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if edges[mid] <= v:
                    lo = mid
                else:
                    hi = mid
            counts[lo] += 1
    if nan_at >= 0:
        low = nan_at
        high = nan_at
    return low, high, 0.0 + pairwise_sum(values, 0, count)


def compile_fold() -> None:
    """Compile :func:`fold` (or load it from numba's cache) for both layouts of a column."""
    index, edges, counts = np.zeros(1, dtype=np.int64), np.arange(3.0), np.zeros(2, dtype=np.int64)
    fold(np.zeros(2), index, edges, counts)  # a contiguous column (a trace)
    fold(np.zeros((2, 2))[:, 0], index, edges, counts)  # a strided one (a column of a diagonal)
