"""Options and JSON of the models beyond the paper (KSM, CCT, VJM) for ``upspu-pin stiffness``.

This module registers no subcommand. ``cli/stiffness.py`` calls
:func:`add_extra_model_options` on its parser and merges
:func:`extra_model_payload` into its JSON; ``cli/statics.py`` uses the
parsers of ``--passive-stiffness`` and ``--link``.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence

import numpy as np

from upspu_pin.cli.options import number, parse_list, parse_params
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness
from upspu_pin.stiffness.cct import congruence_stiffness
from upspu_pin.stiffness.ksm import DEFAULT_PASSIVE, kinetostatic_stiffness
from upspu_pin.stiffness.vjm import LinkStiffness, virtual_joint_stiffness

#: The models this module adds.
EXTRA_MODELS = ("ksm", "cct", "vjm")
_PASSIVE_KEYS = {"lateral": "lateral", "torsion": "torsion"}
_LINK_KEYS = {"E": "E", "nu": "nu", "d": "diameter", "diameter": "diameter",
              "housing": "housing_length", "housing_length": "housing_length",
              "rod": "rod_length", "rod_length": "rod_length"}


def add_load_options(parser: argparse.ArgumentParser) -> None:
    """``--force FX FY FZ`` and ``--moment MX MY MZ`` (world axes, at the platform centre)."""
    parser.add_argument("--force", type=number, nargs=3, default=[0.0, 0.0, 0.0],
                        metavar=("FX", "FY", "FZ"), help="force at the platform centre [N], world axes")
    parser.add_argument("--moment", type=number, nargs=3, default=[0.0, 0.0, 0.0],
                        metavar=("MX", "MY", "MZ"),
                        help="moment [N m], world axes, a dead load (not conservative)")


def add_passive_option(parser: argparse.ArgumentParser) -> None:
    """``--passive-stiffness lateral=... torsion=...``."""
    parser.add_argument(
        "--passive-stiffness", nargs="+", default=None, metavar="NAME=VALUE",
        help="passive leg stiffness in its constrained directions: lateral=N/m torsion=N*m/rad "
             "(defaults 1e6 and 1e4)",
    )


def add_extra_model_options(parser: argparse.ArgumentParser) -> None:
    """``--models ksm,cct,vjm``, the load, ``--passive-stiffness`` and ``--link``."""
    parser.add_argument("--models", action="append", default=[], metavar="NAME[,NAME...]",
                        help="extra models, comma-separated or repeated: " + ", ".join(EXTRA_MODELS)
                             + " (all for every one)")
    add_load_options(parser)
    add_passive_option(parser)
    parser.add_argument(
        "--link", nargs="+", default=None, metavar="NAME=VALUE",
        help="VJM link parameters: E=Pa nu=1 d=m housing=m rod=m (default steel: E=210e9, "
             "nu=0.3, d=2*leg_radius, the URDF's housing and rod lengths); E=inf for rigid",
    )


def parse_models(values: str | Sequence[str]) -> tuple[str, ...]:
    """``["ksm,cct"]`` (or ``"ksm,cct"``) to ``("ksm", "cct")``.

    Raises:
        UnknownNameError: A name is not one of :data:`EXTRA_MODELS`.
    """
    return parse_list([values] if isinstance(values, str) else values, EXTRA_MODELS, kind="model")


def parse_passive_stiffness(items: Sequence[str] | None) -> PassiveLegStiffness:
    """``["lateral=1e6", "torsion=1e4"]`` to :class:`PassiveLegStiffness` (defaults if None)."""
    if not items:
        return DEFAULT_PASSIVE
    return PassiveLegStiffness(**_numbers(items, _PASSIVE_KEYS, "passive stiffness"))


def parse_links(items: Sequence[str] | None) -> LinkStiffness:
    """``["E=210e9", "d=0.032"]`` to :class:`LinkStiffness` (steel defaults if None)."""
    return LinkStiffness(**_numbers(items or [], _LINK_KEYS, "link parameter"))


def extra_model_payload(
    robot: Robot, q: Sequence[float] | np.ndarray, args: argparse.Namespace,
    *, k: float | Sequence[float],
) -> dict[str, object]:
    """The JSON entries ``ksm``, ``cct`` and ``vjm`` asked for by ``args.models``.

    Each entry carries its matrices, their axes and the parameters used;
    ``k`` is the actuator stiffness [N/m], one value or one per leg.
    """
    out: dict[str, object] = {}
    models = parse_models(args.models)
    passive = parse_passive_stiffness(args.passive_stiffness)
    if "ksm" in models:
        out["ksm"] = kinetostatic_stiffness(robot, q, k=k, passive=passive).as_dict()
    if "cct" in models:
        cct = congruence_stiffness(robot, q, force=args.force, moment=args.moment, k=k)
        out["cct"] = cct.as_dict() | {
            "note": "K_CCT at this pose with the actuator forces that balance the wrench; "
                    "for the stiffness at the loaded equilibrium use `upspu-pin statics`"}
    if "vjm" in models:
        links = parse_links(args.link)
        vjm = virtual_joint_stiffness(robot, q, k=k, links=links)
        out["vjm"] = {
            "K": vjm.K.tolist(), "C": vjm.C.tolist(), "axes": list(vjm.axes),
            "C_cartesian": vjm.C_cartesian.tolist(), "cartesian_axes": list(vjm.cartesian_axes),
            "frame": vjm.frame, "effective_k": vjm.effective_k.tolist(), "k": vjm.k.tolist(),
            "links": links.as_dict(robot),
        }
    return out


def _numbers(items: Sequence[str], keys: dict[str, str], kind: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, value in parse_params(list(items)).items():
        if name not in keys:
            raise UnknownNameError(kind, name, tuple(keys))
        try:
            number = float(value)
        except ValueError:
            raise ParameterError(name, value, "a number") from None
        if math.isnan(number):
            raise ParameterError(name, value, "a number")
        out[keys[name]] = number
    return out
