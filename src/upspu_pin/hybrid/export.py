"""Writing a :class:`~upspu_pin.hybrid.sweep.HybridSweepResult` to CSV (units in the header) or NPZ.

Both are written atomically (:mod:`upspu_pin.io.atomic`); :func:`write_result`
picks the writer by the file name's ending (:data:`SUFFIXES`).
"""

from __future__ import annotations

import io
import os
from typing import IO

import numpy as np

from upspu_pin.errors import OutputError
from upspu_pin.hybrid.sweep import MASK_KEYS, HybridSweepResult
from upspu_pin.io.atomic import atomic_write_with

#: File name endings of the hybrid sweep's outputs.
SUFFIXES = (".csv", ".npz")

_TWIST = ("m", "m", "m", "rad", "rad", "rad")
_C_UNIT = {("m", "m"): "m/N", ("m", "rad"): "m/(N*m)", ("rad", "m"): "rad/N", ("rad", "rad"): "rad/(N*m)"}


def columns(result: HybridSweepResult) -> list[tuple[str, str, np.ndarray]]:
    """``(name, unit, values)`` for every CSV column, in order (masks as 0/1, unit ``1``)."""
    coords = np.hstack([result.q_passive, result.arm_q])
    out = [(name, unit, coords[:, i]) for i, (name, unit) in enumerate(zip(result.coordinates, result.units))]
    out += [(f"tool_{a}", "m", result.tool_position[:, i]) for i, a in enumerate("xyz")]
    for key in ("C_diag", "C_parallel_diag", "C_arm_diag"):
        values = getattr(result, key)
        out += [(f"{key}_{a}", _C_UNIT[(u, u)], values[:, i])
                for i, (a, u) in enumerate(zip(result.axes, _TWIST))]
    out += [("C_trace_linear", "m/N", result.C_trace_linear), ("C_trace_angular", "rad/(N*m)",
                                                                 result.C_trace_angular)]
    if result.stiffness_ratio is not None:
        out.append(("stiffness_ratio", "1", result.stiffness_ratio))
    out += [(key, "1", getattr(result, key).astype(np.int8)) for key in MASK_KEYS]
    if result.C is not None:
        for i, (ai, ui) in enumerate(zip(result.axes, _TWIST)):
            for j, (aj, uj) in enumerate(zip(result.axes, _TWIST)):
                out.append((f"C_{ai}_{aj}", _C_UNIT[(ui, uj)], result.C[:, i, j]))
    return out


def write_csv(result: HybridSweepResult, path: str | os.PathLike[str]) -> None:
    """Write ``result`` as CSV: a header ``name [unit]`` per column, one row per pose (17 digits).

    Raises:
        OutputError: The file cannot be written.
    """
    cols = columns(result)
    header = ",".join(f"{name} [{unit}]" for name, unit, _ in cols)
    formats = ["%d" if values.dtype == np.int8 else "%.17g" for _, _, values in cols]

    def writer(handle: IO[bytes]) -> None:
        handle.write((header + "\n").encode("utf-8"))
        text = io.StringIO()
        np.savetxt(text, np.column_stack([values for _, _, values in cols]), fmt=formats, delimiter=",")
        handle.write(text.getvalue().encode("utf-8"))

    atomic_write_with(path, writer)


def write_npz(result: HybridSweepResult, path: str | os.PathLike[str]) -> None:
    """Write ``result.as_arrays()`` plus labels, units, ``k`` and ``joint_stiffness`` as NPZ.

    Raises:
        OutputError: The file cannot be written.
    """
    arrays = dict(result.as_arrays())
    arrays |= {"coordinates": np.array(result.coordinates), "units": np.array(result.units),
               "axes": np.array(result.axes), "k": result.k, "joint_stiffness": result.joint_stiffness}
    if result.wrench is not None:
        arrays["wrench"] = result.wrench
    atomic_write_with(path, lambda handle: np.savez(handle, **arrays))  # type: ignore[arg-type]


def write_result(result: HybridSweepResult, path: str | os.PathLike[str]) -> None:
    """Write ``result`` by the ending of ``path``: :func:`write_csv` or :func:`write_npz`.

    Raises:
        OutputError: ``path`` cannot be written, or has another ending.
    """
    name = os.fspath(path)
    if name.endswith(".csv"):
        write_csv(result, name)
    elif name.endswith(".npz"):
        write_npz(result, name)
    else:
        raise OutputError(name, "the name must end in " + ", ".join(SUFFIXES))
