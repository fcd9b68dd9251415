"""One loader for registered variants, URDF files and xacro files."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

from upspu_pin.description.convention import read_convention
from upspu_pin.description.generate import generate_urdf, process_xacro
from upspu_pin.description.naming import argument_name, design_name
from upspu_pin.description.parameters import DesignParameters, parse_parameters
from upspu_pin.description.registry import VARIANTS, get_variant
from upspu_pin.description.resources import model_file_problem, read_text
from upspu_pin.description.robot import Robot, build_robot
from upspu_pin.errors import ModelFileError, ParameterError, UnknownNameError, UpspuError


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
    if not isinstance(name_or_path, (str, os.PathLike)):
        raise UnknownNameError(
            f"model (a variant name or a file path, not {type(name_or_path).__name__})",
            repr(name_or_path), tuple(VARIANTS),
        )
    text = os.fspath(name_or_path)
    if not isinstance(text, str):
        raise ModelFileError(repr(text), "a path must be text, not bytes")
    path = Path(text)
    if text in VARIANTS:
        variant = get_variant(text)
        if params:
            design = parse_parameters(params, base=variant.params)
            urdf = generate_urdf(
                design, name=design_name(design, base=variant.name, base_params=variant.params)
            )
            return _build(urdf, source=f"{text} with {params}", design=design)
        return _build(read_text(variant.urdf_filename), source=text, design=variant.params)
    looks_like_path = (
        path.suffix in (".urdf", ".xacro", ".xml") or os.sep in text or os.path.lexists(text)
    )
    if not looks_like_path:
        get_variant(text)  # raises UnknownNameError listing the variants
    problem = model_file_problem(path)
    if problem:
        raise ModelFileError(text, problem)
    if text.endswith(".xacro"):
        mappings = {k: _as_arg(k, v) for k, v in params.items()}
        urdf = process_xacro(path, mappings)
        name = argument_name(path.name.split(".")[0], mappings) if mappings else None
        return _build(urdf, source=text, design=None, name=name)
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


def _build(urdf: str, *, source: str, design: DesignParameters | None, name: str | None = None) -> Robot:
    # The first parse of the text is defusedxml's, in read_convention; only
    # then does Pinocchio (urdfdom, TinyXML2) see the same text.
    convention = read_convention(urdf, source=source)
    with _captured_stderr() as messages:
        try:
            robot = build_robot(urdf, convention, source=source, params=design, name=name)
        except UpspuError:
            raise
        except (ValueError, RuntimeError) as exc:  # Pinocchio's URDF parser
            why = _urdfdom_reason(messages())
            raise ModelFileError(
                source, f"Pinocchio cannot build a model: {why or exc}"
            ) from exc
        leftover = messages()
    if any(line.strip().startswith("Error:") for line in leftover.splitlines()):
        raise ModelFileError(source, f"Pinocchio's URDF parser reports: {_urdfdom_reason(leftover)}")
    if leftover:  # urdfdom warned but built the model: let the user see it
        sys.stderr.write(leftover)
    return robot


@contextlib.contextmanager
def _captured_stderr() -> Iterator[Callable[[], str]]:
    """Capture what C++ code writes to file descriptor 2 (urdfdom's console).

    Yields a function that returns the text captured so far. Python's own
    ``sys.stderr`` is not touched.
    """
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2: nothing to capture
        yield lambda: ""
        return
    with tempfile.TemporaryFile() as buffer:
        with contextlib.suppress(ValueError, OSError):
            sys.stderr.flush()
        os.dup2(buffer.fileno(), 2)

        def read() -> str:
            buffer.seek(0)
            return buffer.read().decode("utf-8", "replace")

        try:
            yield read
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def _urdfdom_reason(text: str) -> str:
    """The first error urdfdom printed, on one line, without its source location."""
    lines = [line.strip() for line in text.splitlines()]
    errors = [line[len("Error:"):].strip() for line in lines if line.startswith("Error:")]
    return errors[0] if errors else " ".join(line for line in lines if line)[:300]
