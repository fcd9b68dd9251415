"""``upspu-pin map``: a stiffness map over a 2-D slice of the workspace, as a PNG."""

from __future__ import annotations

import argparse

from upspu_pin.cli.mount_options import add_hybrid_sweep_options, mounted, parse_arm_q
from upspu_pin.cli.options import add_actuators, add_model, load_model, number, single
from upspu_pin.cli.sweep_request import add_sweep_model_options, sweep_request
from upspu_pin.description.axes import AxisValues, describe, fill_unset, parse_assignment, parse_assignments
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError
from upspu_pin.figures.maps import MAX_SAMPLES_PER_AXIS, AxisSpec, stiffness_map
from upspu_pin.hybrid.axes import coordinate_unit, parse_coordinate, parse_coordinates
from upspu_pin.hybrid.mount import HybridRobot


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
        "Values are SI (m, rad); 'deg' on both bounds, or once after the whole range, gives "
        "degrees (the one pose grammar of every subcommand; mixed units are refused). Other "
        "coordinates not given with --fixed stay at the home pose. Example: upspu-pin map 3ups_pu "
        "--x theta2=-30deg:30deg:121 --y theta3=-30deg:30deg:121 --fixed z=0.66 "
        "--quantity sigma_min --out map.png. With --mount, a tool-tip quantity of the hybrid machine "
        "over any two of its coordinates (passive joints and arm joints), LOCAL_WORLD_ALIGNED at the "
        "tool tip; arm joints not on an axis take --fixed or --arm-q (no default); no contours. "
        "Example: upspu-pin map 3ups_pu --mount asr_twodof --at 0 -0.18 0 -90deg 90deg 0 "
        "--joint-stiffness 30 --x J1=-90deg:90deg:61 --y theta3=-30deg:30deg:41 --fixed J2=0.6 "
        "--quantity C_diag:x --out tool.png",
    )
    add_model(p)
    p.add_argument("--x", required=True, metavar="JOINT=LO:HI:N", help="the x axis")
    p.add_argument("--y", required=True, metavar="JOINT=LO:HI:N", help="the y axis")
    p.add_argument("--fixed", action="append", default=[], metavar="JOINT=VALUE",
                   help="another passive coordinate's value (default: the home pose)")
    p.add_argument("--quantity", default=None,
                   help="sigma_min, condition, {tsm,kcm,dsm}_C_trace, tsm_C_diag:JOINT, "
                   "dsm_C_diag:JOINT, kcm_C_diag:AXIS (x, y, z, theta_x, theta_y, theta_z; "
                   "world-aligned), and MODEL_C_trace, MODEL_C_diag:AXIS of every registered model "
                   "(ksm, cct, vjm, ...) (default: sigma_min); with --mount C_diag:AXIS, "
                   "C_parallel_diag:AXIS, C_arm_diag:AXIS, C_trace_linear, C_trace_angular, C_trace, "
                   "stiffness_ratio (with --force/--moment) (default: C_trace_linear)")
    add_actuators(p, legs=False)
    scale = p.add_mutually_exclusive_group()
    scale.add_argument("--log", dest="log", action="store_const", const=True, default=None,
                       help="logarithmic colour scale (default: when the values span > 2 decades)")
    scale.add_argument("--linear", dest="log", action="store_const", const=False,
                       help="linear colour scale")
    p.add_argument("--levels", default=None, metavar="K1,K2,...",
                   help="condition numbers (finite, >= 1) at which to draw contour lines ('' for none; "
                        "default 100,1000; not with --mount)")
    p.add_argument("--out", required=True, metavar="FILE.png", help="the PNG to write (.png only)")
    add_sweep_model_options(p)
    add_hybrid_sweep_options(p)
    p.set_defaults(func=run)


def parse_axis(robot: Robot, text: str, *, option: str) -> AxisSpec:
    """``"JOINT=LO:HI:N"`` to ``(joint, lo, hi, n)`` [m or rad] (the one grammar of axes).

    Raises:
        UnknownNameError: An unknown joint or alias.
        ParameterError: Not of that form, N outside 2..MAX_SAMPLES_PER_AXIS, or LO >= HI.
    """
    joint, values = parse_assignment(robot, text, option=option, min_count=2, allow_single=False)
    return axis_spec(joint, values, option=option, text=text)


def axis_spec(joint: str, values: AxisValues, *, option: str, text: str) -> AxisSpec:
    """A map axis from a parsed range: ``(joint, lo, hi, n)``, checked.

    Raises:
        ParameterError: More than MAX_SAMPLES_PER_AXIS samples, or LO >= HI.
    """
    if values.count > MAX_SAMPLES_PER_AXIS:
        raise ParameterError(option, text, f"at most {MAX_SAMPLES_PER_AXIS} samples per axis "
                             f"({values.count} asked)")
    if not values.start < values.stop:
        raise ParameterError(option, text, "LO < HI (an increasing range)")
    return joint, values.start, values.stop, values.count


def parse_fixed(robot: Robot, items: list[str]) -> dict[str, float]:
    """``JOINT=VALUE`` strings to ``{joint: value}`` [m or rad].

    Raises:
        UnknownNameError: An unknown joint or alias.
        ParameterError: Not one number, or an axis given twice.
    """
    given = parse_assignments(robot, items, option="--fixed", allow_range=False)
    return {joint: values.start for joint, values in given.items()}


