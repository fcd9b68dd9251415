"""The output buffers that a batch kernel fills, one chunk of poses at a time."""

# The array names (tsm_C_diag, kcm_C, ...) are the public keys of the sweep results.
# ruff: noqa: N815

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

#: Arrays of at least this many bytes start on a :data:`_PAGE` boundary (see :func:`empty`).
BIG_ARRAY = 1 << 20
#: A huge page of x86-64 and arm64 Linux (2 MiB).
_PAGE = 1 << 21


def empty(shape: tuple[int, ...], dtype: type | np.dtype = float) -> np.ndarray:
    """``np.empty(shape, dtype)``, on huge-page boundaries when it is big (:data:`BIG_ARRAY`).

    A sweep writes its output arrays into fresh memory, and each first touch
    of a 4 KiB page is a page fault. numpy asks Linux for transparent huge
    pages (``madvise``) for allocations of 4 MiB or more, but only the 2 MiB
    aligned middle of an allocation can get them: of the outputs of 10⁶
    poses of 3ups_pu allocated one by one, 6191 pages faulted one by one
    (measured, ``ru_minflt``); aligned, 1073. So a big array is a view,
    starting on a 2 MiB boundary, into its own buffer 4 MiB longer (address
    space only: the pages it never touches cost nothing); it keeps only its
    own buffer alive.
    """
    dt = np.dtype(dtype)
    nbytes = math.prod(shape) * dt.itemsize  # (np.prod takes 3-5 us, 15 arrays a chunk)
    if nbytes < BIG_ARRAY:
        return np.empty(shape, dtype=dt)
    raw = np.empty(nbytes + 2 * _PAGE, dtype=np.uint8)
    start = -raw.ctypes.data % _PAGE
    return raw[start:start + nbytes].view(dt).reshape(shape)


class Outputs(NamedTuple):
    """Arrays that a kernel writes, first axis the pose.

    A named tuple of arrays, so that the numba kernel takes it as one
    argument. A kernel writes every pose's values as computed, with no
    masking, and the :class:`~upspu_pin.kinematics.validity.Screen` of the
    validity rule (parts 1, 2 and 4, and which poses part 3 must solve); the
    sweep then solves part 3 (``outside_u_limits``) at those poses and puts
    NaN at the invalid ones.

    Attributes:
        leg_lengths: (N, m) [m].
        tsm_C_diag: (N, n) diag of the TSM compliance.
        kcm_C_diag: (N, 6) diag of the KCM compliance, [linear; angular].
        tsm_C_trace: (N,).
        kcm_C_trace: (N,).
        sigma_sq_sum: (N,) sum of sigma_i^2 of J_rigid (``|J_rigid|_F^2``), the DSM's
            scale: the DSM (diagonal, trace, full matrices) is the TSM's times it
            (:class:`~upspu_pin.batch.result.SweepResult` forms it).
        sigma_min: (N,) smallest singular value of J_rigid (the largest is not
            stored: ``condition`` carries it, and ``singular`` the rule that needs it).
        tsm_K: (N, n, n), or (0, n, n) when full matrices are not wanted.
        tsm_C: (N, n, n) or (0, n, n).
        kcm_C: (N, 6, 6) or (0, 6, 6).
        condition: (N,) sigma_max / sigma_min.
        outside_joint_limits: (N,) bool, part 1 of the validity rule fails.
        outside_strokes: (N,) bool, part 2 fails.
        outside_u_limits: (N,) bool, part 3 fails (written by the sweep, not the kernel).
        singular: (N,) bool, part 4 fails.
    """

    leg_lengths: np.ndarray
    tsm_C_diag: np.ndarray
    kcm_C_diag: np.ndarray
    tsm_C_trace: np.ndarray
    kcm_C_trace: np.ndarray
    sigma_sq_sum: np.ndarray
    sigma_min: np.ndarray
    tsm_K: np.ndarray
    tsm_C: np.ndarray
    kcm_C: np.ndarray
    condition: np.ndarray
    outside_joint_limits: np.ndarray
    outside_strokes: np.ndarray
    outside_u_limits: np.ndarray
    singular: np.ndarray

    @property
    def full(self) -> bool:
        """Whether the full matrices are wanted (allocated)."""
        return bool(self.tsm_K.shape[0] > 0)

    @classmethod
    def allocate(cls, count: int, n: int, m: int, *, full: bool) -> Outputs:
        """Empty buffers for ``count`` poses."""
        nf = count if full else 0
        return cls(
            leg_lengths=empty((count, m)),
            tsm_C_diag=empty((count, n)),
            kcm_C_diag=empty((count, 6)),
            tsm_C_trace=empty((count,)),
            kcm_C_trace=empty((count,)),
            sigma_sq_sum=empty((count,)),
            sigma_min=empty((count,)),
            tsm_K=empty((nf, n, n)),
            tsm_C=empty((nf, n, n)),
            kcm_C=empty((nf, 6, 6)),
            condition=empty((count,)),
            outside_joint_limits=empty((count,), bool),
            outside_strokes=empty((count,), bool),
            outside_u_limits=empty((count,), bool),
            singular=empty((count,), bool),
        )

    def rows(self, start: int, stop: int) -> Outputs:
        """Views of the poses ``start:stop`` (the full matrices only when allocated)."""
        return Outputs(*(array[start:stop] if array.shape[0] else array for array in self))
