"""``upspu-pin optimize PROBLEM.toml --out DIR``: design optimisation from a problem file.

The problem file (:mod:`upspu_pin.design.problem_file`), the run options,
their size (the design limit, ``--max-designs``) and DIR are checked before
anything is made: a bad input is one error line, exit 2, and DIR is not
created. Without ``--resume``, DIR must not hold an earlier run's files (its
checkpoint or results): they are never replaced or mixed with a new run's;
pass ``--resume`` to continue that run, or choose another folder. The run
(:func:`upspu_pin.design.optimize`) shows a progress bar on standard error,
checkpoints to ``DIR/checkpoint.json`` after every generation (data only;
``--resume`` continues from it) and writes, each file atomically:

* ``front.csv`` and ``front.json``: the Pareto-optimal designs, with their
  index into the evaluations, generator parameters, objectives and
  constraints (front.json also the problem's names and, per design, the
  ``upspu-pin view`` command that shows it);
* ``evaluations.csv``: every evaluated design, feasible or not, and why not;
* ``history.json``: per generation, evaluations, front size and best values;
* ``front.png`` and ``traces.png``: the Pareto front and the parameter traces,
  and ``chosen_map.png``, the compliance map of the chosen design (when the
  front is not empty), unless ``--no-plots`` (matplotlib needed).

Column names carry their units (``worst_compliance [sum of m/N and rad/(N·m)]``,
``rb [m]``): :func:`column_labels`.

:func:`front_design` reads a design of a written front back by its index.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

from upspu_pin.batch.progress import ProgressBar
from upspu_pin.cli.options import add_limit, make_folder
from upspu_pin.cli.text import json_text
from upspu_pin.design.files import FRONT_FILE_LIMIT, read_regular_file
from upspu_pin.design.optimize import OptimizationResult, check_options, optimize
from upspu_pin.design.problem import PARAMETER_UNITS, parameter_label
from upspu_pin.design.problem_file import read_problem
from upspu_pin.errors import ModelFileError, OutputError, ParameterError
from upspu_pin.io.atomic import atomic_write_text

#: The checkpoint's file name in DIR.
CHECKPOINT = "checkpoint.json"
#: The pickled checkpoint of older versions: never read (a pickle can run code), never replaced.
OLD_CHECKPOINT = "checkpoint.pkl"
#: The results a run writes into DIR.
OUTPUTS = ("front.csv", "front.json", "evaluations.csv", "history.json", "front.png", "traces.png",
           "chosen_map.png")


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "optimize",
        help="optimise a design (NSGA-II, DE, ...) from a TOML problem file; write the front and plots",
        description="Read the problem (variant, parameters with bounds or choices, objectives, "
        "constraints, task workspace, [run] options) from PROBLEM.toml, optimise it and write "
        "front.csv, front.json, evaluations.csv, history.json, front.png, traces.png and "
        f"chosen_map.png (the chosen design's compliance map), and {CHECKPOINT}, into DIR. "
        "See docs/design.md for the file's format.",
    )
    p.add_argument("problem", metavar="PROBLEM.toml", help="the problem file")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder for the results (created; it must not hold an earlier run's files "
                   "unless --resume)")
    p.add_argument("--resume", action="store_true",
                   help=f"continue the run of DIR/{CHECKPOINT} (written after every generation)")
    add_limit(p, "--max-designs", "designs evaluated (evaluations, population)")
    p.add_argument("--evaluations", type=int, metavar="N", help="override [run] evaluations")
    p.add_argument("--seed", type=int, metavar="S", help="override [run] seed")
    p.add_argument("--no-plots", action="store_true", help="do not draw front.png and traces.png")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Check everything, optimise with a progress bar, write the results."""
    if not args.out.strip():
        raise ParameterError("--out", args.out, "a folder name (an empty one would write into the "
                             "current folder; give . for that on purpose)")
    problem, options = read_problem(args.problem)
    evaluations = options.evaluations if args.evaluations is None else args.evaluations
    seed = options.seed if args.seed is None else args.seed
    check_options(problem, evaluations=evaluations, population=options.population,
                  offspring=options.offspring, seed=seed, algorithm=options.algorithm,
                  max_designs=args.max_designs)
    out = Path(args.out)
    checkpoint = out / CHECKPOINT
    check_folder(out, resume=args.resume)
    if not args.no_plots:
        from upspu_pin.figures.style import pyplot

        pyplot()  # matplotlib missing: say so now, not after the run
    make_folder(out)
    bar = ProgressBar(f"optimize {problem.variant}")
    try:
        result = optimize(problem, evaluations=evaluations, population=options.population,
                          offspring=options.offspring, algorithm=options.algorithm, seed=seed,
                          checkpoint=checkpoint, resume=args.resume,
                          progress=None if args.no_progress else bar, max_designs=args.max_designs)
    finally:
        bar.close()
    write_results(result, out, plots=not args.no_plots)
    print(f"{out}: {len(result.X)} designs evaluated, {int(result.feasible.sum())} feasible, "
          f"{len(result.front)} on the front", file=sys.stderr)
    return 0 if len(result.front) else 1


