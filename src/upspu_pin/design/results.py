"""An optimisation's results as files, its chosen design, and a written front read back.

* :func:`write_results`: the data files of a run (:data:`DATA_FILES`), each
  written atomically: ``front.csv`` and ``front.json`` (the Pareto-optimal
  designs, with their index into the evaluations, generator parameters,
  objectives and constraints; front.json also the problem's names and, per
  design, the ``upspu-pin view`` command that shows it), ``evaluations.csv``
  (every evaluated design, feasible or not, and why not) and
  ``history.json`` (per generation, evaluations, front size and best values);
* :func:`column_labels`: the CSV header, every name with its unit
  (``worst_compliance [sum of m/N and rad/(N·m)]``, ``rb [m]``);
* :func:`chosen_design`: the front design nearest the ideal point;
* :func:`chosen_map`: what the chosen design's compliance map shows (the
  robot, its two axes, the fixed coordinates, the title); drawing it is
  :func:`upspu_pin.figures.design_plots.save_chosen_map`'s;
* :func:`front_design`: a design of a written ``front.json`` by its index.

Every function here is safe to call from several threads (no shared state).
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.design.files import FRONT_FILE_LIMIT, read_regular_file
from upspu_pin.design.optimize import OptimizationResult
from upspu_pin.design.problem import PARAMETER_UNITS, parameter_label
from upspu_pin.errors import ModelFileError, ParameterError
from upspu_pin.io.atomic import atomic_write_text
from upspu_pin.io.json_text import json_text

#: The data files :func:`write_results` writes.
DATA_FILES = ("front.csv", "front.json", "evaluations.csv", "history.json")
#: Samples per axis of the chosen design's map.
CHOSEN_MAP_SAMPLES = 41


@dataclass(frozen=True)
class ChosenMap:
    """What the chosen design's map shows: the TSM compliance trace over two passive axes.

    Attributes:
        index: The chosen design's index into the evaluations.
        robot: The chosen design's robot.
        x: ``(joint, lo, hi, samples)`` of the x axis [m or rad].
        y: The same for the y axis.
        fixed: The other passive coordinates [m or rad] (their median over the workspace).
        quantity: The map's quantity (``tsm_C_trace``).
        title: The title: which design it is and its parameters (not its generated name).
    """

    index: int
    robot: Robot
    x: tuple[str, float, float, int]
    y: tuple[str, float, float, int]
    fixed: dict[str, float]
    quantity: str
    title: str


def write_results(result: OptimizationResult, out: str | os.PathLike[str]) -> list[Path]:
    """Write the :data:`DATA_FILES` of ``result`` into the folder ``out`` (which exists), each atomically.

    A number that is not finite is written as its repr (``nan``, ``inf``) in
    the CSVs and as ``null`` in the JSON files (JSON has neither).

    Returns:
        The paths written, in the order of :data:`DATA_FILES`.

    Raises:
        OutputError: A file cannot be written.
    """
    folder = Path(out)
    rows = evaluation_rows(result)
    front = [rows[int(i)] for i in result.front]
    atomic_write_text(folder / "front.csv", _csv(result, front))
    atomic_write_text(folder / "evaluations.csv", _csv(result, rows))
    payload = {
        "variant": result.problem.variant,
        "algorithm": result.algorithm,
        "seed": result.seed,
        "evaluations": len(result.X),
        "parameters": list(result.parameter_names),
        "parameter_units": {n: PARAMETER_UNITS.get(n, "") for n in result.parameter_names},
        "objectives": [{"name": o.name, "sense": o.sense, "model": o.model, "measure": o.measure,
                        "unit": o.unit} for o in result.problem.objectives],
        "constraints": [{"name": c.name, "bound": c.bound, "unit": c.unit}
                        for c in result.problem.constraints],
        "front": [dict(row, view=_view_command(result, row["params"])) for row in front],
    }
    for name, data in (("front.json", payload), ("history.json", list(result.history))):
        path = folder / name
        atomic_write_text(path, json_text(_finite(data), where=str(path), indent=1) + "\n")
    return [folder / name for name in DATA_FILES]


def chosen_design(result: OptimizationResult) -> int:
    """The front design nearest the ideal point, each objective scaled to its range on the front.

    Returns an index into ``result.X`` (the knee of the front; with one
    objective, the best design).

    Raises:
        ParameterError: The front is empty (no design is feasible).
    """
    if not len(result.front):
        raise ParameterError("result", "an empty front", "a result with a feasible design on its front")
    signs = np.array([-1.0 if o.sense == "max" else 1.0 for o in result.problem.objectives])
    F = result.objectives[result.front] * signs
    span = F.max(axis=0) - F.min(axis=0)
    scaled = (F - F.min(axis=0)) / np.where(span > 0, span, 1.0)
    return int(result.front[int(np.argmin(np.linalg.norm(scaled, axis=1)))])


def chosen_map(result: OptimizationResult) -> ChosenMap | None:
    """The chosen design's TSM compliance-trace map over the two widest axes of its task workspace.

    The widths are relative to each passive joint's range; the other passive
    coordinates are fixed at their median over the workspace.

    Returns:
        The map's definition, or None when the front is empty or the task
        workspace varies along fewer than two axes (nothing to map).
    """
    from upspu_pin.description.load import load

    if not len(result.front):
        return None
    chosen = chosen_design(result)
    params = result.design(chosen)
    robot = load(result.problem.variant, **params)
    workspace = result.problem.workspace
    if not isinstance(workspace, np.ndarray):
        workspace = np.asarray(workspace[robot.params.passive if robot.params else next(iter(workspace))])
    lo, hi = workspace.min(axis=0), workspace.max(axis=0)
    width = (hi - lo) / np.maximum(robot.geometry.upper - robot.geometry.lower, 1e-12)
    order = [int(i) for i in np.argsort(-width, kind="stable")]
    if width[order[1]] <= 0:  # a task workspace of fewer than two varying axes: nothing to map
        return None
    joints = robot.passive_joints
    x, y = order[0], order[1]
    fixed = {joints[i]: float(np.median(workspace[:, i])) for i in range(robot.n) if i not in (x, y)}
    values = ", ".join(f"{k} = {v:.4g} {PARAMETER_UNITS.get(k, '')}".rstrip() if isinstance(v, float)
                       else f"{k} = {v}" for k, v in params.items())
    what = "the best design" if len(result.problem.objectives) == 1 else \
        "the front's design nearest the ideal point"
    return ChosenMap(
        index=chosen, robot=robot,
        x=(joints[x], float(lo[x]), float(hi[x]), CHOSEN_MAP_SAMPLES),
        y=(joints[y], float(lo[y]), float(hi[y]), CHOSEN_MAP_SAMPLES), fixed=fixed,
        quantity="tsm_C_trace",
        title=f"Chosen design ({what}; evaluation {chosen}) of {result.problem.variant}:\n{values}",
    )


def front_design(path: str | os.PathLike[str], index: int) -> tuple[str, dict[str, object]]:
    """The variant and generator parameters of design ``index`` of a written front (``front.json``).

    ``index`` counts the front's designs (0 is the first row of front.csv).
    The file is read as :func:`~upspu_pin.design.files.read_regular_file`
    reads (a regular file, bounded) and its shape checked.

    Raises:
        ModelFileError: The file cannot be read, is not a regular file, is too
            large, or is not a front (not JSON, nested too deep, another shape).
        ParameterError: No such index.
    """
    data = read_regular_file(path, limit=FRONT_FILE_LIMIT, what="a front.json")
    shape = 'an object {"variant": NAME, "front": [{"params": {NAME: VALUE, ...}}, ...]}'
    where = os.fspath(path)
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        reason = "it is nested too deep" if isinstance(exc, RecursionError) else f"not JSON: {exc}"
        raise ModelFileError(where, f"not a front.json of upspu-pin optimize ({reason})") from None
    front = doc.get("front") if isinstance(doc, dict) else None
    variant = doc.get("variant") if isinstance(doc, dict) else None
    if not (isinstance(variant, str) and isinstance(front, list)
            and all(isinstance(d, dict) and isinstance(d.get("params"), dict) for d in front)):
        raise ModelFileError(where, f"not a front.json of upspu-pin optimize (expected {shape})")
    if isinstance(index, bool) or not (isinstance(index, int) and 0 <= index < len(front)):
        raise ParameterError("index", index, f"a design of the front, 0 to {len(front) - 1}"
                             if front else "a design of the front (it is empty)")
    params = front[index]["params"]
    for name, value in params.items():
        if not (isinstance(value, (str, int, float)) and not isinstance(value, bool)):
            raise ModelFileError(where, f"not a front.json of upspu-pin optimize (design {index}'s "
                                 f"parameter {name} is a {type(value).__name__}, expected a number or "
                                 "a code)")
    return variant, dict(params)


def column_labels(result: OptimizationResult) -> list[str]:
    """The header of front.csv and evaluations.csv: every name with its unit (see the module)."""
    problem = result.problem
    return ["index", *(parameter_label(n) for n in result.parameter_names),
            *(o.label for o in problem.objectives),
            *(f"constraint_{c.label}" for c in problem.constraints), "feasible", "error"]


def evaluation_rows(result: OptimizationResult, *, front: bool = False) -> list[dict[str, Any]]:
    """The rows of evaluations.csv (or, with ``front``, of front.csv, in its order), as dicts.

    Each row: ``index``, ``params`` (decoded), ``objectives`` and ``constraints`` by name,
    ``feasible``, ``error``.
    """
    indices = result.front if front else range(len(result.X))
    return [_row(result, int(i)) for i in indices]


def _row(result: OptimizationResult, i: int) -> dict[str, Any]:
    problem = result.problem
    return {
        "index": i,
        "params": result.design(i),
        "objectives": {o: float(v) for o, v in zip(result.objective_names, result.objectives[i])},
        "constraints": {c.name: float(v) for c, v in zip(problem.constraints, result.constraints[i])},
        "feasible": bool(result.feasible[i]),
        "error": result.errors[i],
    }


def _csv(result: OptimizationResult, rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(column_labels(result))
    for r in rows:
        writer.writerow([r["index"], *r["params"].values(), *(repr(v) for v in r["objectives"].values()),
                         *(repr(v) for v in r["constraints"].values()), int(r["feasible"]), r["error"]])
    return buffer.getvalue()


def _view_command(result: OptimizationResult, params: dict[str, object]) -> str:
    items = " ".join(f"--param {k}={v!r}" if isinstance(v, float) else f"--param {k}={v}"
                     for k, v in params.items())
    return f"upspu-pin view {result.problem.variant} {items}"


def _finite(value: Any) -> Any:
    """NaN and infinities to None (JSON has neither)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value
