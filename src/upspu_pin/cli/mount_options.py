"""``--mount`` and its options: a serial arm on the platform, for the subcommands of hybrid machines.

This module registers no subcommand. A subcommand calls
:func:`add_mount_options` on its parser, :func:`mounted` to build the
:class:`~upspu_pin.hybrid.mount.HybridRobot` (None without ``--mount``) and
:func:`parse_arm_q` for the arm's joint values; ``stiffness`` and ``statics``
add the JSON ``tool`` block of :func:`tool_block` / :func:`statics_tool_block`.

Values follow the one pose grammar (:mod:`upspu_pin.description.axes`):
``--at X Y Z ROLL PITCH YAW`` in m and rad (angles also like ``-90deg``),
``--arm-q`` one value per arm joint in its unit (rad, also ``deg``, or m).
Each of ``--at``, ``--arm-q``, ``--joint-stiffness``, ``--tool`` and
``--mount-frame`` without ``--mount`` is a usage error.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from upspu_pin.cli.options import number, scalar_or_list
from upspu_pin.description.axes import axis_unit, describe, fill_unset, parse_number
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, MissingOptionError, ParameterError
from upspu_pin.hybrid.comparison import compare_with_arm_alone
from upspu_pin.hybrid.kinematics import tool_pose
from upspu_pin.hybrid.mount import HybridRobot, mount
from upspu_pin.hybrid.statics import HybridEquilibrium
from upspu_pin.hybrid.stiffness import ToolCompliance
from upspu_pin.hybrid.tool_models import asked_tool_models
from upspu_pin.stiffness.registry import ModelParameters

#: The options that need ``--mount`` (argparse destinations, option names).
MOUNT_OPTIONS = {"at": "--at", "arm_q": "--arm-q", "joint_stiffness": "--joint-stiffness",
                 "tool": "--tool", "mount_frame": "--mount-frame"}
#: The API's argument names of :func:`~upspu_pin.hybrid.mount.mount`, and their options.
_API_OPTIONS = {"arm": "--mount", "at": "--at", "joint_stiffness": "--joint-stiffness", "tool": "--tool",
                "frame": "--mount-frame"}
#: Labels of ``--at``.
AT_AXES = ("x", "y", "z", "roll", "pitch", "yaw")
_AT_UNITS = ("m", "m", "m", "rad", "rad", "rad")
_TWIST = ["x", "y", "z", "theta_x", "theta_y", "theta_z"]


def add_mount_options(parser: argparse.ArgumentParser, *, loads: bool = True) -> None:
    """``--mount``, ``--at``, ``--arm-q``, ``--joint-stiffness``, ``--tool``, ``--mount-frame``."""
    where = " (with --mount, --force and --moment act at the tool tip)" if loads else ""
    group = parser.add_argument_group(
        "hybrid machine", "a serial arm mounted on the platform; tool-tip quantities are "
        "[linear; angular], LOCAL_WORLD_ALIGNED at the tool tip" + where)
    group.add_argument("--mount", metavar="NAME_OR_URDF",
                       help="mount a serial arm: an example-robot-data name (asr_twodof, z1, ur5, "
                            "panda, ...) or a URDF file")
    group.add_argument("--at", nargs=6, metavar=("X", "Y", "Z", "ROLL", "PITCH", "YAW"),
                       help="the arm base's placement in the mount frame: m and rad, angles also "
                            "like -90deg (URDF roll-pitch-yaw; default: the identity)")
    group.add_argument("--arm-q", nargs="+", metavar="Q",
                       help="the arm's joint values, one per joint, base to tool (rad, also "
                            "like 30deg, or m for a prismatic joint); required with --mount")
    group.add_argument("--joint-stiffness", type=number, nargs="+", metavar="K",
                       help="arm joint stiffness [N m/rad, N/m if prismatic]: one value, or one "
                            "per joint; required with --mount (there is no default)")
    group.add_argument("--tool", metavar="FRAME",
                       help="the arm's frame at the tool tip, as named in its URDF (default: the "
                            "arm's tool frame)")
    group.add_argument("--mount-frame", metavar="FRAME",
                       help="the parallel model's frame the arm is mounted on, one rigidly on the "
                            "platform such as leg1_socket (default: the platform centre)")


def parse_at(items: Sequence[str] | None) -> list[float] | None:
    """``--at`` to ``[x, y, z, roll, pitch, yaw]`` [m, rad], or None.

    Raises:
        ParameterError: A value is not of the pose grammar (or ``deg`` on a length).
    """
    if items is None:
        return None
    return [parse_number(text, unit=unit, axis=f"--at {axis}")
            for text, unit, axis in zip(items, _AT_UNITS, AT_AXES)]


def mounted(robot: Robot, args: argparse.Namespace) -> HybridRobot | None:
    """The hybrid machine of ``--mount`` and its options, or None without ``--mount``.

    Raises:
        ParameterError: An option of the arm without ``--mount``, or a bad value.
        UnknownNameError: An unknown arm, tool frame or mount frame (lists the names).
        ConventionError, ModelFileError: The arm cannot be mounted or read.
    """
    if args.mount is None:
        for dest, option in MOUNT_OPTIONS.items():
            value = getattr(args, dest, None)
            if value is not None:
                shown = " ".join(str(v) for v in value) if isinstance(value, list) else value
                raise ParameterError(option, shown, "an arm to go with it: --mount NAME_OR_URDF")
        return None
    stiffness = scalar_or_list(args.joint_stiffness) if args.joint_stiffness else None
    try:
        return mount(robot, args.mount, at=parse_at(args.at), joint_stiffness=stiffness,
                     tool=args.tool, frame=args.mount_frame)
    except MissingOptionError as exc:
        raise MissingOptionError(_API_OPTIONS.get(exc.name, exc.name), exc.expected) from exc
    except ParameterError as exc:  # name the option, not the API's argument
        if exc.name not in _API_OPTIONS:
            raise
        raise ParameterError(_API_OPTIONS[exc.name], exc.value, exc.expected) from exc


def parse_arm_q(hybrid: HybridRobot, items: Sequence[str] | None) -> np.ndarray:
    """``--arm-q`` to arm joint values [rad or m] (limits are checked by the hybrid functions).

    Raises:
        MissingOptionError: No ``--arm-q``.
        ParameterError: A value not of the grammar.
        ConfigurationError: Not one value per arm joint.
    """
    names = ", ".join(f"{j} [{u}]" for j, u in zip(hybrid.arm_joints, hybrid.arm_units))
    if not items:
        raise MissingOptionError("--arm-q", f"{hybrid.n_arm} arm joint values with --mount ({names})")
    if len(items) != hybrid.n_arm:
        raise ConfigurationError(list(items), f"--arm-q with {hybrid.n_arm} values ({names})")
    return np.array([parse_number(text, unit=unit, axis=joint)
                     for text, unit, joint in zip(items, hybrid.arm_units, hybrid.arm_joints)])


def machine_block(hybrid: HybridRobot, arm_q: np.ndarray, at: Sequence[float] | None) -> dict[str, Any]:
    """What was mounted, where (``at`` as given, [m, rad]), and at which joint values."""
    return {
        "arm": hybrid.arm.name, "source": hybrid.arm.source, "mount_frame": hybrid.mount_frame,
        "tool_frame": hybrid.model.frames[hybrid.tool_frame].name,
        "at": [float(v) for v in at] if at is not None else [0.0] * 6,
        "at_axes": list(AT_AXES), "arm_joints": list(hybrid.arm_joints), "arm_units": list(hybrid.arm_units),
        "arm_q": arm_q.tolist(), "joint_stiffness": hybrid.joint_stiffness.tolist(),
        "coordinates": list(hybrid.coordinates),
    }


def pose_block(hybrid: HybridRobot, q: np.ndarray, arm_q: np.ndarray) -> dict[str, Any]:
    """The tool tip's placement in the world: translation [m], rotation, roll-pitch-yaw [rad]."""
    oMt = tool_pose(hybrid, q, arm_q)
    return {"translation": oMt.translation.tolist(), "rotation": oMt.rotation.tolist(),
            "rpy": pin.rpy.matrixToRpy(oMt.rotation).tolist()}


