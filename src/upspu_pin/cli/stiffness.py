"""``upspu-pin stiffness``: the three models at one pose, as JSON or a table."""

from __future__ import annotations

import argparse
import json

import numpy as np

from upspu_pin.cli._extra_models import add_extra_model_options, extra_model_payload
from upspu_pin.cli.options import add_actuators, add_model, load_model
from upspu_pin.stiffness.models import stiffness_models


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "stiffness",
        help="TSM, KCM and DSM at one pose (and KSM, CCT, VJM with --models)",
        description="Compute the paper's three stiffness models at passive coordinates q "
        "(SI units: m, rad). KCM axes are [linear; angular] in LOCAL_WORLD_ALIGNED at the "
        "platform centre unless --kcm-order paper.",
    )
    add_model(p)
    p.add_argument("--q", type=float, nargs="+", required=True, metavar="Q",
                   help="passive coordinates, in the order of the model's passive joints")
    add_actuators(p)
    p.add_argument("--kcm-order", choices=("pinocchio", "paper"), default="pinocchio",
                   help="axis order of the KCM matrix")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_extra_model_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute and print."""
    robot = load_model(args)
    models = stiffness_models(robot, args.q, k=args.k, c=args.c, order=args.kcm_order)
    payload = {
        "model": robot.name,
        "passive_joints": list(robot.passive_joints),
        "units": {"q": list(robot.passive.units), "leg_lengths": "m"},
        "q": models.q.tolist(),
        "leg_lengths": models.leg_lengths.tolist(),
        "J": models.J.tolist(),
        "sigma": models.sigma.tolist(),
        "tsm": {"K": models.tsm.K.tolist(), "C": models.tsm.C.tolist(),
                "axes": list(models.tsm.axes), "k": models.tsm.k.tolist()},
        "kcm": {"C": models.kcm.C.tolist(), "axes": list(models.kcm.axes),
                "frame": models.kcm.frame, "order": models.kcm.order, "c": models.kcm.c.tolist()},
        "dsm": {"K": models.dsm.K.tolist(), "C": models.dsm.C.tolist(),
                "axes": list(models.dsm.axes), "k_prime": (models.dsm.scale * models.dsm.k).tolist()},
    }
    payload |= extra_model_payload(robot, args.q, args)
    if args.json:
        print(json.dumps(payload))
        return 0
    design = f" with {' '.join(args.param)}" if args.param else ""
    print(f"model {robot.name}{design}: q = " + ", ".join(
        f"{j} = {v:.6g} {u}" for j, v, u in zip(robot.passive_joints, models.q, robot.passive.units)))
    print("leg lengths [m]: " + " ".join(f"{v:.6f}" for v in models.leg_lengths))
    _table("TSM stiffness K", models.tsm.K, models.tsm.axes)
    _table("TSM compliance C", models.tsm.C, models.tsm.axes)
    _table(f"KCM compliance C ({models.kcm.frame})", models.kcm.C, models.kcm.axes)
    _table("DSM stiffness K'", models.dsm.K, models.dsm.axes)
    _table("DSM compliance C'", models.dsm.C, models.dsm.axes)
    return 0


def _table(title: str, matrix: np.ndarray, axes: tuple[str, ...]) -> None:
    width = max(12, *(len(a) + 1 for a in axes))
    print(f"\n{title}")
    print(" " * width + "".join(f"{a:>{width}}" for a in axes))
    for name, row in zip(axes, matrix):
        print(f"{name:<{width}}" + "".join(f"{v:>{width}.6g}" for v in row))