def check_folder(out: Path, *, resume: bool) -> None:
    """Refuse a DIR that would mix or lose runs (see the module); nothing is made.

    Raises:
        ParameterError: ``resume`` without a checkpoint in ``out``, or an earlier
            run's files in ``out`` without ``resume``.
        OutputError: ``out`` is not a folder (a file, a device, a dangling
            link...: the message of :func:`make_folder` says which).
    """
    if os.path.lexists(out) and not out.is_dir():
        make_folder(out)  # raises, naming what is there; it makes nothing where something is
        raise OutputError(str(out), "it is not a folder")
    if resume:
        if os.path.lexists(out / CHECKPOINT):
            return
        old = f" ({OLD_CHECKPOINT} of an older version is a pickle, which upspu-pin never reads: it could " \
            "run code; start a new run in another folder)" if os.path.lexists(out / OLD_CHECKPOINT) else ""
        raise ParameterError("--resume", str(out), f"a folder holding {CHECKPOINT} from an earlier run{old}")
    found = [name for name in (CHECKPOINT, OLD_CHECKPOINT, *OUTPUTS) if os.path.lexists(out / name)]
    if found:
        if CHECKPOINT in found:
            advice = "pass --resume to continue that run, or choose another folder"
        elif OLD_CHECKPOINT in found:  # never read (see above): --resume would refuse it
            advice = f"that run cannot be resumed ({OLD_CHECKPOINT} is a pickle of an older version, " \
                "which upspu-pin never reads); choose another folder"
        else:  # results without a checkpoint: nothing to resume from
            advice = "that run has no checkpoint to resume from; choose another folder"
        raise ParameterError("--out", str(out), f"a folder without an earlier run's files (it holds "
                             f"{', '.join(found)}): {advice}, or remove them yourself")


def write_results(result: OptimizationResult, out: Path, *, plots: bool = True) -> None:
    """Write the files of the module's list into ``out`` (which exists), each atomically."""
    rows = [_row(result, int(i)) for i in range(len(result.X))]
    front = [rows[int(i)] for i in result.front]
    atomic_write_text(out / "front.csv", _csv(result, front))
    atomic_write_text(out / "evaluations.csv", _csv(result, rows))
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
        path = out / name
        atomic_write_text(path, json_text(_finite(data), where=str(path), indent=1) + "\n")
    if plots:
        from upspu_pin.figures.design_plots import save_design_plots

        save_design_plots(out, X=result.X, objectives=result.objectives, feasible=result.feasible,
                          front=result.front,
                          parameter_names=[parameter_label(n) for n in result.parameter_names],
                          objective_names=[o.label for o in result.problem.objectives])
        if len(result.front):
            save_chosen_map(result, out / "chosen_map.png")


def chosen_design(result: OptimizationResult) -> int:
    """The front design nearest the ideal point, each objective scaled to its range on the front.

    Returns an index into ``result.X`` (the knee of the front; with one
    objective, the best design).
    """
    signs = np.array([-1.0 if o.sense == "max" else 1.0 for o in result.problem.objectives])
    F = result.objectives[result.front] * signs
    span = F.max(axis=0) - F.min(axis=0)
    scaled = (F - F.min(axis=0)) / np.where(span > 0, span, 1.0)
    return int(result.front[int(np.argmin(np.linalg.norm(scaled, axis=1)))])


def save_chosen_map(result: OptimizationResult, path: Path) -> None:
    """The chosen design's TSM compliance-trace map over the two widest axes of its task workspace.

    The other passive coordinates are fixed at their median over the workspace.
    """
    from upspu_pin.description.load import load
    from upspu_pin.figures.design_plots import save_chosen_map as save
    from upspu_pin.figures.maps import stiffness_map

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
        return
    joints = robot.passive_joints
    x, y = order[0], order[1]
    fixed = {joints[i]: float(np.median(workspace[:, i])) for i in range(robot.n) if i not in (x, y)}
    result_map = stiffness_map(robot, x=(joints[x], float(lo[x]), float(hi[x]), 41),
                               y=(joints[y], float(lo[y]), float(hi[y]), 41), fixed=fixed,
                               quantity="tsm_C_trace")
    values = ", ".join(f"{k} = {v:.4g} {PARAMETER_UNITS.get(k, '')}".rstrip() if isinstance(v, float)
                       else f"{k} = {v}" for k, v in params.items())
    what = "the best design" if len(result.problem.objectives) == 1 else \
        "the front's design nearest the ideal point"
    save(result_map, path, title=f"Chosen design ({what}; evaluation {chosen}) of "
         f"{result.problem.variant}:\n{values}")


def front_design(path: str | Path, index: int) -> tuple[str, dict[str, object]]:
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
    try:
        doc = json.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        reason = "it is nested too deep" if isinstance(exc, RecursionError) else f"not JSON: {exc}"
        raise ModelFileError(str(path), f"not a front.json of upspu-pin optimize ({reason})") from None
    front = doc.get("front") if isinstance(doc, dict) else None
    variant = doc.get("variant") if isinstance(doc, dict) else None
    if not (isinstance(variant, str) and isinstance(front, list)
            and all(isinstance(d, dict) and isinstance(d.get("params"), dict) for d in front)):
        raise ModelFileError(str(path), f"not a front.json of upspu-pin optimize (expected {shape})")
    if isinstance(index, bool) or not (isinstance(index, int) and 0 <= index < len(front)):
        raise ParameterError("index", index, f"a design of the front, 0 to {len(front) - 1}"
                             if front else "a design of the front (it is empty)")
    params = front[index]["params"]
    for name, value in params.items():
        if not (isinstance(value, (str, int, float)) and not isinstance(value, bool)):
            raise ModelFileError(str(path), f"not a front.json of upspu-pin optimize (design {index}'s "
                                 f"parameter {name} is a {type(value).__name__}, expected a number or "
                                 "a code)")
    return variant, dict(params)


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


def column_labels(result: OptimizationResult) -> list[str]:
    """The header of front.csv and evaluations.csv: every name with its unit (see the module)."""
    problem = result.problem
    return ["index", *(parameter_label(n) for n in result.parameter_names),
            *(o.label for o in problem.objectives),
            *(f"constraint_{c.label}" for c in problem.constraints), "feasible", "error"]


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
