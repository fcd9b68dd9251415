"""Text output of the CLI: a JSON payload rendered as aligned tables, nothing more and nothing less.

The text of ``stiffness`` and ``statics`` is drawn from the very dictionary
that ``--json`` prints, so the two always show the same content:

* a number, a string or a flat mapping of them is one line ``key: value``;
* a list of numbers is a one-row table, a list of lists a matrix table;
  their rows and columns are labelled by the command's ``labels`` (by key),
  else by a sibling ``<key>_axes`` entry, else (square matrices) by the
  section's ``axes``, else with 1, 2, ...;
* a mapping of anything else is a section, its title the key path.

The units of a matrix are a string beside it (``tangent_K_units``) or in the
payload's ``units`` mapping (``units.tsm.K``), from :func:`block_units`: the
unit of each block, named by the units of its row and column coordinates
(``N [m, rad]``: a row in m, a column in rad).

Numbers are printed with 6 significant digits (``.6g``; ``-0`` as ``0``). In
a table every column is as wide as its widest cell (header included) and
right-aligned, with two blanks between columns, so no signs or exponents run
together.

The JSON itself is made by :func:`json_text`, for every subcommand: strict
JSON, never ``NaN`` or ``Infinity``; a value that is not finite is an
:class:`~upspu_pin.errors.OutputError` naming the quantity.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from upspu_pin.io.json_text import json_text
from upspu_pin.kinematics.jacobians import TWIST_AXES

#: Digits of every printed number.
DIGITS = 6
_GAP = "  "


def format_value(value: Any) -> str:
    """A scalar as text: numbers with :data:`DIGITS` significant digits, None as ``-``."""
    if value is None:
        return "-"
    if isinstance(value, (bool, str)):
        return str(value)
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return "nan" if math.isnan(value) else f"{value + 0.0:.{DIGITS}g}"  # + 0.0: -0 is 0
    return str(value)


def table(
    rows: Sequence[Sequence[Any]],
    *,
    row_labels: Sequence[str] | None = None,
    col_labels: Sequence[str] | None = None,
    indent: str = "  ",
) -> list[str]:
    """Lines of an aligned table: each column as wide as its widest cell, right-aligned."""
    cells = [[format_value(v) for v in row] for row in rows]
    ncol = max((len(r) for r in cells), default=0)
    header = list(col_labels) if col_labels is not None else None
    widths = [max([len(r[i]) for r in cells if i < len(r)] + ([len(header[i])] if header else []))
              for i in range(ncol)]
    labels = list(row_labels) if row_labels is not None else [""] * len(cells)
    lw = max((len(s) for s in labels), default=0)
    lines = []
    if header:
        lines.append(indent + " " * lw + "".join(_GAP + h.rjust(w) for h, w in zip(header, widths)))
    for label, row in zip(labels, cells):
        lines.append(indent + label.ljust(lw) + "".join(_GAP + c.rjust(w) for c, w in zip(row, widths)))
    return [line.rstrip() for line in lines]


#: Labels of a payload's matrices and vectors, by key: one sequence for rows and columns, or (rows, columns).
Labels = Mapping[str, "Sequence[str] | tuple[Sequence[str], Sequence[str]]"]


def render(payload: Mapping[str, Any], *, labels: Labels | None = None) -> str:
    """The text of a JSON payload (see the module doc).

    Args:
        payload: The dictionary that ``--json`` prints.
        labels: Key (last part) to a label list (a vector's entries, a matrix's
            rows and columns) or to ``(row_labels, column_labels)``.
    """
    return "\n".join(_section(payload, "", labels or {})) + "\n"


def print_answer(payload: Mapping[str, Any], *, as_json: bool, labels: Labels | None = None) -> None:
    """Print ``payload`` as one JSON object (``--json``), or as text with the same content."""
    if as_json:
        print(json_text(payload))
    else:
        print(render(payload, labels=labels), end="")


def _section(node: Mapping[str, Any], path: str, labels: Labels) -> list[str]:
    lines: list[str] = []
    for key, value in node.items():
        name = f"{path}{key}"
        if _is_scalar(value):
            lines.append(f"{name}: {format_value(value)}")
        elif isinstance(value, Mapping) and all(_is_scalar(v) for v in value.values()):
            lines.append(f"{name}: " + ", ".join(f"{k}={format_value(v)}" for k, v in value.items()))
        elif isinstance(value, Mapping):
            lines += ["", f"[{name}]", *_section(value, f"{name}.", labels)]
        elif isinstance(value, list) and not value:
            lines.append(f"{name}: (none)")
        elif _is_matrix(value):
            rows, cols = _matrix_labels(node, key, labels, len(value), len(value[0]))
            lines += [f"{name}:", *table(value, row_labels=rows, col_labels=cols)]
        elif isinstance(value, list) and all(_is_scalar(v) for v in value):
            if all(isinstance(v, str) for v in value):
                lines.append(f"{name}: " + ", ".join(value))
            else:
                _, cols = _matrix_labels(node, key, labels, 1, len(value))
                lines += [f"{name}:", *table([value], row_labels=[""], col_labels=cols)]
        else:
            lines.append(f"{name}: {value}")
    return lines


def _matrix_labels(node: Mapping[str, Any], key: str, labels: Labels, nrow: int, ncol: int
                   ) -> tuple[list[str], list[str]]:
    hint = labels.get(key)
    if isinstance(hint, tuple) and len(hint) == 2 and not isinstance(hint[0], str):
        rows, cols = list(hint[0]), list(hint[1])
    elif hint is not None:
        rows = cols = [str(h) for h in hint]
    else:
        own: Any = node.get(f"{key}_axes")
        axes: Any = own if _is_labels(own) else node.get("axes") if nrow == ncol else None
        rows = cols = [str(a) for a in axes] if _is_labels(axes) else []
    rows = rows if len(rows) == nrow else _numbers(nrow)
    cols = cols if len(cols) == ncol else _numbers(ncol)
    return rows, cols


def _is_labels(value: Any) -> bool:
    return isinstance(value, list) and bool(value) and all(isinstance(s, str) for s in value)


def _is_scalar(value: Any) -> bool:
    return value is None or isinstance(value, (bool, int, float, str))


def _is_matrix(value: Any) -> bool:
    return (isinstance(value, list) and bool(value) and all(isinstance(r, list) and r for r in value)
            and len({len(r) for r in value}) == 1
            and all(_is_scalar(v) and not isinstance(v, str) for r in value for v in r))


def _numbers(n: int) -> list[str]:
    return [str(i + 1) for i in range(n)]


#: The unit of a matrix entry by the units of its row and column coordinates
#: (m or rad; a column of a compliance is the force or moment conjugate to its
#: coordinate, N or N·m), as the models define them (docs/models.md).
BLOCK_UNITS: dict[str, dict[tuple[str, str], str]] = {
    "stiffness": {("m", "m"): "N/m", ("m", "rad"): "N", ("rad", "m"): "N", ("rad", "rad"): "N·m/rad"},
    "compliance": {("m", "m"): "m/N", ("m", "rad"): "1/N", ("rad", "m"): "rad/N",
                   ("rad", "rad"): "rad/(N·m)"},
    "jacobian": {("m", "m"): "1", ("m", "rad"): "m/rad", ("rad", "m"): "rad/m", ("rad", "rad"): "1"},
}
#: The units of the Cartesian axes (:data:`~upspu_pin.kinematics.jacobians.TWIST_AXES`).
TWIST_UNITS = ("m", "m", "m", "rad", "rad", "rad")


def block_units(kind: str, rows: Sequence[str], cols: Sequence[str] | None = None) -> str:
    """The units of a matrix's blocks, e.g. ``N/m [m, m]; N [m, rad], [rad, m]; N·m/rad [rad, rad]``.

    Args:
        kind: ``"stiffness"`` (force per displacement), ``"compliance"``
            (displacement per force) or ``"jacobian"`` (row rate per column rate).
        rows: The unit (m or rad) of each row's coordinate.
        cols: The same for the columns (default: ``rows``).
    """
    table = BLOCK_UNITS[kind]
    groups: dict[str, list[str]] = {}
    pairs = dict.fromkeys((r, c) for r in rows for c in (rows if cols is None else cols))
    for pair in pairs:
        groups.setdefault(table[pair], []).append(f"[{pair[0]}, {pair[1]}]")
    return "; ".join(f"{unit} {', '.join(blocks)}" for unit, blocks in groups.items())


def pose_labels(passive_joints: Sequence[str], m: int) -> dict[str, Any]:
    """The labels of the CLI's payloads: per leg, per passive joint, per Cartesian axis."""
    legs = [f"leg{i + 1}" for i in range(m)]
    joints = list(passive_joints)
    twist = list(TWIST_AXES)
    return {
        "q": joints, "q_loaded": joints, "leg_lengths": legs, "rest_lengths": legs,
        "actuator_forces": legs, "k": legs, "c": legs, "k_prime": legs, "effective_k": legs,
        "J": (legs, joints), "sigma": [f"sigma{i + 1}" for i in range(len(joints))],
        "wrench": ["fx", "fy", "fz", "mx", "my", "mz"],
        "C_cartesian": (twist, twist), "tangent_C_cartesian": (twist, twist),
    }
