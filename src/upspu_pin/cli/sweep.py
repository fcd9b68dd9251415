"""``upspu-pin sweep``: TSM, KCM and DSM figures over a pose grid, to CSV or NPZ."""

from __future__ import annotations

import argparse
import sys

from upspu_pin.batch.export import write_csv, write_npz
from upspu_pin.batch.grid import pose_grid
from upspu_pin.batch.kernels import KERNELS
from upspu_pin.batch.poses import sweep
from upspu_pin.batch.progress import ProgressBar
from upspu_pin.cli.options import add_actuators, add_limit, add_model, load_model, per_leg
from upspu_pin.description.axes import axis_unit, describe, fill_unset, parse_assignments
from upspu_pin.errors import ParameterError

#: Sweeps with at least this many poses show a progress bar (on a terminal).
PROGRESS_MIN_POSES = 200_000


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "sweep",
        help="the stiffness models over a grid of poses, to CSV or NPZ",
        description="Evaluate TSM, KCM and DSM diagonals and traces, sigma_min and the "
        "condition number of J_rigid over a Cartesian grid of passive coordinates. "
        "Grid axes are the passive joints (passive_pz, passive_rx, ...) or their aliases "
        "x, y, z, rx, ry, rz, theta_x, theta_y, theta_z and the paper's theta2 (rx) and "
        "theta3 (ry). Each axis is START:STOP:COUNT or one value, in m or rad, or in degrees "
        "with 'deg' on both bounds or after the whole range (theta2=0deg:30deg:7 or "
        "theta2=0:30:7deg; mixed units are refused). Axes not given stay at the home pose "
        "(the summary line says which). Poses that are singular or out of limits "
        "are kept, with NaN values and the masks valid, singular, outside_joint_limits, "
        "outside_strokes and outside_u_limits.",
    )
    add_model(p)
    p.add_argument("--grid", nargs="+", required=True, metavar="AXIS=VALUES",
                   help="AXIS=VALUES items, for example z=0.2:1.2:101 theta2=10deg theta3=0 "
                   "(axes not given stay at the home pose)")
    add_actuators(p)
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file, .csv (header with units) or .npz")
    p.add_argument("--full", action="store_true",
                   help="also write the full matrices tsm_K, tsm_C, kcm_C, dsm_K, dsm_C")
    p.add_argument("--kernel", choices=KERNELS, default="auto",
                   help="batch kernel (auto: numba when installed)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_limit(p, "--max-poses", "poses")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Sweep and write the file."""
    out = str(args.out)
    if not out.endswith((".csv", ".npz")):
        raise ParameterError("--out", out, "a file name ending in .csv or .npz")
    robot = load_model(args)
    given = parse_assignments(robot, args.grid, option="--grid")
    filled = fill_unset(robot, given, option="--grid")
    grid = pose_grid(robot, given, max_poses=args.max_poses)
    bar = ProgressBar(f"sweep {robot.name}")
    show = not args.no_progress and grid.size >= PROGRESS_MIN_POSES
    try:
        result = sweep(robot, grid.q, k=per_leg(args.k), c=per_leg(args.c), full=args.full,
                       kernel=args.kernel, progress=bar if show else None, max_poses=args.max_poses)
    finally:
        bar.close()
    if show:
        print(f"writing {len(result)} poses to {out} ...", file=sys.stderr, flush=True)
    (write_csv if out.endswith(".csv") else write_npz)(result, out)
    valid = int(result.valid.sum())
    home = ("; at the home pose: " + ", ".join(describe(j, v, axis_unit(robot, j)) for j, v in filled.items())
            if filled else "")
    print(f"{out}: {len(result)} poses ({valid} valid, {int(result.singular.sum())} singular, "
          f"{int((result.outside_joint_limits | result.outside_strokes | result.outside_u_limits).sum())}"
          " out of limits), "
          f"kernel {result.kernel}{home}", file=sys.stderr)
    return 0
