"""``upspu-pin plan-measurements``: where to measure, for a calibration (:func:`upspu_pin.plan_measurements`).

The candidates are every pose of ``--grid`` (the grammar of ``sweep``; axes
not given stay at the home pose; with ``--mount`` the arm joints too, or
``--arm-q``) under every load of ``--loads`` (``fz``, ``-mx``, ...; a force of
``--force-size`` N, a moment of ``--moment-size`` N·m). The chosen
measurements are printed (text or ``--json``) with their expected standard
errors beside the median of random plans of the same size; ``--out`` writes
them as a measurements CSV to fill in (pose [m, rad], ``fx..mz`` [N, N·m],
empty ``dx..rz`` [m, rad]).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from upspu_pin.accuracy.csv_table import write_plan
from upspu_pin.accuracy.measurements import WRENCH_COLUMNS, Machine
from upspu_pin.accuracy.plan import CRITERIA, candidate_table, plan_measurements
from upspu_pin.batch.grid import pose_grid
from upspu_pin.cli.fit_options import add_fit_options, fit_machine, sigma_pair, start_passive
from upspu_pin.cli.mount_options import hybrid_grid_values
from upspu_pin.cli.options import add_model, count, design_payload, number, scalar_or_list
from upspu_pin.cli.text import print_answer
from upspu_pin.description.axes import fill_unset, parse_assignments
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError
from upspu_pin.hybrid.mount import HybridRobot

#: The largest candidate set [candidates]: each one is a solve of the statics.
MAX_CANDIDATES = 20_000


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "plan-measurements",
        help="choose the poses and loads to measure for a calibration (D- or G-optimal)",
        description="Pick --n measurements (pose and load) from the candidates: every pose of --grid "
        "under every load of --loads, by an exchange algorithm: D-optimal (the smallest confidence "
        "ellipsoid of the parameters) or G (the lowest worst-case prediction variance of the compliance "
        "over the candidates). Prints the plan and its expected standard errors beside those of random "
        "plans of the same size.",
    )
    add_model(p)
    p.add_argument(
        "--grid",
        nargs="+",
        required=True,
        metavar="AXIS=VALUES",
        help="candidate poses, as for sweep: z=0.5:0.8:4 theta2=-0.3:0.3:4 (others at home)",
    )
    p.add_argument(
        "--loads",
        nargs="+",
        default=None,
        metavar="AXIS",
        help="candidate load directions: fx fy fz mx my mz (both signs), or signed: +fz "
        "(--loads=-fz for a negative one alone); default: both signs of all six",
    )
    p.add_argument("--force-size", type=number, default=10.0, metavar="N", help="force magnitude [N] (10)")
    p.add_argument(
        "--moment-size", type=number, default=0.5, metavar="NM", help="moment magnitude [N m] (0.5)"
    )
    p.add_argument("--n", type=count, required=True, metavar="N", help="how many measurements to choose")
    p.add_argument("--criterion", choices=CRITERIA, default="D", help="D-optimal (default) or G")
    p.add_argument("--out", metavar="PLAN.csv", help="write the plan as a measurements CSV to fill in")
    add_fit_options(p, sigma=(1e-6, 1e-5))
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the candidates, plan, print (and write)."""
    robot, machine = fit_machine(args)
    poses = _poses(robot, machine, args)
    loads = _loads(args.loads, args.force_size, args.moment_size)
    if poses.shape[0] * loads.shape[0] > MAX_CANDIDATES:
        raise ParameterError(
            "--grid",
            " ".join(args.grid),
            f"at most {MAX_CANDIDATES:,} candidates (poses x loads), not {poses.shape[0] * loads.shape[0]:,}",
        )
    sigma_m, sigma_rad = sigma_pair(args)
    assert sigma_m is not None and sigma_rad is not None  # both have defaults
    candidates = candidate_table(machine, poses, loads, sigma=(sigma_m, sigma_rad))
    passive = start_passive(args)
    if sys.stderr.isatty():  # progress on a terminal only: an error stays one line
        print(
            f"plan-measurements: {candidates.size} candidates ({poses.shape[0]} poses x "
            f"{loads.shape[0]} loads), solving the statics at each ...",
            file=sys.stderr,
        )
    plan = plan_measurements(
        machine,
        candidates,
        args.n,
        fit=tuple(args.fit),
        k=scalar_or_list(args.k),
        passive=passive,
        criterion=args.criterion,
    )
    if args.out:
        write_plan(plan.table, args.out)
    payload: dict[str, Any] = design_payload(robot) | {"machine": machine.name, "candidates": candidates.size}
    payload |= plan.as_dict()
    if args.out:
        payload["out"] = args.out
    print_answer(payload, as_json=args.json, labels={"pose": ((), list(plan.table.coordinates))})
    return 0


def _poses(robot: Robot, machine: Machine, args: argparse.Namespace) -> np.ndarray:
    if not isinstance(machine, HybridRobot):
        given = parse_assignments(robot, args.grid, option="--grid")
        fill_unset(robot, given, option="--grid")  # a robot without a home pose must give every axis
        grid = pose_grid(robot, given, max_poses=MAX_CANDIDATES)
        return grid.q
    from upspu_pin.hybrid.sweep import hybrid_grid

    values, _ = hybrid_grid_values(robot, machine, args)
    qp, qa = hybrid_grid(machine, values, max_poses=MAX_CANDIDATES)
    return np.hstack([qp, qa])


def _loads(items: list[str] | None, force: float, moment: float) -> np.ndarray:
    if not force > 0 or not moment > 0:
        raise ParameterError("--force-size/--moment-size", (force, moment), "magnitudes > 0")
    out = []
    for item in items or list(WRENCH_COLUMNS):
        text = item.strip().lower()
        signs = (-1.0,) if text.startswith("-") else (1.0,) if text.startswith("+") else (1.0, -1.0)
        axis = text[1:] if text[:1] in "+-" else text
        if axis not in WRENCH_COLUMNS:
            raise ParameterError(
                "--loads", item, f"one of {', '.join(WRENCH_COLUMNS)}, optionally signed (+fz)"
            )
        j = WRENCH_COLUMNS.index(axis)
        for sign in signs:
            w = np.zeros(6)
            w[j] = sign * (force if j < 3 else moment)
            out.append(w)
    return np.array(out)
