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

#: ``auto`` picks numba from this many poses on when numba's kernel for the robot's structure is
#: in numba's disk cache but not yet loaded in this process: loading it takes about 0.2 s, which
#: numba's speed (0.15 us a pose against numpy's 1.1 us, 3ups_pu, one core) wins back from about
#: 2e5 poses (measured).
CROSSOVER_CACHED = 200_000
#: ... and from this many when it must be compiled first: 8 s (3ups_pu) to 23 s (6ups_ppps) of
#: compilation, won back from about 1e7 poses.
CROSSOVER_COMPILE = 10_000_000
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


def numba_state(geom: KernelGeometry | None = None) -> str:
    """Where the numba kernel of ``geom`` would come from: ``"loaded"``, ``"cached"`` or ``"compile"``.

    ``"loaded"``: compiled or loaded in this process already (free);
    ``"cached"``: in numba's disk cache (a fraction of a second to load);
    ``"compile"``: neither, the first call compiles it (seconds). There is
    one compiled kernel per robot structure
    (:mod:`upspu_pin.batch.codegen`); without ``geom``, the answer is
    ``"compile"``. Call only when numba is available.
    """
    if geom is None:
        return "compile"
    from upspu_pin.batch import kernel_numba

    return kernel_numba.state(geom)


def auto_kernel(count: int | None, geom: KernelGeometry | None = None) -> str:
    """The kernel ``"auto"`` picks for a sweep of ``count`` poses of ``geom`` (None: size unknown).

    numpy without numba; else numba when its kernel for ``geom``'s structure
    is loaded, numpy below :data:`CROSSOVER_CACHED` poses when it would be
    loaded from the disk cache, numpy below :data:`CROSSOVER_COMPILE` poses
    when it would be compiled. Size unknown: numba.
    """
    return _choose(count, numba_state(geom) if numba_available() else None)


def _choose(count: int | None, state: str | None) -> str:
    """:func:`auto_kernel` given numba's state (None: no numba)."""
    if state is None:
        return "numpy"
    if count is None or state == "loaded":
        return "numba"
    return "numba" if count >= (CROSSOVER_CACHED if state == "cached" else CROSSOVER_COMPILE) \
        else "numpy"


def select_kernel(
    name: str, *, count: int | None = None, geom: KernelGeometry | None = None,
    notify: Callable[[str], None] | None = None,
) -> tuple[str, Kernel]:
    """The kernel called ``name``, and its actual name once ``"auto"`` is resolved.

    ``"auto"`` is :func:`auto_kernel` of ``count`` and ``geom`` (the faster
    kernel for the size at hand; numba when ``count`` is None and numba is
    installed). When it picks numpy only because numba's kernel would first
    have to be loaded from numba's disk cache, that kernel is loaded on a
    background thread, so that later sweeps of the same structure use it.

    Args:
        name: One of :data:`KERNELS`.
        count: Poses of the sweep, for ``"auto"``.
        geom: The packed geometry (its structure names the compiled kernel).
        notify: Called once with :data:`COMPILE_MESSAGE` when the chosen numba
            kernel must be compiled first (nothing is said otherwise).

    Raises:
        UnknownNameError: ``name`` is not one of :data:`KERNELS`.
        MissingDependencyError: ``"numba"`` asked for and not installed.
    """
    if name not in KERNELS:
        raise UnknownNameError("kernel", name, KERNELS)
    state = numba_state(geom) if name != "numpy" and numba_available() else None
    if name == "auto":
        name = _choose(count, state)
        if name == "numpy" and state == "cached" and geom is not None:
            # Small now, but numba's kernel is on disk: load it on another thread (about
            # 0.2 s), so that the next sweeps of this structure find it loaded.
            from upspu_pin.batch import kernel_numba

            kernel_numba.load_in_background(geom)
    if name == "numpy":
        from upspu_pin.batch import kernel_numpy

        return "numpy", kernel_numpy.evaluate
    try:
        from upspu_pin.batch import kernel_numba
    except ImportError as exc:
        raise MissingDependencyError("numba", "fast", "kernel='numba'") from exc
    if notify is not None and state == "compile":
        notify(COMPILE_MESSAGE)
    return "numba", kernel_numba.evaluate
