"""Names that say which design a robot is: the base design and every parameter that differs from it.

``3ups_pu`` is the registered variant as shipped; ``3ups_pu+m4+rb0.2`` is
that variant with m = 4 and rb = 0.2 m; ``4ups_pu+rb0.25`` a design generated
from parameters alone whose base is the family default for m = 4 and PU.
Names use only letters, digits, ``_``, ``.``, ``+`` and ``-``, so that they
are valid URDF robot names and file names.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from upspu_pin.description.parameters import DesignParameters


def _value(value: object) -> str:
    text = value.lower() if isinstance(value, str) else format(value, ".12g")
    return text.replace("e+", "e")


def design_name(
    params: DesignParameters, *, base: str | None = None, base_params: DesignParameters | None = None
) -> str:
    """The name of the design ``params``.

    Args:
        params: The design.
        base: The name of the design it was derived from (a variant); default
            ``"<m>ups_<passive>"``.
        base_params: That design's parameters; default the family defaults
            for ``params.m`` and ``params.passive``.
    """
    if base is None:
        base = f"{params.m}ups_{params.passive.lower()}"
    if base_params is None:
        base_params = DesignParameters(m=params.m, passive=params.passive)
    changed = [
        f"{f.name}{_value(getattr(params, f.name))}"
        for f in dataclasses.fields(params)
        if getattr(params, f.name) != getattr(base_params, f.name)
    ]
    return "+".join([base, *changed])


def argument_name(stem: str, arguments: Mapping[str, str]) -> str:
    """The name of a robot made from a xacro file ``stem`` with ``arguments`` (sorted)."""
    return "+".join([stem, *(f"{k}{v}" for k, v in sorted(arguments.items()))])
