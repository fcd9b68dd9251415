"""``upspu-pin statics``: the loaded equilibrium (nonlinear statics) at one pose.

With ``--mount`` the machine is the parallel module with a serial arm on its
platform (:mod:`upspu_pin.cli.mount_options`): the wrench acts at the tool tip, the
arm joints are springs too, and the output is the machine and a ``tool``
block with the equilibrium of the whole chain
(:func:`upspu_pin.hybrid.hybrid_equilibrium`; the passive leg is rigid).
"""

from __future__ import annotations

import argparse

from upspu_pin.cli._extra_models import add_load_options, add_passive_option, parse_passive_stiffness
from upspu_pin.cli.mount_options import (
    add_mount_options,
    mounted,
    parse_arm_q,
    parse_at,
    statics_tool_block,
    tool_labels,
)
from upspu_pin.cli.options import add_pose_command, design_payload, load_pose, scalar_or_list
from upspu_pin.cli.text import TWIST_UNITS, block_units, pose_labels, print_answer
from upspu_pin.errors import ParameterError
from upspu_pin.hybrid.statics import hybrid_equilibrium
from upspu_pin.statics.equilibrium import loaded_equilibrium


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = add_pose_command(
        sub, "statics", what="unloaded passive coordinates", compliance=False,
        summary="loaded equilibrium under a wrench (nonlinear statics, Newton)",
        description="Solve the nonlinear statics: the actuators are linear springs (--k) about "
        "their lengths at --q; the wrench is a dead load (world axes, force at the platform "
        "centre). The passive leg is rigid unless --compliant-passive or --passive-stiffness. "
        "Prints q_loaded, the deflection [P - P0; log3(Q Q0^T)] (LOCAL_WORLD_ALIGNED at the "
        "platform centre), the actuator forces (positive in tension) and the tangent stiffness; "
        "text and --json show the same content.",
    )
    add_load_options(p)
    add_passive_option(p)
    p.add_argument("--compliant-passive", action="store_true",
                   help="compliant passive leg with the default stiffness")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_mount_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve and print (text and --json show the same content)."""
    robot, q = load_pose(args)
    compliant = args.compliant_passive or args.passive_stiffness is not None
    hybrid = mounted(robot, args)
    if hybrid is not None:
        if compliant:
            raise ParameterError("--mount", args.mount, "a rigid passive leg (no --compliant-passive "
                                 "or --passive-stiffness with --mount)")
        arm_q = parse_arm_q(hybrid, args.arm_q)
        heq = hybrid_equilibrium(hybrid, q, arm_q, force=args.force, moment=args.moment,
                                 k=scalar_or_list(args.k))
        tool = statics_tool_block(hybrid, q, arm_q, heq, at=parse_at(args.at))
        payload = design_payload(robot) | {"passive_joints": list(robot.passive_joints),
                                           "passive_leg": "rigid", "tool": tool}
        print_answer(payload, as_json=args.json,
                     labels=pose_labels(robot.passive_joints, robot.m) | tool_labels(hybrid))
        return 0
    passive = parse_passive_stiffness(args.passive_stiffness) if compliant else None
    eq = loaded_equilibrium(robot, q, force=args.force, moment=args.moment, k=scalar_or_list(args.k),
                            passive=passive)
    payload = design_payload(robot) | {"passive_joints": list(robot.passive_joints),
                                       "passive_leg": passive.as_dict() if passive else "rigid"}
    for key, value in eq.as_dict().items():
        payload[key] = value
        if key == "tangent_K_axes":
            payload["tangent_K_units"] = block_units("stiffness", list(eq.units))
        elif key == "tangent_C_cartesian":
            payload["tangent_C_cartesian_units"] = block_units("compliance", list(TWIST_UNITS))
    print_answer(payload, as_json=args.json,
                 labels=pose_labels(robot.passive_joints, robot.m) | {"x_loaded": list(eq.coordinates)})
    return 0
