"""``upspu-pin place``: the shift of a path, within bounds, that deflects least under its load.

Reads PATH.csv (:mod:`upspu_pin.accuracy.paths`), calls
:func:`upspu_pin.accuracy.place_path` and prints the offset and the objective
before and after (text, or ``--json``); ``--out PLACED.csv`` writes the placed
path in the columns of PATH.csv (ready for ``compensate``). A progress bar on
standard error when it is a terminal.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from upspu_pin.accuracy.paths import WRENCH_COLUMNS, coordinate_names, resolve_name
from upspu_pin.accuracy.placement import OBJECTIVES, PlacementSearch, place_path
from upspu_pin.batch.progress import ProgressBar
from upspu_pin.cli.options import count, scalar_or_list
from upspu_pin.cli.path_options import add_path_options, machine, path_and_wrench, write_table
from upspu_pin.cli.text import render
from upspu_pin.description.axes import parse_number
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.io.json_text import json_text


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "place",
        help="where to put a path: the shift within bounds that minimises its deflection under load",
        description="Shift every target of PATH.csv by one offset of the named coordinates, within "
        "--shift bounds, so that the worst (or RMS) uncompensated position deflection along the path "
        "[m] is least, every point staying valid under its load (nonlinear statics; "
        "scipy differential evolution, seeded).",
    )
    add_path_options(p)
    p.add_argument("--shift", nargs="+", required=True, metavar="NAME=LOW:HIGH",
                   help="a coordinate free to move and the range of its offset (z=-0.1:0.1 [m], "
                        "theta2=-5deg:5deg [rad]); the others stay")
    p.add_argument("--objective", choices=OBJECTIVES, default="max",
                   help="minimise the worst point (max, default) or the RMS over the path")
    p.add_argument("--seed", type=int, default=0, help="seed of the optimiser, >= 0 (default 0)")
    p.add_argument("--max-evaluations", type=count, default=300, metavar="N",
                   help="about how many placements to try, each a statics solve per point (default 300)")
    p.add_argument("--out", metavar="PLACED.csv", help="write the placed path (the columns of PATH.csv)")
    p.set_defaults(func=run)


def parse_shift(robot: Robot | HybridRobot, items: list[str]) -> dict[str, tuple[float, float]]:
    """``NAME=LOW:HIGH`` items to ``{coordinate: (low, high)}`` [m, rad].

    Raises:
        ParameterError: An item not of that form, or a coordinate twice.
        UnknownNameError: A name that is no coordinate.
    """
    out: dict[str, tuple[float, float]] = {}
    names = coordinate_names(robot)
    units = robot.units if isinstance(robot, HybridRobot) else robot.passive.units
    for item in items:
        name, eq, rest = item.partition("=")
        low, colon, high = rest.partition(":")
        if not eq or not colon:
            raise ParameterError("--shift", item,
                                 "NAME=LOW:HIGH, for example z=-0.1:0.1 or theta2=-5deg:5deg")
        joint = resolve_name(robot, name)
        if joint in out:
            raise ParameterError("--shift", item, f"each coordinate once ({joint} is given twice)")
        unit = units[names.index(joint)]
        out[joint] = (parse_number(low, unit=unit, axis=joint), parse_number(high, unit=unit, axis=joint))
    return out


def run(args: argparse.Namespace) -> int:
    """Place the path and print (and write) the answer."""
    robot = machine(args)
    table, wrench = path_and_wrench(robot, args)
    bounds = parse_shift(robot, args.shift)
    name = (robot.parallel if isinstance(robot, HybridRobot) else robot).name
    bar = ProgressBar(f"place {name}")
    try:
        search = PlacementSearch(seed=args.seed, max_evaluations=max(10, args.max_evaluations))
    except ParameterError as exc:  # name the option
        raise ParameterError("--" + exc.name.replace("_", "-"), exc.value, exc.expected) from exc
    try:
        found = place_path(robot, table.targets, wrench=wrench, bounds=bounds, k=scalar_or_list(args.k),
                           objective=args.objective, search=search, progress=bar)
    finally:
        bar.close()
    if args.out:
        header = list(found.coordinates)
        rows = found.path
        if table.wrench is not None:
            header += list(WRENCH_COLUMNS)
            rows = np.hstack([rows, table.wrench])
        write_table(args.out, header, rows)
    payload = {"model": name, "objective": found.objective, "deflection_unit": "m",
               "offset": dict(zip(found.coordinates, found.offset.tolist())),
               "value": found.value, "start_value": found.start_value,
               "evaluations": found.evaluations, "method": found.method, "out": args.out}
    print(json_text(payload) if args.json else render(payload), end="\n" if args.json else "")
    if args.out:
        print(f"{args.out}: {len(found.path)} placed targets", file=sys.stderr)
    return 0
