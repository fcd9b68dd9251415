"""The batch kernels' interface, and choosing one: numba when it is installed, numpy otherwise.

A kernel is called once per chunk of B poses as
``evaluate(geometry, q, actuators, out, leg_vectors)``: it reads the packed
geometry (:class:`~upspu_pin.batch.geometry.KernelGeometry`), the (B, n)
passive coordinates and the actuators (:class:`Actuators`), and fills the
(B-pose) :class:`~upspu_pin.batch.outputs.Outputs` and the (B, m, 3) leg
vectors :math:`d_i = P_i - B_i`. It checks nothing: the sweep applies the
validity rule to what it computed.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from upspu_pin.batch.geometry import KernelGeometry
from upspu_pin.batch.outputs import Outputs
from upspu_pin.errors import MissingDependencyError, UnknownNameError

#: The ``kernel=`` choices.
KERNELS = ("auto", "numba", "numpy")


class Actuators(NamedTuple):
    """The legs' actuator stiffness and compliance, as the kernels use them.

    Attributes:
        k: (m,) stiffness [N/m].
        c: (m,) compliance [m/N].
        sqrt_k: (m,) sqrt(k).
        inv_sqrt_c: (m,) 1 / sqrt(c).
        uniform_k: All legs have the same k (the SVD of J serves the TSM).
        uniform_c: All legs have the same c (the SVD of J serves the KCM).
    """

    k: np.ndarray
    c: np.ndarray
    sqrt_k: np.ndarray
    inv_sqrt_c: np.ndarray
    uniform_k: bool
    uniform_c: bool


def actuators(k: np.ndarray, c: np.ndarray) -> Actuators:
    """Pack checked per-leg ``k`` and ``c`` (m,) for the kernels."""
    kf = np.ascontiguousarray(k, dtype=float)
    cf = np.ascontiguousarray(c, dtype=float)
    return Actuators(
        k=kf,
        c=cf,
        sqrt_k=np.sqrt(kf),
        inv_sqrt_c=1.0 / np.sqrt(cf),
        uniform_k=bool(np.all(kf == kf[0])),
        uniform_c=bool(np.all(cf == cf[0])),
    )


Kernel = Callable[[KernelGeometry, np.ndarray, Actuators, Outputs, np.ndarray], None]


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
