"""Thin SVD of one small matrix without numpy's per-call wrapper overhead.

``numpy.linalg.svd`` spends about half of its time on a 3 × 3 matrix in
Python-level argument handling. The LAPACK gufunc behind it is called
directly when it is available and gives the same numbers as
``numpy.linalg.svd`` on a check matrix (verified once at import); otherwise
``numpy.linalg.svd`` is used.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

SvdFunction = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray, np.ndarray]]


def _public_svd(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u, s, vt = np.linalg.svd(a, full_matrices=False)
    return u, s, vt


def _choose() -> SvdFunction:
    try:
        from numpy.linalg import _umath_linalg  # type: ignore[attr-defined]

        gufunc = getattr(_umath_linalg, "svd_s", None)  # reduced: full_matrices=False
        if gufunc is None:
            return _public_svd

        def direct(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            u, s, vt = gufunc(a, signature="d->ddd")
            return u, s, vt

        check = np.array([[3.0, 1.0, 0.2], [0.5, 2.0, 0.1], [0.3, 0.4, 1.0], [0.1, 0.2, 0.3]])
        got, ref = direct(check), _public_svd(check)
        if all(x.shape == y.shape and np.array_equal(x, y) for x, y in zip(got, ref)):
            return direct
    except Exception:
        pass
    return _public_svd


#: ``thin_svd(a) -> (U, sigma, Vt)`` for a real 2-D float64 array, sigma descending.
thin_svd: SvdFunction = _choose()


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
