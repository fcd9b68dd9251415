"""Path tables: the targets of a path (and a wrench per point) read from CSV, the commands written to CSV.

**PATH.csv** has a header row, then one row per target. Its columns:

* one per coordinate, named by the robot's passive joint names or their
  aliases (``z``, ``theta2``, ``theta3``...; a hybrid machine's arm joints by
  their names), in SI units [m, rad]; every coordinate must be present;
* optional wrench columns ``fx, fy, fz`` [N] and ``mx, my, mz`` [N·m],
  world axes (a missing one is 0 when any is given);
* nothing else (an unknown column is refused, so that a typo is not dropped).

The file is read as the optimiser's files are
(:func:`upspu_pin.design.files.read_regular_file`): a regular file only, at
most :data:`PATH_FILE_LIMIT` bytes, UTF-8; a bad cell is refused with its
row (counting the header as row 1) and column.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.axes import resolve_axis
from upspu_pin.description.robot import Robot
from upspu_pin.design.files import read_regular_file
from upspu_pin.errors import ModelFileError, UpspuError
from upspu_pin.hybrid.kinematics import resolve_coordinate
from upspu_pin.hybrid.mount import HybridRobot

#: The largest path file read [bytes] (some 100 bytes a row: a million rows).
PATH_FILE_LIMIT = 128 << 20
#: The wrench columns, in [F; M] order [N, N·m].
WRENCH_COLUMNS = ("fx", "fy", "fz", "mx", "my", "mz")


@dataclass(frozen=True)
class PathTable:
    """A path read from a table.

    Attributes:
        coordinates: The coordinates' names, the robot's order.
        targets: (N, n) targets [m, rad].
        wrench: (N, 6) wrench per row [N, N·m], or None when the table has no wrench columns.
    """

    coordinates: tuple[str, ...]
    targets: np.ndarray
    wrench: np.ndarray | None


def coordinate_names(robot: Robot | HybridRobot) -> tuple[str, ...]:
    """The coordinates of a target: passive joints, then a hybrid machine's arm joints."""
    return robot.coordinates if isinstance(robot, HybridRobot) else robot.passive_joints


def resolve_name(robot: Robot | HybridRobot, name: str) -> str:
    """The coordinate that ``name`` means (passive joint, alias or arm joint).

    Raises:
        UnknownNameError: No coordinate answers to it (the error lists them).
    """
    if isinstance(robot, HybridRobot):
        return resolve_coordinate(robot, name)
    return resolve_axis(robot, name)


def read_path(robot: Robot | HybridRobot, path: str | os.PathLike[str]) -> PathTable:
    """The path in the CSV file ``path`` (see the module for its columns).

    Raises:
        ModelFileError: Not a regular readable file, too large, not UTF-8, no
            header or no rows, a missing or unknown or repeated column, or a cell
            that is not a finite number (the error names its row and column).
    """
    shown = os.fspath(path)
    data = read_regular_file(path, limit=PATH_FILE_LIMIT, what="a path table (CSV)")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ModelFileError(shown, f"not UTF-8 text (byte {exc.start})") from None
    rows = [row for row in csv.reader(io.StringIO(text)) if any(cell.strip() for cell in row)]
    if len(rows) < 2:
        raise ModelFileError(shown, "a path table needs a header row and at least one row of targets")
    return parse_path(robot, rows[0], rows[1:], source=shown)


def parse_path(
    robot: Robot | HybridRobot, header: Sequence[str], rows: Sequence[Sequence[str]], *, source: str
) -> PathTable:
    """A path from a header and rows of text cells (what :func:`read_path` reads).

    Raises:
        ModelFileError: As :func:`read_path`.
    """
    names = coordinate_names(robot)
    columns: dict[str, int] = {}
    for j, raw in enumerate(header):
        key = raw.strip()
        if key.lower() in WRENCH_COLUMNS:
            name = key.lower()
        else:
            try:
                name = resolve_name(robot, key)
            except UpspuError as exc:
                raise ModelFileError(source, f"column {j + 1} {key!r} is neither a coordinate nor a "
                                     f"wrench column ({', '.join(names + WRENCH_COLUMNS)}): {exc}") from None
        if name in columns:
            raise ModelFileError(source, f"column {j + 1} {key!r} repeats {name}")
        columns[name] = j
    missing = [n for n in names if n not in columns]
    if missing:
        raise ModelFileError(source, f"the header lacks the coordinate column(s) {', '.join(missing)}; "
                             f"it needs {', '.join(names)} [m, rad]")
    values = np.zeros((len(rows), len(header)))
    for i, row in enumerate(rows):
        if len(row) != len(header):
            raise ModelFileError(source, f"row {i + 2} has {len(row)} cells; the header has {len(header)}")
        for j, cell in enumerate(row):
            values[i, j] = _number(cell, source=source, row=i + 2, column=header[j].strip())
    targets = values[:, [columns[n] for n in names]]
    wrench = None
    if any(c in columns for c in WRENCH_COLUMNS):
        wrench = np.zeros((len(rows), 6))
        for c, name in enumerate(WRENCH_COLUMNS):
            if name in columns:
                wrench[:, c] = values[:, columns[name]]
    return PathTable(tuple(names), targets, wrench)


def _number(cell: str, *, source: str, row: int, column: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ModelFileError(source, f"row {row}, column {column!r}: {cell.strip()[:40]!r} is not a "
                             "finite number (SI units: m, rad, N, N·m)")
    return value


def table_text(header: Sequence[str], rows: np.ndarray) -> str:
    """CSV text: the header and one line per row, each number with 17 significant digits."""
    lines = [",".join(header)]
    lines += [",".join(f"{v:.17g}" for v in row) for row in rows]
    return "\n".join(lines) + "\n"