def platform_wrench(compliance: ToolCompliance, force: Sequence[float], moment: Sequence[float]
                    ) -> tuple[list[float], list[float]]:
    """A tool-tip wrench as it reaches the platform centre: (F, M + (T - P) x F)."""
    lever = compliance.tool_position - compliance.platform_position
    f = np.asarray(force, dtype=float)
    return f.tolist(), (np.asarray(moment, dtype=float) + np.cross(lever, f)).tolist()


def tool_block(
    hybrid: HybridRobot, q: np.ndarray, arm_q: np.ndarray, *, at: Sequence[float] | None,
    models: Sequence[str], parameters: ModelParameters,
) -> tuple[dict[str, Any], ToolCompliance]:
    """``stiffness``'s ``tool`` block, and the tool compliance it shows.

    The block holds the machine, the tool pose, the compliance, and
    ``arm_alone`` (with a non-zero load), ``cct`` and ``vjm`` (when in ``models``);
    ``parameters`` gives k, the tool-tip load and the links.
    """
    k, force, moment = parameters.k, parameters.force, parameters.moment
    block = machine_block(hybrid, arm_q, at) | {"tool_pose": pose_block(hybrid, q, arm_q)}
    values = {m.name: m.evaluate(hybrid, q, arm_q, parameters) for m in asked_tool_models(models)}
    tc = values["compliance"]
    block["compliance"] = tc.as_dict()
    if any(force) or any(moment):
        block["arm_alone"] = compare_with_arm_alone(hybrid, q, arm_q, force=force, moment=moment,
                                                    k=k).as_dict()
    block |= {name: value.as_dict() for name, value in values.items() if name != "compliance"}
    return block, tc


