r"""The compiled batch kernel (numba, the ``fast`` extra): generated straight-line code per structure.

For each robot *structure* (legs, joint kinds and axes, which placements
move; :class:`~upspu_pin.batch.codegen.Structure`)
:mod:`upspu_pin.batch.codegen` writes a Python module whose functions numba
compiles: each step of a block of :data:`~upspu_pin.batch.codegen.LANES`
poses is one loop over the lanes with straight-line code on scalars, which
LLVM runs on SIMD lanes with the intermediates in registers. The algorithm is
the numpy kernel's (:mod:`upspu_pin.batch.kernel_numpy`): forward kinematics,
J_s, J_rigid, the one-sided Jacobi SVD, the models, and the validity rule's
screen (:class:`upspu_pin.kinematics.validity.Screen`), computed by the
rule's own functions (:func:`~upspu_pin.kinematics.validity.outside`,
:func:`~upspu_pin.kinematics.validity.u_near`,
:func:`~upspu_pin.kinematics.validity.singular`), which the generated module
compiles with it.

Where the code lives: the generated file is written (atomically, once) to
:func:`kernel_dir` (``UPSPU_KERNEL_DIR``, else the user's cache folder,
``$XDG_CACHE_HOME/upspu_pin/kernels`` or ``~/.cache/upspu_pin/kernels``, else
a folder in the system's temporary directory). Its name carries a hash of its
source, so a new version of the generator writes a new file. numba compiles
it on first use with ``cache=True`` (its cache goes beside the file, or to
``NUMBA_CACHE_DIR``), so later processes load it in a fraction of a second.
One compiled kernel serves every geometry of a structure (every design of a
design sweep, say).

Loading is safe from several threads (one lock); the kernels release the GIL.
Importing this module raises ImportError when numba is not installed.
"""

from __future__ import annotations

import importlib.util
import os
import sys
import tempfile
import threading
from pathlib import Path
from types import ModuleType

import numba  # noqa: F401  (ImportError here: no numba, no compiled kernel)
import numpy as np

from upspu_pin.batch import codegen
from upspu_pin.batch.geometry import KernelGeometry
from upspu_pin.batch.kernel_numpy import JACOBI_MAX_SWEEPS, JACOBI_TOL, Kinematics
from upspu_pin.batch.kernels import Actuators
from upspu_pin.batch.outputs import Outputs
from upspu_pin.io.atomic import atomic_write_text

#: Poses per block.
LANES = codegen.LANES

_LOCK = threading.Lock()
_MODULES: dict[codegen.Structure, ModuleType] = {}
_LAST: tuple[KernelGeometry, ModuleType] | None = None


def kernel_dir() -> Path:
    """The folder of the generated kernels (created if needed; see the module's docstring)."""
    override = os.environ.get("UPSPU_KERNEL_DIR")
    if override:
        candidates = [Path(override)]
    else:
        cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        candidates = [Path(cache) / "upspu_pin" / "kernels"]
    uid = os.getuid() if hasattr(os, "getuid") else "user"
    candidates.append(Path(tempfile.gettempdir()) / f"upspu_pin-kernels-{uid}")
    for folder in candidates:
        try:
            folder.mkdir(parents=True, exist_ok=True)
        except OSError:
            continue
        if os.access(folder, os.W_OK):
            return folder
    return candidates[-1]


def _source_of(structure: codegen.Structure) -> tuple[str, str]:
    source = codegen.module_source(structure, tol=JACOBI_TOL, max_sweeps=JACOBI_MAX_SWEEPS)
    return codegen.module_name(structure, source), source


def module_for(geom: KernelGeometry) -> ModuleType:
    """The generated kernel module of ``geom``'s structure, written and imported once (not compiled yet).

    The module of the last ``geom`` asked for is remembered by identity (its
    arrays are read only), so that a sweep's chunks, which share one packed
    geometry, skip :func:`~upspu_pin.batch.codegen.structure_of` (about 14 us).
    """
    global _LAST
    last = _LAST
    if last is not None and last[0] is geom:
        return last[1]
    module = _module_of(codegen.structure_of(geom))
    _LAST = (geom, module)
    return module


def _module_of(structure: codegen.Structure) -> ModuleType:
    module = _MODULES.get(structure)
    if module is not None:
        return module
    with _LOCK:
        module = _MODULES.get(structure)
        if module is not None:
            return module
        name, source = _source_of(structure)
        path = kernel_dir() / f"{name}.py"
        if not path.exists() or path.read_text() != source:
            atomic_write_text(path, source)
        spec = importlib.util.spec_from_file_location(name, path)
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        _MODULES[structure] = module
        return module


def state(geom: KernelGeometry, *, full: bool = False) -> str:
    """Where ``geom``'s compiled kernel would come from: ``"loaded"``, ``"cached"`` or ``"compile"``.

    ``"loaded"``: compiled or loaded in this process (free); ``"cached"``: in
    numba's disk cache (a fraction of a second to load); ``"compile"``: the
    first call compiles it (seconds). ``full``: the kernel of sweeps with
    full matrices (``kernel_full``, compiled on its own). Reads numba's cache
    index through a private attribute; if that moved, says ``"compile"`` (the
    worst case).
    """
    module = module_for(geom)
    dispatcher = module.kernel_full if full else module.kernel
    if dispatcher.signatures:
        return "loaded"
    try:
        index = getattr(dispatcher, "_cache")._cache_file._load_index()  # noqa: B009
    except Exception:  # numba's private cache API moved: assume the worst
        return "compile"
    return "cached" if index else "compile"


def evaluate(
    geom: KernelGeometry, q: np.ndarray, act: Actuators, out: Outputs, leg_vectors: np.ndarray,
    u_near: np.ndarray,
) -> None:
    """Fill ``out`` (but its ``outside_u_limits``), ``u_near`` and, at the ``u_near`` poses, ``leg_vectors``.

    See :func:`upspu_pin.batch.kernel_numpy.evaluate`. With the full matrices
    (``out.tsm_K`` has rows) the module's ``kernel_full`` runs, else its
    ``kernel`` (which a default sweep compiles alone).
    """
    if q.shape[0] == 0:
        return
    module = module_for(geom)
    kernel = module.kernel_full if out.tsm_K.shape[0] > 0 else module.kernel
    kernel(np.ascontiguousarray(q, dtype=float), geom, act, out, leg_vectors, u_near)


def jacobians(geom: KernelGeometry, q: np.ndarray) -> Kinematics:
    """Steps 1 to 3 (forward kinematics, J_s, J_rigid) at (N, n) passive coordinates, pose index first."""
    qa = np.ascontiguousarray(q, dtype=float)
    count, n, m = qa.shape[0], geom.n, geom.m
    kin = Kinematics(
        P=np.empty((count, 3)),
        Q=np.empty((count, 3, 3)),
        Js=np.empty((count, 6, n)),
        J=np.empty((count, m, n)),
        lengths=np.empty((count, m)),
        leg_vectors=np.empty((count, m, 3)),
    )
    if count:
        module_for(geom).kinematics(qa, geom, kin.P, kin.Q, kin.Js, kin.J, kin.lengths,
                                    kin.leg_vectors)
    return kin
