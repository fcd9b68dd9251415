"""Options shared by several subcommands: models, parameters, poses, actuators, lists.

Poses and axes follow the one grammar of :mod:`upspu_pin.description.axes`;
:func:`accept_negative_values` makes a parser read ``-15deg`` as a value.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np

from upspu_pin.description.axes import NEGATIVE_VALUE, parse_pose
from upspu_pin.description.load import load
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.io.target import make_folder as make_folder  # the subcommands import it from here

_NUMBER = re.compile(r"^\s*[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?\s*$", re.ASCII)


def accept_negative_values(parser: argparse.ArgumentParser) -> None:
    """Let ``parser`` read words like ``-15deg``, ``-0.5m`` and ``-1e-3`` as values, not options."""
    parser._negative_number_matcher = NEGATIVE_VALUE  # argparse's hook for negative numbers


def number(text: str) -> float:
    """An argparse type: a finite decimal number in ASCII digits (no ``_``, no ``inf``/``nan``)."""
    if not _NUMBER.match(text):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (ASCII digits, e.g. 1000 or 1e-3)")
    value = float(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def add_model(parser: argparse.ArgumentParser) -> None:
    """``MODEL`` and ``--param NAME=VALUE``; words like ``-15deg`` are values in this parser."""
    accept_negative_values(parser)
    parser.add_argument(
        "model", metavar="MODEL", help="a registered variant, or a URDF or xacro path"
    )
    parser.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE",
        help="a generator parameter (m, passive, rb, rp, base_angle, platform_angle [deg], ...), "
             "each at most once",
    )


def add_pose(
    parser: argparse.ArgumentParser, *, required: bool = True, what: str = "passive coordinates"
) -> None:
    """``--q Q [Q ...]``: n values in joint order, or ``AXIS=VALUE`` items (others at home)."""
    parser.add_argument(
        "--q", nargs="+", required=required, metavar="Q",
        help=f"{what}: n values in the model's passive joint order (m, rad; angles also like "
             "-15deg), or AXIS=VALUE items (z=0.66 theta2=10deg; axes not given take the home pose)",
    )


#: Why ``--c`` is no input of a command without the KCM (``add_actuators(compliance=False)``).
NO_COMPLIANCE = ("--c is the KCM's actuator compliance [m/N], which this command does not use: "
                 "its actuators are springs of stiffness --k [N/m] (for a compliance c, give --k 1/c)")


def add_actuators(parser: argparse.ArgumentParser, *, compliance: bool = True, legs: bool = True) -> None:
    """``--k K [K ...]`` and ``--c C [C ...]``: one value, or one per leg (unless ``legs`` is False).

    Without ``compliance`` the parser still knows ``--c``, as a usage error
    that says why (:data:`NO_COMPLIANCE`), not as an unknown option.
    """
    def each(example: str) -> str:
        return f", or one per leg ({example})" if legs else " (one for every leg)"

    parser.add_argument("--k", type=number, nargs="+", default=[1000.0], metavar="K",
                        help=f"actuator stiffness [N/m]: one value{each('--k 1000 1200 900')} (default 1000)")
    if compliance:
        parser.add_argument("--c", type=number, nargs="+", default=[1e-3], metavar="C",
                            help=f"actuator compliance [m/N] (KCM): one value{each('--c 1e-3 8e-4 1.1e-3')} "
                            "(default 0.001)")
    else:
        parser.add_argument("--c", action=Refused, nargs="*", reason=NO_COMPLIANCE, help=argparse.SUPPRESS)


def add_pose_command(
    sub: argparse._SubParsersAction[argparse.ArgumentParser],
    name: str,
    *,
    summary: str,
    description: str,
    what: str = "passive coordinates",
    compliance: bool = True,
) -> argparse.ArgumentParser:
    """A subcommand at one pose: its parser, with ``MODEL``, ``--q`` and the actuators' options first.

    Args:
        sub: The subparsers of ``upspu-pin``.
        name: The subcommand.
        summary: Its line in ``upspu-pin --help``.
        description: Its ``--help`` text.
        what: What ``--q`` is (:func:`add_pose`).
        compliance: Whether it takes ``--c`` (:func:`add_actuators`).
    """
    parser = sub.add_parser(name, help=summary, description=description)
    add_model(parser)
    add_pose(parser, what=what)
    add_actuators(parser, compliance=compliance)
    return parser


def load_pose(args: argparse.Namespace) -> tuple[Robot, np.ndarray]:
    """The robot of ``MODEL`` and ``--param``, and the pose ``--q`` [m, rad] on it."""
    robot = load_model(args)
    return robot, parse_pose(robot, args.q)


def add_limit(parser: argparse.ArgumentParser, option: str, what: str) -> None:
    """A size limit such as ``--max-poses N`` (default: the environment variable or the built-in limit)."""
    parser.add_argument(option, type=count, default=None, metavar="N",
                        help=f"raise (or lower) the limit on the number of {what}, on purpose "
                             "(default: the UPSPU_* environment variable, else the built-in limit)")


def count(text: str) -> int:
    """An argparse type: a whole number >= 1 in ASCII digits."""
    if not (text.isascii() and text.strip().isdigit()) or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number >= 1")
    return int(text)


def scalar_or_list(values: Sequence[float]) -> float | list[float]:
    """A repeated float option (``--k``, ``--c``, ``--joint-stiffness``) as the API takes it.

    One value gives one float; more give the list (one value per leg or joint,
    checked by the API). Not :func:`upspu_pin.mechanics.actuators.per_leg`,
    which checks a value and spreads it over the legs.
    """
    return float(values[0]) if len(values) == 1 else [float(v) for v in values]


def single(values: Sequence[float], option: str) -> float:
    """``--k``/``--c`` where only one value is supported.

    Raises:
        ParameterError: More than one value.
    """
    if len(values) != 1:
        raise ParameterError(option, " ".join(f"{v:g}" for v in values),
                             "one value (one per leg is not supported by this command)")
    return float(values[0])


def parse_params(items: list[str]) -> dict[str, str]:
    """``NAME=VALUE`` strings to a dict (values stay strings: they are parsed as data later).

    Raises:
        ParameterError: An item has no ``=``, or a name is given twice.
    """
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise ParameterError(item, item, "NAME=VALUE, for example rb=0.2")
        if name in out:
            raise ParameterError(name, value.strip(), f"each name once ({name}={out[name]} is given too)")
        out[name] = value.strip()
    return out


def parse_list(values: Sequence[str], choices: Sequence[str], *, kind: str) -> tuple[str, ...]:
    """Names from repeated options and comma lists (``["tsm,kcm", "dsm"]``), in order, once each.

    ``all`` stands for every choice.

    Raises:
        UnknownNameError: A name is not one of ``choices``.
    """
    names: list[str] = []
    for value in values:
        if not isinstance(value, str):
            raise UnknownNameError(kind, str(value), (*choices, "all"))
        for name in (n.strip().lower() for n in value.split(",")):
            if not name:
                continue
            if name == "all":
                names += choices
            elif name in choices:
                names.append(name)
            else:
                raise UnknownNameError(kind, name, (*choices, "all"))
    return tuple(dict.fromkeys(names))


def load_model(args: argparse.Namespace) -> Robot:
    """Load ``args.model`` with ``args.param``."""
    return load(args.model, **parse_params(args.param))


def design_payload(robot: Robot) -> dict[str, Any]:
    """``model`` (the robot's name) and ``params`` (its :class:`DesignParameters`, or None)."""
    params = robot.params
    return {"model": robot.name,
            "params": dataclasses.asdict(params) if params is not None else None}


def warn(command: str, message: str) -> None:
    """One ``upspu-pin COMMAND: warning: ...`` line on standard error."""
    print(f"upspu-pin {command}: warning: {message}", file=sys.stderr)


class DeprecatedAlias(argparse.Action):
    """An old option name: stores like the new one and warns once on standard error.

    Use as ``parser.add_argument("--old", action=DeprecatedAlias, dest="new",
    help=argparse.SUPPRESS, new_option="--new", choices=...)``.
    """

    def __init__(self, option_strings: Sequence[str], dest: str, *, new_option: str, **kwargs: Any) -> None:
        self.new_option = new_option
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        """Store ``values`` under the new option's name and warn."""
        print(f"{parser.prog}: warning: {option_string} is deprecated; use {self.new_option}",
              file=sys.stderr)
        setattr(namespace, self.dest, values)


class Refused(argparse.Action):
    """An option a command knows but refuses, saying why: a usage error (exit 2) when given.

    Use as ``parser.add_argument("--c", action=Refused, nargs="*", reason="...",
    help=argparse.SUPPRESS)``.
    """

    def __init__(self, option_strings: Sequence[str], dest: str, *, reason: str, **kwargs: Any) -> None:
        self.reason = reason
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        """Fail with the reason (argparse's usage error: one line, exit 2)."""
        parser.error(self.reason)