def statics_tool_block(hybrid: HybridRobot, q: np.ndarray, arm_q: np.ndarray, eq: HybridEquilibrium,
                       *, at: Sequence[float] | None) -> dict[str, Any]:
    """``statics``'s ``tool`` block: the machine, the unloaded tool pose, the equilibrium."""
    return machine_block(hybrid, arm_q, at) | {"tool_pose": pose_block(hybrid, q, arm_q),
                                           "equilibrium": eq.as_dict()}


def tool_labels(hybrid: HybridRobot) -> dict[str, Any]:
    """Labels of the ``tool`` block's vectors and matrices for the text renderer."""
    arm, coords = list(hybrid.arm_joints), list(hybrid.coordinates)
    return {
        "arm_q": arm, "joint_stiffness": arm, "joint_torques": arm, "at": list(AT_AXES),
        "x": coords, "x_loaded": coords, "tangent_K": coords, "translation": ["x", "y", "z"],
        "rpy": ["roll", "pitch", "yaw"], "deflection": _TWIST, "deflection_hybrid": _TWIST,
        "deflection_arm_alone": _TWIST, "tangent_C_cartesian": _TWIST, "C_arm_alone": _TWIST,
        "platform_wrench": ["fx", "fy", "fz", "mx", "my", "mz"],
    }


def add_hybrid_sweep_options(parser: argparse.ArgumentParser) -> None:
    """``sweep``'s ``--mount`` options, and the tool load of the stiffness ratio."""
    add_mount_options(parser, loads=False)
    parser.add_argument("--force", type=number, nargs=3, default=None, metavar=("FX", "FY", "FZ"),
                        help="with --mount: a force at the tool tip [N], world axes, for the stiffness "
                             "ratio against the arm alone")
    parser.add_argument("--moment", type=number, nargs=3, default=None, metavar=("MX", "MY", "MZ"),
                        help="with --mount: a moment [N m], world axes, for the stiffness ratio")


