"""Choosing a batch kernel: numba when it is installed, numpy otherwise."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from upspu_pin.batch.geometry import ChainGeometry
from upspu_pin.batch.outputs import Outputs
from upspu_pin.errors import MissingDependencyError, UnknownNameError

#: The ``kernel=`` choices.
KERNELS = ("auto", "numba", "numpy")

Kernel = Callable[[ChainGeometry, np.ndarray, np.ndarray, np.ndarray, Outputs], None]


def numba_available() -> bool:
    """Whether numba can be imported (the ``fast`` extra)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def select_kernel(name: str) -> tuple[str, Kernel]:
    """The kernel called ``name``, and its actual name once ``"auto"`` is resolved.

    ``"auto"`` is numba when numba is installed, numpy otherwise.

    Raises:
        UnknownNameError: ``name`` is not one of :data:`KERNELS`.
        MissingDependencyError: ``"numba"`` asked for and not installed.
    """
    if name not in KERNELS:
        raise UnknownNameError("kernel", name, KERNELS)
    if name == "numpy" or (name == "auto" and not numba_available()):
        from upspu_pin.batch import kernel_numpy

        return "numpy", kernel_numpy.evaluate
    try:
        from upspu_pin.batch import kernel_numba
    except ImportError as exc:
        raise MissingDependencyError("numba", "fast", "kernel='numba'") from exc
    return "numba", kernel_numba.evaluate
