"""What ``compensate`` and ``place`` share: PATH.csv, the wrench, the machine, the written table."""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence

import numpy as np

from upspu_pin.accuracy.paths import PathTable, read_path, table_text
from upspu_pin.cli.mount_options import add_mount_options, mounted
from upspu_pin.cli.options import add_actuators, add_model, load_model, number
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.io.atomic import atomic_write_text


def add_path_options(parser: argparse.ArgumentParser) -> None:
    """MODEL, PATH.csv, --force/--moment, --k, --json and the --mount options."""
    add_model(parser)
    parser.add_argument("path", metavar="PATH.csv",
                        help="the targets, one row each: a column per coordinate (passive joints or "
                             "their aliases such as z, theta2; arm joints with --mount) [m, rad], and "
                             "optional wrench columns fx, fy, fz [N], mx, my, mz [N m] (world axes)")
    parser.add_argument("--force", type=number, nargs=3, default=None, metavar=("FX", "FY", "FZ"),
                        help="one force for every target [N], world axes, at the platform centre "
                             "(the tool tip with --mount); not with wrench columns in PATH.csv")
    parser.add_argument("--moment", type=number, nargs=3, default=None, metavar=("MX", "MY", "MZ"),
                        help="one moment for every target [N m], world axes, a dead load")
    add_actuators(parser, compliance=False)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_mount_options(parser)


def machine(args: argparse.Namespace) -> Robot | HybridRobot:
    """The parallel robot, or the hybrid machine of ``--mount``.

    Raises:
        ParameterError: ``--arm-q`` (the arm joints are columns of PATH.csv).
    """
    robot = load_model(args)
    if args.arm_q is not None:
        raise ParameterError("--arm-q", " ".join(args.arm_q), "no value: the arm joints are columns of "
                             "PATH.csv, one value per target")
    hybrid = mounted(robot, args)
    return robot if hybrid is None else hybrid


def path_and_wrench(robot: Robot | HybridRobot, args: argparse.Namespace) -> tuple[PathTable, np.ndarray]:
    """PATH.csv and the wrench: its columns, or --force/--moment (zero when none is given).

    Raises:
        ParameterError: Both wrench columns and --force or --moment.
        ModelFileError: PATH.csv cannot be read or has a bad row (named).
    """
    check_out(args.out, args.path)
    table = read_path(robot, args.path)
    given = args.force is not None or args.moment is not None
    if table.wrench is not None:
        if given:
            option = "--force" if args.force is not None else "--moment"
            raise ParameterError(option, " ".join(f"{v:g}" for v in (args.force or args.moment)),
                                 f"no value: {args.path} has wrench columns (fx..mz), one wrench per row")
        return table, table.wrench
    wrench = np.concatenate([args.force or [0.0, 0.0, 0.0], args.moment or [0.0, 0.0, 0.0]])
    return table, wrench


def check_out(out: str | None, source: str) -> None:
    """Refuse an output that is the input table itself (it would replace the user's path).

    Raises:
        ParameterError: ``out`` names the same file as ``source``.
    """
    if out is not None and os.path.exists(out) and os.path.exists(source) and os.path.samefile(out, source):
        raise ParameterError("--out", out, f"a file other than PATH.csv ({source}), which it would replace")


def write_table(path: str, header: Sequence[str], rows: np.ndarray) -> None:
    """Write a CSV table atomically (a reader never sees half of it)."""
    atomic_write_text(path, table_text(header, rows))
