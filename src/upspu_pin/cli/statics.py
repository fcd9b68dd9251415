"""``upspu-pin statics``: the loaded equilibrium (nonlinear statics) at one pose."""

from __future__ import annotations

import argparse
import json

from upspu_pin.cli._extra_models import add_load_options, add_passive_option, parse_passive_stiffness
from upspu_pin.cli.options import add_model, load_model
from upspu_pin.statics.equilibrium import loaded_equilibrium


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "statics",
        help="loaded equilibrium under a wrench (nonlinear statics, Newton)",
        description="Solve the nonlinear statics: the actuators are linear springs (--k) about "
        "their lengths at --q; the wrench is a dead load (world axes, force at the platform "
        "centre). The passive leg is rigid unless --compliant-passive or --passive-stiffness. "
        "Prints q_loaded, the deflection [P - P0; log3(Q Q0^T)] (LOCAL_WORLD_ALIGNED at the "
        "platform centre), the actuator forces (positive in tension) and the tangent stiffness.",
    )
    add_model(p)
    p.add_argument("--q", type=float, nargs="+", required=True, metavar="Q",
                   help="unloaded passive coordinates, in the order of the model's passive joints")
    p.add_argument("--k", type=float, default=1000.0, help="actuator stiffness [N/m]")
    add_load_options(p)
    add_passive_option(p)
    p.add_argument("--compliant-passive", action="store_true",
                   help="compliant passive leg with the default stiffness")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Solve and print."""
    robot = load_model(args)
    compliant = args.compliant_passive or args.passive_stiffness is not None
    passive = parse_passive_stiffness(args.passive_stiffness) if compliant else None
    eq = loaded_equilibrium(robot, args.q, force=args.force, moment=args.moment, k=args.k,
                            passive=passive)
    if args.json:
        print(json.dumps({"model": robot.name, "passive_joints": list(robot.passive_joints)}
                         | eq.as_dict()))
        return 0
    print(f"model {robot.name}; wrench [N, N m] = {eq.wrench.tolist()}; "
          f"passive leg {'compliant ' + str(passive.as_dict()) if passive else 'rigid'}")
    print("q_loaded: " + ", ".join(f"{n} = {v:.9g}" for n, v in zip(robot.passive_joints, eq.q_loaded)))
    print("deflection [m, rad]: " + ", ".join(f"{a} = {v:.6g}" for a, v in zip(eq.axes, eq.deflection)))
    print("actuator forces [N]: " + " ".join(f"{v:.6g}" for v in eq.actuator_forces))
    print(f"Newton: {eq.iterations} iterations, {eq.load_steps} load steps, residual {eq.residual:.3e}")
    print("tangent K, axes " + ", ".join(eq.coordinates) + ":")
    for row in eq.K_tangent:
        print("  " + " ".join(f"{v:>14.6g}" for v in row))
    return 0
