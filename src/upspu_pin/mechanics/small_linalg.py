"""Small dense linear algebra shared by the stiffness models and the statics.

The helpers here give the numbers of the numpy calls they replace, bit for bit, with less
Python around them: they run tens of thousands of times in a calibration or a design run.

The per-pose models take one thin SVD of a small matrix (m × n with n <= 6).
``numpy.linalg.svd`` spends about half of its time on such a matrix in its
Python-level wrapper; SciPy's public LAPACK binding ``dgesdd`` (the routine
numpy calls too) skips it. A failed LAPACK call (``info != 0``) is retried
with ``numpy.linalg.svd``, which raises ``LinAlgError``.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np


@functools.cache
def _gesdd() -> Callable[..., Any]:
    """SciPy's ``dgesdd``, imported at the first SVD (``scipy.linalg`` costs some 0.27 s at import)."""
    from scipy.linalg import lapack

    gesdd: Callable[..., Any] = lapack.dgesdd
    return gesdd


def thin_svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(U, sigma, Vt)`` of a real 2-D float64 array, thin, sigma descending."""
    u, s, vt, info = _gesdd()(a, 1, 0)  # compute_uv=1, full_matrices=0 (positional: cheaper)
    if info != 0:
        u, s, vt = np.linalg.svd(a, full_matrices=False)
    return u, s, vt


def spd_inverse_from_factor(W: np.ndarray) -> np.ndarray:
    r""":math:`(W^T W)^{-1}` from the SVD of W, accurate to about cond(W) * 1e-16.

    Forming :math:`W^T W` and inverting it would square the condition number.
    """
    _, s, vt = thin_svd(W)
    out: np.ndarray = (vt.T / (s * s)) @ vt
    return out


def symmetrize(a: np.ndarray) -> np.ndarray:
    """The symmetric part (a + a^T) / 2, which removes rounding asymmetry."""
    out: np.ndarray = (a + a.T) / 2
    return out


def contract(weights: np.ndarray, stack: np.ndarray) -> np.ndarray:
    """``sum_c weights[c] * stack[c]``: ``np.tensordot(weights, stack, axes=1)``, its numbers exactly.

    The same reshapes and the same ``np.dot`` that ``np.tensordot`` makes for
    a 1-D ``weights``, without its argument handling (about 10 µs a call, which
    the Newton solves of the statics and calibration made tens of thousands of
    times).

    Args:
        weights: (k,) the weights.
        stack: (k, ...) the arrays to sum.

    Returns:
        (...) the weighted sum.
    """
    w, t = np.asarray(weights), np.asarray(stack)
    if w.ndim != 1 or t.ndim < 1 or t.shape[0] != w.shape[0]:
        raise ValueError(f"contract: weights {w.shape} and stack {t.shape}; expected (k,) and (k, ...)")
    out: np.ndarray = np.dot(w.reshape(1, w.shape[0]), t.reshape(t.shape[0], -1)).reshape(t.shape[1:])
    return out
