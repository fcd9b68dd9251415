"""``upspu-pin map``: a stiffness map over a 2-D slice of the workspace, as a PNG."""

from __future__ import annotations

import argparse

from upspu_pin.batch.grid import parse_values
from upspu_pin.cli.options import add_actuators, add_model, load_model, parse_params
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError
from upspu_pin.figures.maps import MapAxis, resolve_joint, stiffness_map


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "map",
        help="a stiffness map (heat map) over two passive coordinates",
        description="Evaluate TSM, KCM and DSM on a grid of two passive coordinates, the "
        "others fixed, and draw one quantity as a heat map with contour lines of the "
        "condition number of J_rigid; unreachable poses (outside the joint limits or the "
        "leg strokes) are grey and hatched //, singular poses dark red and hatched xx. "
        "Axis names are passive joint names (passive_pz, passive_rx, ...) or aliases "
        "(x, y, z, px ... rz, and the paper's theta2/theta3 for passive_rx/passive_ry). "
        "Values are SI (m, rad); 'deg' after a number, or after the whole range, gives "
        "degrees (the pose-grid syntax of the sweeps). Example: upspu-pin map 3ups_pu "
        "--x theta2=-30deg:30deg:121 --y theta3=-30deg:30deg:121 --fixed z=0.66 "
        "--quantity sigma_min --out map.png",
    )
    add_model(p)
    p.add_argument("--x", required=True, metavar="JOINT=LO:HI:N", help="the x axis")
    p.add_argument("--y", required=True, metavar="JOINT=LO:HI:N", help="the y axis")
    p.add_argument("--fixed", action="append", default=[], metavar="JOINT=VALUE",
                   help="another passive coordinate's value (default: the variant's home)")
    p.add_argument("--quantity", default="sigma_min",
                   help="sigma_min, condition, {tsm,kcm,dsm}_C_trace, tsm_C_diag:JOINT, "
                   "dsm_C_diag:JOINT, kcm_C_diag:AXIS (x, y, z, theta_x, theta_y, theta_z; "
                   "world-aligned) (default: sigma_min)")
    add_actuators(p)
    scale = p.add_mutually_exclusive_group()
    scale.add_argument("--log", dest="log", action="store_const", const=True, default=None,
                       help="logarithmic colour scale (default: when the values span > 2 decades)")
    scale.add_argument("--linear", dest="log", action="store_const", const=False,
                       help="linear colour scale")
    p.add_argument("--levels", default="100,1000", metavar="K1,K2,...",
                   help="condition numbers at which to draw contour lines ('' for none)")
    p.add_argument("--out", required=True, metavar="FILE.png", help="the PNG to write")
    p.set_defaults(func=run)


def parse_axis(robot: Robot, text: str, *, option: str) -> MapAxis:
    """``"JOINT=LO:HI:N"`` to a :class:`MapAxis` (values as in the pose grids of ``sweep``).

    Raises:
        UnknownNameError: An unknown joint or alias.
        ParameterError: Not of that form, or fewer than 2 values.
    """
    name, sep, rest = text.partition("=")
    if not sep or not name.strip() or rest.count(":") != 2:
        raise ParameterError(option, text, "JOINT=LO:HI:N, for example theta2=-30deg:30deg:121")
    joint = resolve_joint(robot, name.strip())
    unit = robot.passive.units[robot.passive_joints.index(joint)]
    values = parse_values(rest, axis=name.strip(), unit=unit)
    if values.size < 2:
        raise ParameterError(option, text, "at least 2 values (N >= 2)")
    return MapAxis(joint, values, unit)


def parse_fixed(robot: Robot, items: list[str]) -> dict[str, float]:
    """``JOINT=VALUE`` strings to ``{joint: value}`` [m or rad].

    Raises:
        UnknownNameError: An unknown joint or alias.
        ParameterError: Not one number.
    """
    out: dict[str, float] = {}
    for name, text in parse_params(items).items():
        joint = resolve_joint(robot, name)
        unit = robot.passive.units[robot.passive_joints.index(joint)]
        values = parse_values(text, axis=name, unit=unit)
        if values.size != 1:
            raise ParameterError(f"--fixed {name}", text, "one value")
        out[joint] = float(values[0])
    return out


def run(args: argparse.Namespace) -> int:
    """Compute, draw and write the map; print the path."""
    from upspu_pin.figures.map_plot import save_stiffness_map

    robot = load_model(args)
    fixed = parse_fixed(robot, args.fixed)
    try:
        levels = [float(v) for v in args.levels.split(",") if v.strip()]
    except ValueError:
        raise ParameterError("--levels", args.levels, "comma-separated numbers") from None
    result = stiffness_map(
        robot, x=parse_axis(robot, args.x, option="--x"), y=parse_axis(robot, args.y, option="--y"),
        fixed=fixed, quantity=args.quantity, k=args.k, c=args.c,
    )
    save_stiffness_map(result, args.out, log=args.log, condition_levels=levels)
    bad = int(result.unreachable.sum() + result.singular.sum())
    print(f"{args.out}: {result.quantity} on {result.values.size} poses "
          f"({int(result.unreachable.sum())} unreachable, {int(result.singular.sum())} singular)"
          if bad else f"{args.out}: {result.quantity} on {result.values.size} poses")
    return 0
