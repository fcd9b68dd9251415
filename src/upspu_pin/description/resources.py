"""Where the packaged xacro sources and URDF variants are.

``models/urdf/`` in the source tree is installed as the package data
``upspu_pin.urdf`` (see ``pyproject.toml``), so the installed package reads
its models through :mod:`importlib.resources`, never by guessing paths.
"""

from __future__ import annotations

import contextlib
import errno
import os
from collections.abc import Iterator
from importlib import resources
from pathlib import Path

from upspu_pin.errors import ModelFileError
from upspu_pin.io.target import file_kind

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


#: Why a path of each kind (:func:`upspu_pin.io.target.file_kind`) is no model file.
_NOT_A_MODEL_FILE = {
    "a folder": "it is a folder, not a file",
    "a character device": "it is a character device (such as /dev/null), not a model file",
    "a FIFO (named pipe)": "it is a FIFO (named pipe), not a model file; upspu-pin reads regular files only",
    "not a regular file": "it is not a regular file",
}


def model_file_problem(path: str | os.PathLike[str]) -> str:
    """What keeps ``path`` from being read as a model file, or ``""`` if it is a regular file.

    Symbolic links are followed. The answer names what the path is (a
    folder, a device such as ``/dev/null``, a FIFO, a socket, a loop of
    symbolic links, a dangling link), so that "file not found" is said only
    of a path where nothing is. Nothing is opened: a FIFO is never read.
    """
    text = os.fspath(path)
    try:
        status = os.stat(text)
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return "it is a loop of symbolic links"
        if exc.errno == errno.ENOENT and os.path.islink(text):
            return f"it is a symbolic link to {os.readlink(text)!r}, which does not exist"
        if exc.errno == errno.ENOENT:
            return "file not found"
        if exc.errno == errno.ENAMETOOLONG:
            return "the file name is too long"
        return f"cannot read it: {exc.strerror or exc}"
    kind = file_kind(status.st_mode)
    if kind == "a regular file":
        return ""
    return _NOT_A_MODEL_FILE.get(kind, f"it is {kind}, not a model file")
