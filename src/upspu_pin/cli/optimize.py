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
``rb [m]``). The files, the chosen design and reading a front back
(:func:`~upspu_pin.design.results.front_design`) are
:mod:`upspu_pin.design.results`'s; this module parses the flags and draws.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from upspu_pin.batch.progress import ProgressBar
from upspu_pin.cli.options import add_limit, make_folder
from upspu_pin.design.optimize import OptimizationResult, check_options, optimize
from upspu_pin.design.problem import parameter_label
from upspu_pin.design.problem_file import read_problem
from upspu_pin.design.results import DATA_FILES, chosen_map, write_results
from upspu_pin.errors import OutputError, ParameterError

#: The checkpoint's file name in DIR.
CHECKPOINT = "checkpoint.json"
#: The pickled checkpoint of older versions: never read (a pickle can run code), never replaced.
OLD_CHECKPOINT = "checkpoint.pkl"
#: The results a run writes into DIR: the data files, then the plots.
OUTPUTS = (*DATA_FILES, "front.png", "traces.png", "chosen_map.png")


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
    write_results(result, out)
    if not args.no_plots:
        save_plots(result, out)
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


def save_plots(result: OptimizationResult, out: Path) -> None:
    """Draw front.png and traces.png, and chosen_map.png when there is a map to draw (matplotlib needed)."""
    from upspu_pin.figures.design_plots import save_chosen_map, save_design_plots
    from upspu_pin.figures.maps import stiffness_map

    save_design_plots(out, X=result.X, objectives=result.objectives, feasible=result.feasible,
                      front=result.front,
                      parameter_names=[parameter_label(n) for n in result.parameter_names],
                      objective_names=[o.label for o in result.problem.objectives])
    chosen = chosen_map(result)
    if chosen is not None:
        drawn = stiffness_map(chosen.robot, x=chosen.x, y=chosen.y, fixed=chosen.fixed,
                              quantity=chosen.quantity)
        save_chosen_map(drawn, out / "chosen_map.png", title=chosen.title)
