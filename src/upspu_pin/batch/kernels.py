"""The batch kernels' interface, and choosing one: numba or numpy, by availability and size.

A kernel is called once per chunk of B poses as
``evaluate(geometry, q, actuators, out, leg_vectors, u_near)``: it reads
the packed geometry (:class:`~upspu_pin.batch.geometry.KernelGeometry`),
the (B, n) passive coordinates and the actuators (:class:`Actuators`), and
fills the (B-pose) :class:`~upspu_pin.batch.outputs.Outputs` (but
``outside_u_limits``), the (B,) ``u_near`` flags and, at the ``u_near`` poses
at least, the (B, m, 3) leg vectors :math:`d_i = P_i - B_i` (the numba kernel
writes those rows only: the vectors' 72-144 B a pose were a tenth of its
stores, for the few poses that need them). It masks nothing: it computes the
validity rule's screen (:class:`upspu_pin.kinematics.validity.Screen`) with
the rule's own functions, and the sweep solves part 3 at the ``u_near`` poses.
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

#: ``auto`` picks numba from this many poses on (when numba is installed), numpy below. The
#: choice depends on the sweep's size and on numba being installed, nothing else -- not on
#: whether numba's kernel happens to be compiled, cached or loaded -- so one call gives the same
#: bits whenever and on whichever thread it runs (the two kernels agree only to rounding,
#: about 1e-15). At 10^6 poses numpy takes about 1.4 s (1.1-1.4 us a pose, 3ups_pu, one core)
#: and numba about 0.15 s once loaded (0.2-0.5 s from its disk cache); its first use compiles it,
#: 5-21 s once per structure (version 9 of the generated code, a loaded 2-core VM), said
#: through ``notify``.
AUTO_NUMBA_FROM = 1_000_000
#: The one line said (through a ``notify`` callback) before numba compiles.
COMPILE_MESSAGE = "compiling the numba kernel (first use; cached afterwards) ..."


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


Kernel = Callable[[KernelGeometry, np.ndarray, Actuators, Outputs, np.ndarray, np.ndarray], None]


def numba_available() -> bool:
    """Whether numba can be imported (the ``fast`` extra)."""
    try:
        import numba  # noqa: F401
    except ImportError:
        return False
    return True


def numba_state(geom: KernelGeometry | None = None, *, full: bool = False) -> str:
    """Where the numba kernel of ``geom`` would come from: ``"loaded"``, ``"cached"`` or ``"compile"``.

    ``"loaded"``: compiled or loaded in this process already (free);
    ``"cached"``: in numba's disk cache (a fraction of a second to load);
    ``"compile"``: neither, the first call compiles it (seconds). There is
    one compiled kernel per robot structure
    (:mod:`upspu_pin.batch.codegen`), and one more for sweeps with ``full``
    matrices; without ``geom``, the answer is ``"compile"``. Call only when
    numba is available.
    """
    if geom is None:
        return "compile"
    from upspu_pin.batch import kernel_numba

    return kernel_numba.state(geom, full=full)


def auto_kernel(count: int | None) -> str:
    """The kernel ``"auto"`` picks for a sweep of ``count`` poses (None: size unknown).

    numpy without numba; else numba from :data:`AUTO_NUMBA_FROM` poses on and
    when the size is unknown, numpy below. Nothing else counts (not whether
    numba's kernel is compiled yet), so the same call always takes the same
    kernel, and gives the same bits.
    """
    return _choose(count, numba=numba_available())


def _choose(count: int | None, *, numba: bool) -> str:
    """:func:`auto_kernel` given whether numba is installed."""
    if not numba:
        return "numpy"
    return "numba" if count is None or count >= AUTO_NUMBA_FROM else "numpy"


def select_kernel(
    name: str, *, count: int | None = None, geom: KernelGeometry | None = None,
    notify: Callable[[str], None] | None = None, full: bool = False,
) -> tuple[str, Kernel]:
    """The kernel called ``name``, and its actual name once ``"auto"`` is resolved.

    ``"auto"`` is :func:`auto_kernel` of ``count``: by size and numba's
    availability alone, never by what this process happens to have loaded.

    Args:
        name: One of :data:`KERNELS`.
        count: Poses of the sweep, for ``"auto"``.
        geom: The packed geometry (its structure names the compiled kernel).
        notify: Called once with :data:`COMPILE_MESSAGE` when the chosen numba
            kernel must be compiled first (nothing is said otherwise).
        full: The sweep computes the full matrices (a kernel of its own).

    Raises:
        UnknownNameError: ``name`` is not one of :data:`KERNELS`.
        MissingDependencyError: ``"numba"`` asked for and not installed.
    """
    if name not in KERNELS:
        raise UnknownNameError("kernel", name, KERNELS)
    if name == "auto":
        name = auto_kernel(count)
    if name == "numpy":
        from upspu_pin.batch import kernel_numpy

        return "numpy", kernel_numpy.evaluate
    try:
        from upspu_pin.batch import kernel_numba
    except ImportError as exc:
        raise MissingDependencyError("numba", "fast", "kernel='numba'") from exc
    if notify is not None and numba_state(geom, full=full) == "compile":
        notify(COMPILE_MESSAGE)
    return "numba", kernel_numba.evaluate
