"""``upspu-pin dynamics``: natural frequencies and the self-weight deflection at one pose.

The JSON object has the model and its design parameters, the pose, and the
parts asked for with ``--parts``: ``frequencies``
(:func:`upspu_pin.natural_frequencies`: frequencies [Hz], circular
frequencies [rad/s], mass-normalised mode shapes, K and M_red) and
``self_weight`` (:func:`upspu_pin.self_weight_deflection` under the bodies'
weights and ``--payload``: the linear and the exact deflection, the linear
answer's error, the load). The text is that object rendered as aligned
tables (:mod:`upspu_pin.cli.text`), so both show the same content. A design
that cannot carry its weight is a failure (exit 1), as in ``statics``.
"""

from __future__ import annotations

import argparse

from upspu_pin.cli._extra_models import add_link_option, parse_links
from upspu_pin.cli.options import (
    add_pose_command,
    design_payload,
    load_pose,
    number,
    parse_list,
    scalar_or_list,
)
from upspu_pin.cli.text import Labels, pose_labels, print_answer
from upspu_pin.dynamics.frequencies import FREQUENCY_STIFFNESS, natural_frequencies
from upspu_pin.dynamics.self_weight import self_weight_deflection

#: The parts ``--parts`` can ask for.
PARTS = ("frequencies", "self_weight")


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = add_pose_command(
        sub, "dynamics", what="unloaded passive coordinates", compliance=False,
        summary="natural frequencies and mode shapes, and the deflection under self-weight and payload",
        description="At passive coordinates q: the natural frequencies and mode shapes of small "
        "free vibrations (the URDF's inertias, the TSM or VJM stiffness), and the deflection under "
        "the weight of every moving body plus --payload, both linear (CCT) and exact (the "
        "equilibrium under the configuration-dependent weights), with the linear answer's error. "
        "Text and --json show the same content.",
    )
    p.add_argument("--stiffness", type=str.upper, choices=FREQUENCY_STIFFNESS, default="TSM",
                   help="stiffness of the frequencies: TSM (rigid links) or VJM (flexible links) "
                        "(default TSM)")
    add_link_option(p)
    p.add_argument("--payload", type=number, default=0.0, metavar="KG",
                   help="payload mass [kg] on the platform (default 0)")
    p.add_argument("--payload-com", type=number, nargs=3, default=[0.0, 0.0, 0.0],
                   metavar=("X", "Y", "Z"), help="the payload's centre of mass in the platform frame [m]")
    p.add_argument("--nonlinear", action="store_true",
                   help="report the exact self-weight deflection as 'deflection' (default: the linear one; "
                        "both are always printed)")
    p.add_argument("--parts", action="append", default=[], metavar="NAME[,NAME...]",
                   help="what to compute, comma-separated or repeated: frequencies, self_weight "
                        "(default all)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Compute and print (text and --json show the same content)."""
    robot, q = load_pose(args)
    parts = parse_list(args.parts or ["all"], PARTS, kind="part")
    k = scalar_or_list(args.k)
    payload = design_payload(robot) | {
        "passive_joints": list(robot.passive_joints),
        "units": {"q": list(robot.passive.units), "frequencies": "Hz", "omega": "rad/s",
                  "modes": "m or rad per unit of modal coordinate [sqrt(kg) m]", "payload": "kg"},
        "q": [float(v) for v in q],
        "payload_kg": float(args.payload), "payload_com_m": [float(v) for v in args.payload_com],
    }
    if "frequencies" in parts:
        links = parse_links(args.link) if args.stiffness == "VJM" else None
        payload["frequencies"] = natural_frequencies(robot, q, k=k, stiffness=args.stiffness,
                                                     links=links).as_dict()
    if "self_weight" in parts:
        payload["self_weight"] = self_weight_deflection(
            robot, q, payload_mass=float(args.payload), payload_com=args.payload_com, k=k,
            nonlinear=bool(args.nonlinear)).as_dict()
    print_answer(payload, as_json=args.json, labels=dynamics_labels(robot.passive_joints, robot.m))
    return 0


def dynamics_labels(passive_joints: tuple[str, ...], m: int) -> Labels:
    """The text's labels: per mode, per passive joint, per leg, per Cartesian axis."""
    labels = pose_labels(passive_joints, m)
    joints = list(passive_joints)
    modes = [f"mode{j + 1}" for j in range(len(joints))]
    twist = ["x", "y", "z", "theta_x", "theta_y", "theta_z"]
    legs = [f"leg{i + 1}" for i in range(m)]
    labels |= {"frequencies_hz": modes, "omega_rad_s": modes, "modes": (joints, modes),
               "platform_deflection": twist, "wrench": ["fx", "fy", "fz", "mx", "my", "mz"],
               "exact_actuator_forces": legs, "payload_com_m": ["x", "y", "z"]}
    for key in ("deflection", "linear_deflection", "exact_deflection", "linear_error",
                "linear_relative_error", "generalized_force"):
        labels[key] = joints
    return labels
