"""What ``calibrate`` and ``plan-measurements`` share: the machine, what is fitted, the standard deviations.

Both commands take ``--fit``, the start values ``--k`` and
``--passive-stiffness`` (and a hybrid machine's ``--joint-stiffness`` with
``--mount``), ``--sigma-m``/``--sigma-rad`` and ``--json``, and read them
the same way: :func:`add_fit_options` declares them, :func:`fit_machine`,
:func:`start_passive` and :func:`sigma_pair` read them; both print their answer
with :func:`upspu_pin.cli.text.print_answer`.
"""

from __future__ import annotations

import argparse

from upspu_pin.accuracy.identification import FIT_PARAMETERS
from upspu_pin.accuracy.measurements import Machine
from upspu_pin.cli._extra_models import add_passive_option, parse_passive_stiffness
from upspu_pin.cli.mount_options import add_mount_options, mounted
from upspu_pin.cli.options import add_actuators, load_model, number
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness


def add_fit_options(parser: argparse.ArgumentParser, *, sigma: tuple[float, float] | None) -> None:
    """``--fit``, ``--k``, ``--passive-stiffness``, ``--sigma-m``/``--sigma-rad``, ``--json``, ``--mount``.

    Args:
        parser: The subcommand's parser.
        sigma: The defaults of ``--sigma-m`` [m] and ``--sigma-rad`` [rad]; None: no default
            (then they stand for the rows without their own ``sigma_m``/``sigma_rad``).
    """
    parser.add_argument(
        "--fit",
        nargs="+",
        default=["k"],
        metavar="NAME",
        help=f"the parameters to fit: {', '.join(FIT_PARAMETERS)} (default k)",
    )
    add_actuators(parser, compliance=False)
    add_passive_option(parser)
    for option, what, unit, default, column in (
        ("--sigma-m", "displacement", "m", None if sigma is None else sigma[0], "sigma_m"),
        ("--sigma-rad", "rotation", "rad", None if sigma is None else sigma[1], "sigma_rad"),
    ):
        parser.add_argument(
            option,
            type=number,
            default=default,
            metavar="S",
            help=f"standard deviation of a measured {what} [{unit}]"
            + (f", for rows without {column}" if default is None else f" ({default:g})"),
        )
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    add_mount_options(parser, loads=False)


def fit_machine(args: argparse.Namespace) -> tuple[Robot, Machine]:
    """The robot of MODEL and the machine to fit: that robot, or the hybrid machine of ``--mount``."""
    robot = load_model(args)
    hybrid = mounted(robot, args)
    return robot, (hybrid if hybrid is not None else robot)


def start_passive(args: argparse.Namespace) -> PassiveLegStiffness | None:
    """The start values of the passive leg's springs: ``--passive-stiffness``, or the defaults.

    The defaults when ``--fit`` names a spring without it; None (a rigid passive leg) otherwise.
    """
    if args.passive_stiffness is not None:
        return parse_passive_stiffness(args.passive_stiffness)
    if {"lateral", "torsion"} & set(args.fit):
        return parse_passive_stiffness(None)  # the default springs as start values
    return None


def sigma_pair(args: argparse.Namespace) -> tuple[float | None, float | None]:
    """(``--sigma-m``, ``--sigma-rad``) [m, rad]; a missing one is None.

    Raises:
        ParameterError: A value that is not > 0 (names the option).
    """
    for option, value in (("--sigma-m", args.sigma_m), ("--sigma-rad", args.sigma_rad)):
        if value is not None and not value > 0:
            raise ParameterError(option, value, "a standard deviation > 0")
    return (args.sigma_m, args.sigma_rad)
