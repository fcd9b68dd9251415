"""One loader for registered variants, URDF files and xacro files."""

from __future__ import annotations

import os
from pathlib import Path

from upspu_pin.description.convention import read_convention
from upspu_pin.description.generate import generate_urdf, process_xacro
from upspu_pin.description.parameters import DesignParameters, parse_parameters
from upspu_pin.description.registry import VARIANTS, get_variant
from upspu_pin.description.resources import read_text
from upspu_pin.description.robot import Robot, build_robot
from upspu_pin.errors import ModelFileError, ParameterError, UpspuError


def load(name_or_path: str | os.PathLike[str], **params: object) -> Robot:
    """Load a member of the family as a closed-chain :class:`Robot`.

    Args:
        name_or_path: A registered variant name (see :data:`VARIANTS`), a URDF
            path that follows the convention, or a xacro path.
        **params: For a variant: generator parameters that override the
            variant's (the URDF is then generated from the family xacro). For a
            xacro file: its arguments, each a plain number or identifier. Not
            allowed with a URDF file.

    Returns:
        The robot: Pinocchio model and data, one point-anchor constraint per
        leg, the legs and the passive chain.

    Raises:
        UnknownNameError: Not a registered name and not an existing file.
        ModelFileError: The file cannot be read or parsed.
        ConventionError: The URDF lacks closing frames or transmissions.
        ParameterError: A parameter is bad.
    """
    text = os.fspath(name_or_path)
    path = Path(text)
    if text in VARIANTS:
        variant = get_variant(text)
        if params:
            design = parse_parameters(params, base=variant.params)
            urdf = generate_urdf(design, name=variant.name)
            return _build(urdf, source=f"{text} with {params}", design=design)
        return _build(read_text(variant.urdf_filename), source=text, design=variant.params)
    looks_like_path = path.suffix in (".urdf", ".xacro", ".xml") or os.sep in text
    if not looks_like_path:
        get_variant(text)  # raises UnknownNameError listing the variants
    if not path.is_file():
        raise ModelFileError(text, "file not found")
    if text.endswith(".xacro"):
        mappings = {k: _as_arg(k, v) for k, v in params.items()}
        return _build(process_xacro(path, mappings), source=text, design=None)
    if params:
        raise ParameterError(
            next(iter(params)), next(iter(params.values())),
            "no parameters: a URDF file is loaded as it is (give a variant name or a xacro file)",
        )
    try:
        urdf = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(text, f"cannot read: {exc}") from exc
    return _build(urdf, source=text, design=None)


def _as_arg(name: str, value: object) -> str:
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise ParameterError(name, value, "a number or a plain identifier")
    return repr(value) if isinstance(value, float) else str(value)


def _build(urdf: str, *, source: str, design: DesignParameters | None) -> Robot:
    convention = read_convention(urdf, source=source)
    try:
        return build_robot(
            urdf,
            convention,
            source=source,
            params=design,
        )
    except ValueError as exc:  # Pinocchio's URDF parser raises ValueError
        if isinstance(exc, UpspuError):
            raise
        raise ModelFileError(source, f"Pinocchio cannot build a model: {exc}") from exc