def hybrid_grid_values(
    robot: Robot, hybrid: HybridRobot, args: argparse.Namespace
) -> tuple[dict[str, Any], dict[str, float]]:
    """The values of each coordinate of ``hybrid`` that ``--grid`` and ``--arm-q`` give.

    Passive axes not in ``--grid`` take the home pose of ``robot`` (the
    parallel module); arm joints not in it take their ``--arm-q`` value.

    Returns:
        ``{coordinate: values}`` [m, rad] for :func:`upspu_pin.hybrid.sweep.hybrid_grid`, and the
        passive axes filled in at the home pose (``{axis: value}``).

    Raises:
        ParameterError: A bad ``--grid`` item, or arm joints in neither ``--grid`` nor ``--arm-q``.
    """
    from upspu_pin.hybrid.axes import parse_coordinates

    given = parse_coordinates(hybrid, args.grid, option="--grid")
    passive = {j: v for j, v in given.items() if j not in hybrid.arm_joints}
    filled = fill_unset(robot, passive, option="--grid")
    values: dict[str, Any] = {j: v.values for j, v in passive.items()}
    values |= {j: [v] for j, v in filled.items()}
    values |= {j: v.values for j, v in given.items() if j in hybrid.arm_joints}
    unset = [j for j in hybrid.arm_joints if j not in values]
    if unset:
        if not args.arm_q:
            raise ParameterError("--grid", " ".join(args.grid),
                                 f"the arm joints ({', '.join(unset)}) in --grid, or --arm-q for them")
        arm_q = parse_arm_q(hybrid, args.arm_q)
        values |= {j: [float(arm_q[hybrid.arm_joints.index(j)])] for j in unset}
    return values, filled


def run_hybrid_sweep(robot: Robot, hybrid: HybridRobot, args: argparse.Namespace, out: str) -> int:
    """``sweep --mount``: passive and arm axes in ``--grid``, the tool-tip compliance to ``out``.

    Arm joints not in ``--grid`` take their ``--arm-q`` value; passive axes
    not given stay at the home pose. ``--workers`` threads (default 1).

    Raises:
        ParameterError: A bad grid, a kernel other than ``auto``, or ``out`` not .csv/.npz.
    """
    from upspu_pin.hybrid.export import SUFFIXES, write_result
    from upspu_pin.hybrid.sweep import hybrid_grid, hybrid_sweep

    if not out.endswith(SUFFIXES):
        raise ParameterError("--out", out, f"a file name ending in {' or '.join(SUFFIXES)} with --mount")
    if args.kernel != "auto":
        raise ParameterError("--kernel", args.kernel, "auto with --mount (the hybrid sweep is per pose)")
    values, filled = hybrid_grid_values(robot, hybrid, args)
    qp, qa = hybrid_grid(hybrid, values, max_poses=args.max_poses)
    result = hybrid_sweep(hybrid, qp, qa, k=scalar_or_list(args.k), force=args.force or (0.0, 0.0, 0.0),
                          moment=args.moment or (0.0, 0.0, 0.0), full=args.full,
                          workers=getattr(args, "workers", None) or 1, max_poses=args.max_poses)
    write_result(result, out)
    home = ("; at the home pose: " + ", ".join(describe(j, v, axis_unit(robot, j)) for j, v in filled.items())
            if filled else "")
    print(f"{out}: {len(result)} poses of {hybrid.name} ({int(result.valid.sum())} valid, "
          f"{int(result.singular.sum())} singular, {int((~result.valid & ~result.singular).sum())} out of "
          f"limits), tool-tip compliance, {result.workers} thread(s){home}", file=sys.stderr)
    return 0
