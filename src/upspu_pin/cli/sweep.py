"""``upspu-pin sweep``: TSM, KCM and DSM figures over a pose grid, streamed to CSV, NPZ or Zarr.

With ``--mount`` (:mod:`upspu_pin.cli.mount_options`) it sweeps the hybrid machine
instead (:func:`upspu_pin.hybrid.sweep.hybrid_sweep`): ``--grid`` takes the
arm joints too (``J1=-0.5:0.5:11``), arm joints not in the grid stay at
``--arm-q``, and the file holds the tool-tip compliance (and, with
``--force``/``--moment``, the stiffness ratio against the arm alone).

With ``--scheduler`` (a Dask scheduler's address, or ``local``) a Zarr store
is computed and written chunk by chunk by the cluster's workers
(:func:`upspu_pin.batch.cluster.write_zarr_on`): the same store.
"""

from __future__ import annotations

import argparse
import sys

from upspu_pin.batch import budget
from upspu_pin.batch.cluster import connect, write_zarr_on
from upspu_pin.batch.grid import pose_grid
from upspu_pin.batch.kernels import KERNELS
from upspu_pin.batch.progress import ProgressBar
from upspu_pin.batch.stream import sweep_chunks
from upspu_pin.batch.writers import SUFFIXES, check_zarr_output, write_stream
from upspu_pin.cli.mount_options import add_hybrid_sweep_options, mounted, run_hybrid_sweep
from upspu_pin.cli.options import add_actuators, add_limit, add_model, count, load_model
from upspu_pin.cli.sweep_request import add_sweep_model_options, sweep_request
from upspu_pin.description.axes import axis_unit, describe, fill_unset, parse_assignments
from upspu_pin.errors import ParameterError, SizeLimitError, format_seconds

#: Sweeps with at least this many poses show a progress bar (on a terminal).
PROGRESS_MIN_POSES = 200_000


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "sweep",
        help="the stiffness models over a grid of poses, to CSV, NPZ or Zarr",
        description="Evaluate TSM, KCM and DSM diagonals and traces, sigma_min and the "
        "condition number of J_rigid over a Cartesian grid of passive coordinates. "
        "Grid axes are the passive joints (passive_pz, passive_rx, ...) or their aliases "
        "x, y, z, rx, ry, rz, theta_x, theta_y, theta_z and the paper's theta2 (rx) and "
        "theta3 (ry). Each axis is START:STOP:COUNT or one value, in m or rad, or in degrees "
        "with 'deg' on both bounds or after the whole range (theta2=0deg:30deg:7 or "
        "theta2=0:30:7deg; mixed units are refused). Axes not given stay at the home pose "
        "(the summary line says which). Poses that are singular or out of limits "
        "are kept, with NaN values and the masks valid, singular, outside_joint_limits, "
        "outside_strokes and outside_u_limits. Results are computed and written chunk by "
        "chunk on every core, so memory does not grow with the number of poses.",
    )
    add_model(p)
    p.add_argument("--grid", nargs="+", required=True, metavar="AXIS=VALUES",
                   help="AXIS=VALUES items, for example z=0.2:1.2:101 theta2=10deg theta3=0 "
                   "(axes not given stay at the home pose)")
    add_actuators(p)
    p.add_argument("--out", required=True, metavar="FILE",
                   help="output file, .csv (header with units) or .npz, or a Zarr store "
                   "DIR.zarr (the zarr extra)")
    p.add_argument("--full", action="store_true",
                   help="also write the full matrices tsm_K, tsm_C, kcm_C, dsm_K, dsm_C")
    p.add_argument("--kernel", choices=KERNELS, default="auto",
                   help="batch kernel (auto: the faster for the grid's size)")
    p.add_argument("--workers", type=count, default=None, metavar="N",
                   help="threads (default: every core; with --mount: 1; with --scheduler local: "
                   "worker processes)")
    p.add_argument("--scheduler", metavar="ADDRESS", default=None,
                   help="compute and write a DIR.zarr store on a Dask cluster: the scheduler's "
                   "address (tcp://host:8786), or 'local' for a local cluster (the dask extra; "
                   "the store's folder must be visible to the workers)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_limit(p, "--max-poses", "poses")
    add_sweep_model_options(p)  # --models and their parameters (cli/sweep_request.py)
    add_hybrid_sweep_options(p)  # --mount and its options (cli/mount_options.py)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Sweep, writing the file chunk by chunk."""
    out = str(args.out)
    if not out.rstrip("/").endswith(SUFFIXES):
        files = " or ".join(s for s in SUFFIXES if s != ".zarr")
        raise ParameterError("--out", out, f"a file name ending in {files}, or a folder DIR.zarr")
    if args.scheduler is not None and not out.rstrip("/").endswith(".zarr"):
        raise ParameterError("--scheduler", args.scheduler, "a Zarr output (--out DIR.zarr)")
    robot = load_model(args)
    hybrid = mounted(robot, args)
    if hybrid is not None and args.scheduler is not None:
        raise ParameterError("--scheduler", args.scheduler, "a sweep without --mount")
    if hybrid is not None:  # the hybrid machine's sweep (cli/mount_options.py)
        return run_hybrid_sweep(robot, hybrid, args, out)
    request = sweep_request(args, notify=_say)  # checks the flags before the grid is built
    given = parse_assignments(robot, args.grid, option="--grid")
    filled = fill_unset(robot, given, option="--grid")
    output = out.rstrip("/").rsplit(".", 1)[-1]
    try:
        grid = pose_grid(robot, given, max_poses=args.max_poses, stored=False)
    except SizeLimitError as exc:  # refused: say it again with the time of this kernel and writer
        budget.check_poses(exc.count, n=robot.n, m=robot.m, full=args.full, max_poses=args.max_poses,
                           stored=False, kernel=args.kernel, output=output)
        raise
    bar = ProgressBar(f"sweep {robot.name}")
    show = not args.no_progress and grid.size >= PROGRESS_MIN_POSES
    stream = sweep_chunks(robot, grid, request, progress=bar if show else None)
    if show:
        seconds = grid.size * budget.seconds_per_pose(stream.kernel, n=robot.n, m=robot.m, output=output)
        print(f"writing {grid.size} poses to {out} ... (about {format_seconds(seconds)} on one "
              f"core, kernel {stream.kernel})", file=sys.stderr, flush=True)
    try:
        if args.scheduler is None:
            summary = write_stream(stream, out)
        else:
            check_zarr_output(out.rstrip("/"))  # before a cluster is started
            with connect(args.scheduler, workers=args.workers) as client:
                summary = write_zarr_on(client, stream, out.rstrip("/"))
    finally:
        bar.close()
    home = ("; at the home pose: " + ", ".join(describe(j, v, axis_unit(robot, j)) for j, v in filled.items())
            if filled else "")
    print(f"{out}: {summary.poses} poses ({summary.valid} valid, {summary.singular} singular, "
          f"{summary.out_of_limits} out of limits), kernel {stream.kernel}{home}", file=sys.stderr)
    return 0


def _say(message: str) -> None:
    """One line on stderr (numba is about to compile)."""
    print(message, file=sys.stderr, flush=True)
