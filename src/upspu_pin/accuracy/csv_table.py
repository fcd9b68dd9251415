"""Measurements as CSV: read a table of poses, wrenches and displacements; write a plan.

The columns are those of :mod:`upspu_pin.accuracy.measurements`, named in a
header row (case-insensitive, in any order). The file is read as
:func:`upspu_pin.design.files.read_regular_file` reads the optimiser's files:
regular files only, at most :data:`MEASUREMENT_FILE_LIMIT` bytes. Values are
plain decimal numbers (``1``, ``-0.5``, ``1e-3``; no ``inf``/``nan``); a
displacement or sigma cell may be empty (not measured, or no sigma given).
A wrench column left out is 0. Every error names the row and the column.
"""

from __future__ import annotations

import csv
import io
import os
import re

import numpy as np

from upspu_pin.accuracy.measurements import (
    DISPLACEMENT_COLUMNS,
    SIGMA_COLUMNS,
    WRENCH_COLUMNS,
    Machine,
    Measurements,
    machine_coordinates,
    measurement_table,
)
from upspu_pin.description.axes import resolve_axis
from upspu_pin.design.files import read_regular_file
from upspu_pin.errors import MeasurementError, ParameterError, UnknownNameError
from upspu_pin.hybrid.kinematics import resolve_coordinate
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.io.atomic import atomic_write_text

#: The largest measurements file read [bytes].
MEASUREMENT_FILE_LIMIT = 64 << 20
_NUMBER = re.compile(r"^\s*[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\s*$", re.ASCII)
_OPTIONAL = DISPLACEMENT_COLUMNS + SIGMA_COLUMNS


def read_measurements(machine: Machine, path: str | os.PathLike[str]) -> Measurements:
    """Read a measurements CSV file of ``machine``.

    Args:
        machine: The robot or hybrid machine (its coordinates name the pose columns).
        path: The file.

    Raises:
        ModelFileError: Not a regular file, unreadable, or larger than the limit.
        MeasurementError: A bad header (unknown, repeated or missing column) or
            cell (names the row and column); a row that measures nothing.
    """
    source = os.fspath(path)
    raw = read_regular_file(path, limit=MEASUREMENT_FILE_LIMIT, what="a measurements CSV file")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise MeasurementError(source, 0, "(file)", f"byte {exc.start}", "UTF-8 text") from None
    rows = [r for r in csv.reader(io.StringIO(text)) if any(cell.strip() for cell in r)]
    if not rows:
        raise MeasurementError(
            source, 0, "(header)", "an empty file", "a header row, then one row per measurement"
        )
    columns = _header(machine, rows[0], source)
    names = machine_coordinates(machine)
    n_rows = len(rows) - 1
    if n_rows == 0:
        raise MeasurementError(
            source, 0, "(rows)", "no data rows", "one row per measurement after the header"
        )
    pose = np.zeros((n_rows, len(names)))
    wrench = np.zeros((n_rows, 6))
    disp = np.full((n_rows, 6), np.nan)
    sigma = np.full((n_rows, 2), np.nan)
    targets = {
        **{c: (pose, names.index(c)) for c in names},
        **{c: (wrench, i) for i, c in enumerate(WRENCH_COLUMNS)},
        **{c: (disp, i) for i, c in enumerate(DISPLACEMENT_COLUMNS)},
        **{c: (sigma, i) for i, c in enumerate(SIGMA_COLUMNS)},
    }
    for r, row in enumerate(rows[1:], start=1):
        if len(row) != len(columns):
            raise MeasurementError(
                source, r, "(all)", f"{len(row)} cells", f"{len(columns)} cells, as in the header"
            )
        for (column, shown), cell in zip(columns, row):
            arr, j = targets[column]
            if not cell.strip() and column in _OPTIONAL:
                continue
            if not _NUMBER.match(cell):
                expected = "a decimal number" + (" or an empty cell" if column in _OPTIONAL else "")
                raise MeasurementError(source, r, shown, cell, expected)
            arr[r - 1, j] = float(cell)
    return measurement_table(machine, pose=pose, wrench=wrench, displacement=disp, sigma=sigma, source=source)


def _header(machine: Machine, header: list[str], source: str) -> list[tuple[str, str]]:
    """Each header cell's column (a coordinate, wrench, displacement or sigma name) and its text."""
    names = machine_coordinates(machine)
    fixed = WRENCH_COLUMNS + _OPTIONAL
    valid = f"the pose columns {list(names)} (or their aliases), {', '.join(fixed)}"
    out: list[tuple[str, str]] = []
    for cell in header:
        key = cell.strip().lower()
        if key in fixed:
            out.append((key, cell))
            continue
        try:
            joint = (
                resolve_coordinate(machine, key)
                if isinstance(machine, HybridRobot)
                else resolve_axis(machine, key)
            )
        except (UnknownNameError, ParameterError):
            raise MeasurementError(source, 0, cell, cell, f"a column name: {valid}") from None
        out.append((joint, cell))
    seen: dict[str, str] = {}
    for column, shown in out:
        if column in seen:
            raise MeasurementError(source, 0, shown, f"{seen[column]} and {shown}", "each column once")
        seen[column] = shown
    missing = [c for c in names if c not in seen]
    if missing:
        raise MeasurementError(source, 0, ", ".join(missing), "missing", f"every pose column ({valid})")
    if not any(c in seen for c in DISPLACEMENT_COLUMNS):
        raise MeasurementError(source, 0, "dx..rz", "missing", "at least one displacement column")
    return out


def write_plan(table: Measurements, path: str | os.PathLike[str]) -> None:
    """Write a plan's rows (poses and wrenches) as CSV, atomically: the columns of a measurements file.

    The header is the pose coordinates [m, rad] then ``fx..mz`` [N, N·m]; the
    displacement columns ``dx..rz`` [m, rad] are there, empty, to be filled in.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*table.coordinates, *WRENCH_COLUMNS, *DISPLACEMENT_COLUMNS])
    for q, w in zip(table.pose, table.wrench):
        writer.writerow([repr(float(v)) for v in (*q, *w)] + [""] * 6)
    atomic_write_text(path, buffer.getvalue())


def write_measurements(table: Measurements, path: str | os.PathLike[str]) -> None:
    """Write a full table as CSV, atomically (empty cells where not measured or no sigma)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([*table.coordinates, *WRENCH_COLUMNS, *DISPLACEMENT_COLUMNS, *SIGMA_COLUMNS])
    for i in range(table.size):
        d = [repr(float(v)) if m else "" for v, m in zip(table.displacement[i], table.measured[i])]
        s = ["" if np.isnan(v) else repr(float(v)) for v in table.sigma[i]]
        writer.writerow([repr(float(v)) for v in (*table.pose[i], *table.wrench[i])] + d + s)
    atomic_write_text(path, buffer.getvalue())
