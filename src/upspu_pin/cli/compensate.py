"""``upspu-pin compensate``: the commanded leg lengths that make the loaded machine land on a path.

Reads PATH.csv (:mod:`upspu_pin.accuracy.paths`), calls
:func:`upspu_pin.accuracy.compensate` and writes COMMANDS.csv
(:meth:`~upspu_pin.accuracy.Compensation.table`; columns and units in
docs/compensation.md). Prints a summary (text, or ``--json``); a progress bar
on standard error when it is a terminal.
"""

from __future__ import annotations

import argparse
import sys
import time

from upspu_pin.accuracy.compensation import COMPENSATION_TOL, compensate
from upspu_pin.batch.progress import ProgressBar
from upspu_pin.cli.options import scalar_or_list
from upspu_pin.cli.path_options import add_path_options, machine, path_and_wrench, write_table
from upspu_pin.cli.text import print_answer
from upspu_pin.hybrid.mount import HybridRobot


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "compensate",
        help="commanded leg lengths that make the loaded machine land on a path (compliance compensation)",
        description="For each target of PATH.csv, the commanded (unloaded) leg lengths -- and arm joint "
        "values with --mount -- such that the equilibrium under the load (nonlinear statics) is the "
        "target, checked by solving the statics from the commands; and the error without compensation. "
        "Writes COMMANDS.csv (columns index, the target, command_<leg> [m], command_<arm joint>, fx..mz, "
        "uncompensated_dx..rz and residual_dx..rz [m, rad], preload_<i> [N] for a redundant robot).",
    )
    add_path_options(p)
    p.add_argument("--out", required=True, metavar="COMMANDS.csv", help="the commands table to write")
    p.add_argument("--no-uncompensated", action="store_true",
                   help="skip the uncompensated error (faster; also for targets the uncompensated "
                        "machine cannot carry)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compensate, write COMMANDS.csv and print the summary."""
    robot = machine(args)
    table, wrench = path_and_wrench(robot, args)
    name = (robot.parallel if isinstance(robot, HybridRobot) else robot).name
    bar = ProgressBar(f"compensate {name}")
    start = time.perf_counter()
    try:
        comp = compensate(robot, table.targets, wrench=wrench, k=scalar_or_list(args.k),
                          uncompensated=not args.no_uncompensated, progress=bar)
    finally:
        bar.close()
    seconds = time.perf_counter() - start
    header, rows = comp.table()
    write_table(args.out, header, rows)
    payload = {
        "model": name, "out": args.out, "columns": header, "point": comp.point, "frame": comp.frame,
        "legs": list(comp.legs), "k": comp.k.tolist(), "tolerance": COMPENSATION_TOL,
        "summary": comp.summary(), "seconds_per_point": seconds / len(comp.targets),
        "preload_count": int(comp.preload.shape[1]),
    }
    print_answer(payload, as_json=args.json, labels={"k": list(comp.legs)})
    print(f"{args.out}: {len(comp.targets)} targets compensated", file=sys.stderr)
    return 0
