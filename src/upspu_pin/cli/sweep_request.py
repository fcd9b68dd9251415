"""The one place the CLI builds a :class:`~upspu_pin.batch.request.SweepRequest` from its flags.

``sweep`` and ``map`` take ``--models`` (any registered model beyond the paper's three,
:mod:`upspu_pin.stiffness.registry`), ``--passive-stiffness`` (KSM) and ``--link`` (VJM);
with ``cct`` among the models, ``--force`` and ``--moment`` are its load at the platform
centre. :func:`sweep_request` turns those and the actuator, kernel, worker and size flags
into the request that the library's sweeps take.
"""

from __future__ import annotations

import argparse
from typing import Any

from upspu_pin.batch.request import SweepRequest
from upspu_pin.cli._extra_models import (
    add_link_option,
    add_models_option,
    add_passive_option,
    parse_links,
    parse_models,
    parse_passive_stiffness,
)
from upspu_pin.cli.options import scalar_or_list
from upspu_pin.errors import ParameterError


def add_sweep_model_options(parser: argparse.ArgumentParser) -> None:
    """``--models``, ``--passive-stiffness`` and ``--link`` of a sweep or a map."""
    add_models_option(parser, note="; computed per pose; with cct, --force/--moment are its load at "
                                   "the platform centre")
    add_passive_option(parser)
    add_link_option(parser)


def models_of(args: argparse.Namespace) -> tuple[str, ...]:
    """The models asked for with ``--models``."""
    return parse_models(args.models) if args.models else ()


def sweep_request(args: argparse.Namespace, **fixed: Any) -> SweepRequest:
    """The request of ``args``' flags (``fixed`` sets more fields, e.g. ``progress``).

    Raises:
        UnknownNameError: An unknown model or parameter name.
        ParameterError: A bad value, or a load without ``cct`` among the models.
    """
    models = models_of(args)
    load = {name: tuple(getattr(args, name)) for name in ("force", "moment")
            if getattr(args, name, None) is not None}
    if load and "cct" not in models:
        option = "--" + next(iter(load))
        raise ParameterError(option, " ".join(f"{v:g}" for v in load[option[2:]]),
                             "a model under a load: --models cct, or a tool to load: --mount NAME_OR_URDF")
    fields: dict[str, Any] = {
        "models": models, "k": scalar_or_list(args.k),
        "passive": parse_passive_stiffness(args.passive_stiffness),
        "links": parse_links(args.link) if args.link else None, **load,
    }
    for name in ("c", "full", "kernel", "workers", "max_poses"):
        if getattr(args, name, None) is not None:
            fields[name] = scalar_or_list(args.c) if name == "c" else getattr(args, name)
    return SweepRequest(**(fields | fixed))
