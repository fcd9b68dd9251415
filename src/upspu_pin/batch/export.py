"""Writing a :class:`SweepResult` to CSV (one column per number, units in the header) or NPZ.

Both are written atomically (:mod:`upspu_pin.io.atomic`).
"""

from __future__ import annotations

import io
import os
from typing import IO

import numpy as np

from upspu_pin.batch.result import MASK_KEYS, SweepResult
from upspu_pin.io.atomic import atomic_write_with

_JOINT_C = {"m": "m/N", "rad": "rad/(N*m)"}
_PAIR_C = {("m", "m"): "m/N", ("m", "rad"): "rad/N", ("rad", "m"): "rad/N",
           ("rad", "rad"): "rad/(N*m)"}
_PAIR_K = {("m", "m"): "N/m", ("m", "rad"): "N/rad", ("rad", "m"): "N/rad",
           ("rad", "rad"): "N*m/rad"}
_TWIST = ("m", "m", "m", "rad", "rad", "rad")
_ROWS_PER_WRITE = 65536


def columns(result: SweepResult) -> list[tuple[str, str, np.ndarray]]:
    """``(name, unit, values)`` for every CSV column, in order.

    Units: ``mixed`` for the traces (a sum over axes of different units,
    the paper's "sum of the compliance") and for sigma_min of a chain with
    both joint kinds; ``1`` for masks (0 or 1) and the condition number.
    """
    joints, units = result.passive_joints, result.units
    kcm_units = ["m/N"] * 3 + ["rad/(N*m)"] * 3
    sigma_unit = "1" if set(units) == {"m"} else "m/rad" if set(units) == {"rad"} else "mixed"
    out: list[tuple[str, str, np.ndarray]] = []
    out += [(j, u, result.q[:, i]) for i, (j, u) in enumerate(zip(joints, units))]
    out += [(f"leg_length_{i + 1}", "m", result.leg_lengths[:, i])
            for i in range(result.leg_lengths.shape[1])]
    for model in ("tsm", "dsm"):
        diag = getattr(result, f"{model}_C_diag")
        out += [(f"{model}_C_diag_{j}", _JOINT_C[u], diag[:, i])
                for i, (j, u) in enumerate(zip(joints, units))]
    out += [(f"kcm_C_diag_{a}", u, result.kcm_C_diag[:, i])
            for i, (a, u) in enumerate(zip(result.kcm_axes, kcm_units))]
    out += [(f"{model}_C_trace", "mixed", getattr(result, f"{model}_C_trace"))
            for model in ("tsm", "kcm", "dsm")]
    out += [("sigma_min", sigma_unit, result.sigma_min), ("condition", "1", result.condition)]
    masks = result.as_arrays()
    out += [(key, "1", masks[key].astype(np.int8)) for key in MASK_KEYS]
    if result.full is not None:
        for key, matrix in result.full.items():
            labels: tuple[str, ...]
            kinds: tuple[str, ...]
            if key == "kcm_C":
                labels, kinds = result.kcm_axes, _TWIST
                table = {("m", "m"): "m/N", ("m", "rad"): "m/(N*m)", ("rad", "m"): "rad/N",
                         ("rad", "rad"): "rad/(N*m)"}
            else:
                labels, kinds = joints, units
                table = _PAIR_K if key.endswith("_K") else _PAIR_C
            for i, (ai, ui) in enumerate(zip(labels, kinds)):
                for j, (aj, uj) in enumerate(zip(labels, kinds)):
                    out.append((f"{key}_{ai}_{aj}", table[(ui, uj)], matrix[:, i, j]))
    return out


def write_csv(result: SweepResult, path: str | os.PathLike[str]) -> None:
    """Write ``result`` as CSV: a header ``name [unit]`` per column, one row per pose.

    Floats are written with 17 significant digits (they read back exactly);
    NaN as ``nan`` (only where ``valid`` is 0).

    Raises:
        OutputError: The file cannot be written.
    """

    def writer(handle: IO[bytes]) -> None:
        handle.write(csv_header(result))
        write_csv_rows(result, handle)

    atomic_write_with(path, writer)


def csv_header(result: SweepResult) -> bytes:
    """The CSV header line of ``result`` (any chunk of a sweep gives the same)."""
    return (",".join(f"{name} [{unit}]" for name, unit, _ in columns(result)) + "\n").encode("utf-8")


def write_csv_rows(result: SweepResult, handle: IO[bytes]) -> None:
    """Append the CSV rows of ``result`` (no header) to ``handle``, a block at a time."""
    cols = columns(result)
    formats = ["%d" if values.dtype == np.int8 else "%.17g" for _, _, values in cols]
    count = len(result)
    for start in range(0, count, _ROWS_PER_WRITE):
        stop = min(count, start + _ROWS_PER_WRITE)
        block = np.empty((stop - start, len(cols)))
        for i, (_, _, values) in enumerate(cols):
            block[:, i] = values[start:stop]
        text = io.StringIO()
        np.savetxt(text, block, fmt=formats, delimiter=",")
        handle.write(text.getvalue().encode("utf-8"))


#: The names of :func:`metadata`'s members (also the attributes of a Zarr store).
METADATA_KEYS = ("passive_joints", "units", "kcm_axes", "k", "c")


def metadata(result: SweepResult) -> dict[str, np.ndarray]:
    """The NPZ members beside the arrays: axis labels, units, ``k`` and ``c``."""
    values = (np.array(result.passive_joints), np.array(result.units), np.array(result.kcm_axes),
              result.k, result.c)
    return dict(zip(METADATA_KEYS, values, strict=True))


def write_npz(result: SweepResult, path: str | os.PathLike[str]) -> None:
    """Write ``result.as_arrays()`` plus the axis labels and units as an NPZ file.

    Raises:
        OutputError: The file cannot be written.
    """
    arrays = dict(result.as_arrays()) | metadata(result)
    atomic_write_with(path, lambda handle: np.savez(handle, **arrays))  # type: ignore[arg-type]
