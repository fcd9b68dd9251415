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
from upspu_pin.stiffness import registry
from upspu_pin.stiffness.ksm import DEFAULT_PASSIVE
from upspu_pin.stiffness.registry import ModelParameters
from upspu_pin.stiffness.vjm import LinkStiffness


def extra_models() -> tuple[str, ...]:
    """The models ``--models`` adds: every registered one beyond the paper's three."""
    kernel = registry.kernel_models()
    return tuple(name for name in registry.model_names() if name not in kernel)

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


def add_models_option(parser: argparse.ArgumentParser, *, note: str = "") -> None:
    """``--models NAME[,NAME...]``: the registered models beyond the paper's three."""
    parser.add_argument("--models", action="append", default=[], metavar="NAME[,NAME...]",
                        help="extra models, comma-separated or repeated: " + ", ".join(extra_models())
                             + " (all for every one)" + note)


def add_link_option(parser: argparse.ArgumentParser) -> None:
    """``--link E=... d=...``: the VJM's links."""
    parser.add_argument(
        "--link", nargs="+", default=None, metavar="NAME=VALUE",
        help="VJM link parameters: E=Pa nu=1 d=m housing=m rod=m (default steel: E=210e9, "
             "nu=0.3, d=2*leg_radius, the URDF's housing and rod lengths); E=inf for rigid",
    )


def add_extra_model_options(parser: argparse.ArgumentParser) -> None:
    """``--models ksm,cct,vjm``, the load, ``--passive-stiffness`` and ``--link``."""
    add_models_option(parser)
    add_load_options(parser)
    add_passive_option(parser)
    add_link_option(parser)


def parse_models(values: str | Sequence[str]) -> tuple[str, ...]:
    """``["ksm,cct"]`` (or ``"ksm,cct"``) to ``("ksm", "cct")``.

    Raises:
        UnknownNameError: A name is not one of :func:`extra_models`.
    """
    return parse_list([values] if isinstance(values, str) else values, extra_models(), kind="model")


def parse_passive_stiffness(items: Sequence[str] | None) -> PassiveLegStiffness:
    """``["lateral=1e6", "torsion=1e4"]`` to :class:`PassiveLegStiffness` (defaults if None)."""
    if not items:
        return DEFAULT_PASSIVE
    return PassiveLegStiffness(**_numbers(items, _PASSIVE_KEYS, "passive stiffness"))


def parse_links(items: Sequence[str] | None) -> LinkStiffness:
    """``["E=210e9", "d=0.032"]`` to :class:`LinkStiffness` (steel defaults if None)."""
    return LinkStiffness(**_numbers(items or [], _LINK_KEYS, "link parameter"))


def model_parameters(args: argparse.Namespace, *, k: float | Sequence[float]) -> ModelParameters:
    """The models' parameters from the flags: ``k``, the load, ``--passive-stiffness``, ``--link``."""
    return ModelParameters(k=k, passive=parse_passive_stiffness(args.passive_stiffness),
                           links=parse_links(args.link), force=tuple(args.force),
                           moment=tuple(args.moment))


def extra_model_payload(
    robot: Robot, q: Sequence[float] | np.ndarray, args: argparse.Namespace,
    *, k: float | Sequence[float],
) -> dict[str, object]:
    """The JSON entries of the models asked for by ``args.models`` (``ksm``, ``cct``, ``vjm``, ...).

    Each entry is the registry's (:meth:`upspu_pin.stiffness.registry.Model.as_payload`): its
    matrices, their axes and the parameters used; ``k`` is the actuator stiffness [N/m], one
    value or one per leg.
    """
    parameters = model_parameters(args, k=k)
    qa = np.asarray(q, dtype=float)
    out: dict[str, object] = {}
    for name in parse_models(args.models):
        model = registry.get(name)
        out[name] = model.as_payload(model.evaluate(robot, qa, parameters), robot, parameters)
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
