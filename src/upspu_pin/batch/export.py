"""Writing a :class:`SweepResult` to CSV (one column per number, units in the header) or NPZ.

Both are written atomically (:mod:`upspu_pin.io.atomic`).
"""

from __future__ import annotations

import functools
import io
import os
from collections.abc import Collection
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
    models = tuple(registry.get(name) for name in result.models)  # the models as registered now
    layout = column_layout(result.passive_joints, result.units, models, result.leg_lengths.shape[1],
                           tuple(result.full) if result.full is not None else None, tuple(result.extra))
    return [(name, unit, _values(result, key, index, mask)) for name, unit, key, index, mask in layout
            if only is None or name in only]


#: One column of :func:`column_layout`: name, unit, the key of ``as_arrays()`` its values are
#: read from, the index of its column there (after the pose axis), and whether it is a mask.
Column = tuple[str, str, str, tuple[int, ...], bool]


@functools.lru_cache(maxsize=64)
def column_layout(joints: tuple[str, ...], units: tuple[str, ...], models: tuple[registry.Model, ...], m: int,
                  full_keys: tuple[str, ...] | None, extra_keys: tuple[str, ...]) -> tuple[Column, ...]:
    """Every column of :func:`columns` of a sweep of this layout, and where its values are.

    The names and units depend on the layout only, so a stream works them out
    once (a reduction asks for them every chunk, in a worker that holds the GIL meanwhile).
    The cache is keyed by the models themselves, not their names: a name that
    :func:`~upspu_pin.stiffness.registry.register` gives another model gets its own layout.

    Args:
        joints: The passive joints (``result.passive_joints``).
        units: Their units.
        models: The models of ``result.models``, as registered.
        m: Legs.
        full_keys: The keys of ``result.full``, or None without the full matrices.
        extra_keys: The keys of ``result.extra``.
    """
    sigma_unit = sigma_min_unit(units)
    keys = set(extra_keys) | set(full_keys or ())
    out: list[Column] = []
    out += [(j, u, "q", (i,), False) for i, (j, u) in enumerate(zip(joints, units))]
    out += [(f"leg_length_{i + 1}", "m", "leg_lengths", (i,), False) for i in range(m)]
    quantities = {model.name: model.quantities(joints, units, full=full_keys is not None) for model in models}
    for model in models:
        diag = quantities[model.name][0]
        out += [(f"{diag.name}_{a}", str(u), diag.name, (i,), False)
                for i, (a, u) in enumerate(zip(diag.labels[0], diag.units))]
    out += [(q.name, str(q.units), q.name, (), False)
            for model in models for q in quantities[model.name][1:2]]
    out += [("sigma_min", sigma_unit, "sigma_min", (), False), ("condition", "1", "condition", (), False)]
    out += [(key, "1", key, (), True) for key in MASK_KEYS]
    out += [(failed_key(x.name), "1", failed_key(x.name), (), True)
            for x in models if failed_key(x.name) in keys]
    if full_keys is not None:
        matrices = {q.name: q for model in models for q in quantities[model.name][2:]}
        for key in [k for k in dict.fromkeys([*full_keys, *extra_keys]) if k in matrices]:
            quantity = matrices[key]
            rows, cols = quantity.labels
            for i, ai in enumerate(rows):
                for j, aj in enumerate(cols):
                    out.append((f"{key}_{ai}_{aj}", str(quantity.units[i, j]), key, (i, j), False))
    return tuple(out)


def _values(result: SweepResult, key: str, index: tuple[int, ...], mask: bool) -> np.ndarray:
    """The values of one column: ``result.as_arrays()[key][:, *index]``, computed alone (int8 for a mask)."""
    array: np.ndarray
    if key in result.extra:
        array = result.extra[key]
    elif result.full is not None and key in result.full:
        array = result.full[key]
    else:
        array = np.asarray(getattr(result, key))
    where: tuple[slice | int, ...] = (slice(None), *index)
    return array.astype(np.int8) if mask else array[where]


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
