"""Where the packaged xacro sources and URDF variants are.

``models/urdf/`` in the source tree is installed as the package data
``upspu_pin.urdf`` (see ``pyproject.toml``), so the installed package reads
its models through :mod:`importlib.resources`, never by guessing paths.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from importlib import resources
from pathlib import Path

from upspu_pin.errors import ModelFileError

#: The package that holds the xacro sources and the generated URDFs.
URDF_PACKAGE = "upspu_pin.urdf"
#: The family's top-level xacro file.
FAMILY_XACRO = "upspu.urdf.xacro"


def read_text(filename: str) -> str:
    """Read a packaged model file as text.

    Raises:
        ModelFileError: The file is not in the installed package.
    """
    try:
        return resources.files(URDF_PACKAGE).joinpath(filename).read_text(encoding="utf-8")
    except (OSError, ModuleNotFoundError) as exc:
        raise ModelFileError(
            filename, f"not found in the installed package {URDF_PACKAGE}: {exc}"
        ) from exc


@contextlib.contextmanager
def models_dir() -> Iterator[Path]:
    """A real folder holding the packaged xacro and URDF files (for xacro's includes)."""
    with resources.as_file(resources.files(URDF_PACKAGE).joinpath(FAMILY_XACRO)) as path:
        yield Path(path).parent