def parse_levels(text: str) -> list[float]:
    """``"100,1000"`` to ``[100.0, 1000.0]``: condition numbers, finite and >= 1, sorted.

    Raises:
        ParameterError: Not comma-separated numbers, or one not finite or < 1.
    """
    levels = []
    for part in (v for v in text.split(",") if v.strip()):
        try:
            value = number(part)
        except argparse.ArgumentTypeError:
            raise ParameterError("--levels", text, "comma-separated finite numbers >= 1") from None
        if value < 1:
            raise ParameterError("--levels", text, "condition numbers >= 1 (a condition number is >= 1)")
        levels.append(value)
    return sorted(set(levels))


def run(args: argparse.Namespace) -> int:
    """Compute, draw and write the map; print the path."""
    if not str(args.out).lower().endswith(".png"):
        raise ParameterError("--out", args.out, "a file name ending in .png (the map is drawn as a PNG)")
    robot = load_model(args)
    hybrid = mounted(robot, args)
    if hybrid is not None:
        return run_mounted(hybrid, args)
    request = sweep_request(args)
    levels = parse_levels("100,1000" if args.levels is None else args.levels)
    quantity = "sigma_min" if args.quantity is None else args.quantity
    x, y = parse_axis(robot, args.x, option="--x"), parse_axis(robot, args.y, option="--y")
    if x[0] == y[0]:
        raise ParameterError("--y", args.y, f"a joint other than the x axis's {x[0]}")
    fixed = parse_fixed(robot, args.fixed)
    for joint in (x[0], y[0]):
        if joint in fixed:
            raise ParameterError("--fixed", joint, "a joint that is not a map axis")
    fixed |= fill_unset(robot, {**fixed, x[0]: x, y[0]: y}, option="--fixed")
    from upspu_pin.figures.map_plot import save_stiffness_map

    result = stiffness_map(robot, x=x, y=y, fixed=fixed, quantity=quantity,
                           k=single(args.k, "--k"), c=single(args.c, "--c"), request=request)
    save_stiffness_map(result, args.out, log=args.log, condition_levels=levels)
    bad = int(result.unreachable.sum() + result.singular.sum())
    print(f"{args.out}: {result.quantity} on {result.values.size} poses "
          f"({int(result.unreachable.sum())} unreachable, {int(result.singular.sum())} singular)"
          if bad else f"{args.out}: {result.quantity} on {result.values.size} poses")
    return 0


def run_mounted(hybrid: HybridRobot, args: argparse.Namespace) -> int:
    """``map --mount``: a tool-tip quantity over two coordinates (passive or arm joints), as a PNG.

    Passive coordinates not in ``--fixed`` stay at the home pose; arm joints
    not on an axis take ``--fixed``, else ``--arm-q`` (required then).

    Raises:
        ParameterError: ``--levels``, a bad axis or value, a coordinate given twice, a missing arm value.
        UnknownNameError: An unknown coordinate or quantity.
    """
    from upspu_pin.figures.hybrid_maps import hybrid_stiffness_map, save_hybrid_map

    if args.levels is not None:
        raise ParameterError("--levels", args.levels, "no --levels with --mount (the hybrid map draws no "
                             "condition-number contours)")

    axes = [axis_spec(*parse_coordinate(hybrid, text, option=option, min_count=2, allow_single=False),
                      option=option, text=text) for option, text in (("--x", args.x), ("--y", args.y))]
    if axes[0][0] == axes[1][0]:
        raise ParameterError("--y", args.y, f"a coordinate other than the x axis's {axes[0][0]}")
    given = parse_coordinates(hybrid, args.fixed, option="--fixed", allow_range=False)
    for joint in (axes[0][0], axes[1][0]):
        if joint in given:
            raise ParameterError("--fixed", joint, "a coordinate that is not a map axis")
    fixed = {joint: values.start for joint, values in given.items()}
    unset = [j for j in hybrid.arm_joints if j not in fixed and j not in (axes[0][0], axes[1][0])]
    if unset and not args.arm_q:
        raise ParameterError("--fixed", " ".join(args.fixed) or "(none)",
                             f"values for the arm joints {', '.join(unset)} (--fixed {unset[0]}=VALUE or "
                             "--arm-q; the arm has no default pose)")
    if unset:
        arm_q = parse_arm_q(hybrid, args.arm_q)
        fixed |= {j: float(arm_q[hybrid.arm_joints.index(j)]) for j in unset}
    loaded = args.force is not None or args.moment is not None
    try:
        result = hybrid_stiffness_map(hybrid, x=axes[0], y=axes[1], fixed=fixed,
                                      quantity="C_trace_linear" if args.quantity is None else args.quantity,
                                      k=single(args.k, "--k"), force=args.force if loaded else None,
                                      moment=args.moment if loaded else None)
    except ParameterError as exc:  # name the option, not the API's argument
        renamed = {"quantity": "--quantity", "force/moment": "--force/--moment"}.get(exc.name)
        if renamed is None:
            raise
        raise ParameterError(renamed, exc.value, exc.expected) from exc
    save_hybrid_map(result, args.out, log=args.log)
    home = "; at the home pose: " + ", ".join(describe(j, result.fixed[j], coordinate_unit(hybrid, j))
                                              for j in result.from_home)
    print(f"{args.out}: {result.quantity} on {result.values.size} poses of {result.machine} "
          f"({int(result.unreachable.sum())} unreachable, {int(result.singular.sum())} singular)"
          + (home if result.from_home else ""))
    return 0
