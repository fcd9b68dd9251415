"""``upspu-pin stiffness``: the stiffness models at one pose, as JSON or as aligned tables.

The text output is the JSON payload rendered by :mod:`upspu_pin.cli.text`, so
both show the same content: the model's name and design parameters, the
pose, the leg lengths, J_rigid and its singular values, TSM, KCM and DSM, and
the models asked for with ``--models`` (KSM, CCT, VJM). With ``--mount`` it
gains a ``tool`` block (:mod:`upspu_pin.cli.mount_options`): the arm, its placement
and joint values, the tool pose, the compliance at the tool tip, the arm-alone
comparison under ``--force``/``--moment`` (a load at the tool tip, carried to
the platform centre for the parallel module's own models) and the CCT and VJM
at the tool tip when asked for.
"""

from __future__ import annotations

import argparse
from typing import Any

from upspu_pin.cli._extra_models import (
    add_extra_model_options,
    extra_model_payload,
    model_parameters,
    parse_models,
)
from upspu_pin.cli.mount_options import (
    add_mount_options,
    mounted,
    parse_arm_q,
    parse_at,
    platform_wrench,
    tool_block,
    tool_labels,
)
from upspu_pin.cli.options import DeprecatedAlias, add_pose_command, design_payload, load_pose, scalar_or_list
from upspu_pin.cli.text import TWIST_UNITS, block_units, pose_labels, print_answer
from upspu_pin.stiffness import registry
from upspu_pin.stiffness.models import stiffness_models

#: The values of ``--kcm-axes``: Pinocchio's [linear; angular] order, or the paper's rows.
KCM_AXES = ("pinocchio", "paper")


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = add_pose_command(
        sub, "stiffness",
        summary="TSM, KCM and DSM at one pose (and KSM, CCT, VJM with --models)",
        description="Compute the paper's three stiffness models at passive coordinates q "
        "(SI units: m, rad; angles also in degrees, -15deg). KCM axes are [linear; angular] in "
        "LOCAL_WORLD_ALIGNED at the platform centre unless --kcm-axes paper. Text and --json "
        "show the same content.",
    )
    add_kcm_axes(p, default="pinocchio")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    add_extra_model_options(p)
    add_mount_options(p)
    p.set_defaults(func=run)


def add_kcm_axes(parser: argparse.ArgumentParser, *, default: str) -> None:
    """``--kcm-axes pinocchio|paper`` (and the deprecated ``--kcm-order``)."""
    parser.add_argument("--kcm-axes", choices=KCM_AXES, default=default,
                        help="KCM axes: pinocchio (x, y, z, theta_x, theta_y, theta_z, world-aligned) "
                             f"or paper (its printed row order) (default {default})")
    parser.add_argument("--kcm-order", action=DeprecatedAlias, dest="kcm_axes", new_option="--kcm-axes",
                        choices=KCM_AXES, help=argparse.SUPPRESS)


def run(args: argparse.Namespace) -> int:
    """Compute and print."""
    robot, q = load_pose(args)
    k, c = scalar_or_list(args.k), scalar_or_list(args.c)
    hybrid = mounted(robot, args)
    tool: dict[str, object] | None = None
    if hybrid is not None:
        tool, tc = tool_block(hybrid, q, parse_arm_q(hybrid, args.arm_q), at=parse_at(args.at),
                              models=parse_models(args.models), parameters=model_parameters(args, k=k))
        force, moment = platform_wrench(tc, args.force, args.moment)
        tool["platform_wrench"] = force + moment
        args = argparse.Namespace(**vars(args) | {"force": force, "moment": moment})
    models = stiffness_models(robot, q, k=k, c=c, order=args.kcm_axes)
    payload = design_payload(robot) | {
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
    payload |= extra_model_payload(robot, q, args, k=k)
    payload["units"] = model_units(payload, list(robot.passive.units))
    labels = pose_labels(robot.passive_joints, robot.m)
    if hybrid is not None:
        payload["tool"] = tool
        labels |= tool_labels(hybrid)
    print_answer(payload, as_json=args.json, labels=labels)
    return 0


def model_units(payload: dict[str, Any], q_units: list[str]) -> dict[str, Any]:
    """The ``units`` entry: q, the leg lengths, and every vector and matrix of the models present."""
    twist = list(TWIST_UNITS)
    stiffness, compliance = block_units("stiffness", q_units), block_units("compliance", q_units)
    cartesian = block_units("compliance", twist)
    units: dict[str, Any] = {
        "q": q_units, "leg_lengths": "m", "J": block_units("jacobian", ["m"], q_units),
        "sigma": "J's units (mixed where q mixes m and rad)",
        "tsm.K": stiffness, "tsm.C": compliance, "tsm.k": "N/m", "kcm.C": cartesian, "kcm.c": "m/N",
        "dsm.K": "tsm.K's units / sum(sigma^2) (J's units squared)",
        "dsm.C": "tsm.C's units * sum(sigma^2) (J's units squared)", "dsm.k_prime": "N/m / sum(sigma^2)",
    }
    for model in registry.models():  # every other model present: its C and K, by its space
        if model.name in payload and model.name not in ("tsm", "kcm", "dsm"):
            axes = q_units if model.space == "joint" else twist
            units[f"{model.name}.C"] = block_units("compliance", axes)
            if model.stiffness:
                units[f"{model.name}.K"] = block_units("stiffness", axes)
    if "ksm" in payload:
        units |= {"ksm.K_passive": block_units("stiffness", twist), "ksm.k": "N/m"}
    if "cct" in payload:
        units |= {"cct.K_g": stiffness, "cct.K_load": stiffness,
                  "cct.C_cartesian": cartesian, "cct.actuator_forces": "N", "cct.wrench": "N, N·m",
                  "cct.k": "N/m"}
    if "vjm" in payload:
        units |= {"vjm.C_cartesian": cartesian, "vjm.effective_k": "N/m", "vjm.k": "N/m"}
    return units
