"""Options shared by several subcommands: models, parameters, poses, actuators."""

from __future__ import annotations

import argparse

from upspu_pin.description.load import load
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError


def add_model(parser: argparse.ArgumentParser) -> None:
    """``MODEL`` and ``--param NAME=VALUE``."""
    parser.add_argument(
        "model", metavar="MODEL", help="a registered variant, or a URDF or xacro path"
    )
    parser.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE",
        help="a generator parameter (m, passive, rb, rp, base_angle, platform_angle [deg], ...)",
    )


def add_actuators(parser: argparse.ArgumentParser) -> None:
    """``--k`` and ``--c``."""
    parser.add_argument(
        "--k", type=float, default=1000.0, help="actuator stiffness [N/m] (TSM, DSM)"
    )
    parser.add_argument("--c", type=float, default=1e-3, help="actuator compliance [m/N] (KCM)")


def parse_params(items: list[str]) -> dict[str, str]:
    """``NAME=VALUE`` strings to a dict (values stay strings: they are parsed as data later).

    Raises:
        ParameterError: An item has no ``=``.
    """
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise ParameterError(item, item, "NAME=VALUE, for example rb=0.2")
        out[name.strip()] = value.strip()
    return out


def load_model(args: argparse.Namespace) -> Robot:
    """Load ``args.model`` with ``args.param``."""
    return load(args.model, **parse_params(args.param))
