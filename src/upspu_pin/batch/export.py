"""Writing a :class:`SweepResult` to CSV (one column per number, units in the header) or NPZ.

Both are written atomically (:mod:`upspu_pin.io.atomic`).
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Collection
from typing import IO

import numpy as np

from upspu_pin.batch.fallback import failed_key
from upspu_pin.batch.result import MASK_KEYS, SweepResult
from upspu_pin.io.atomic import atomic_write_with
from upspu_pin.stiffness import registry

_ROWS_PER_WRITE = 65536


def columns(result: SweepResult, *, only: Collection[str] | None = None) -> list[tuple[str, str, np.ndarray]]:
    """``(name, unit, values)`` for every CSV column, in order (or for those named in ``only``).

    The passive coordinates, the leg lengths, each model's diagonal (columns
    ``<model>_C_diag_<axis>``) and trace, sigma_min and the condition number,
    the masks, then the full matrices (``<key>_<row>_<column>``). The models
    and their units come from the registry (:mod:`upspu_pin.stiffness.registry`).
    Units: ``mixed`` for the traces (a sum over axes of different units, the
    paper's "sum of the compliance") and for sigma_min of a chain with both
    joint kinds; ``1`` for masks (0 or 1) and the condition number.

    Args:
        result: The sweep.
        only: Column names: only these columns' values are computed (a reduction of a few
            quantities needs neither the others nor their derived arrays). None: every column.
    """
    return [(name, unit, values()) for name, unit, values in _column_specs(result)
            if only is None or name in only]


def _column_specs(result: SweepResult) -> list[tuple[str, str, Callable[[], np.ndarray]]]:
    """``(name, unit, values)`` of every column of :func:`columns`, ``values()`` computing them."""
    joints, units = result.passive_joints, result.units
    sigma_unit = sigma_min_unit(units)
    models = [registry.get(name) for name in result.models]
    keys = set(result.extra) | (set(result.full) if result.full is not None else set())

    def array(key: str) -> np.ndarray:  # result.as_arrays()[key], computed alone
        if key in result.extra:
            return result.extra[key]
        if result.full is not None and key in result.full:
            return result.full[key]
        return np.asarray(getattr(result, key))

    def part(key: str, *index: int | slice) -> Callable[[], np.ndarray]:
        return lambda: array(key)[(slice(None), *index)]

    def mask(key: str) -> Callable[[], np.ndarray]:
        return lambda: array(key).astype(np.int8)

    out: list[tuple[str, str, Callable[[], np.ndarray]]] = []
    out += [(j, u, part("q", i)) for i, (j, u) in enumerate(zip(joints, units))]
    out += [(f"leg_length_{i + 1}", "m", part("leg_lengths", i)) for i in range(result.leg_lengths.shape[1])]
    quantities = {model.name: model.quantities(joints, units, full=result.full is not None)
                  for model in models}
    for model in models:
        diag = quantities[model.name][0]
        out += [(f"{diag.name}_{a}", str(u), part(diag.name, i))
                for i, (a, u) in enumerate(zip(diag.labels[0], diag.units))]
    out += [(q.name, str(q.units), part(q.name)) for model in models for q in quantities[model.name][1:2]]
    out += [("sigma_min", sigma_unit, part("sigma_min")), ("condition", "1", part("condition"))]
    out += [(key, "1", mask(key)) for key in MASK_KEYS]
    out += [(failed_key(m.name), "1", mask(failed_key(m.name))) for m in models if failed_key(m.name) in keys]
    if result.full is not None:
        matrices = {q.name: q for model in models for q in quantities[model.name][2:]}
        for key in [k for k in dict.fromkeys([*result.full, *result.extra]) if k in matrices]:
            quantity = matrices[key]
            rows, cols = quantity.labels
            for i, ai in enumerate(rows):
                for j, aj in enumerate(cols):
                    out.append((f"{key}_{ai}_{aj}", str(quantity.units[i, j]), part(key, i, j)))
    return out


def sigma_min_unit(units: tuple[str, ...]) -> str:
    """The unit of sigma_min of J_rigid given the passive joints' ``units``: 1, m/rad or ``mixed``."""
    return "1" if set(units) == {"m"} else "m/rad" if set(units) == {"rad"} else "mixed"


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
