"""Atomic file writes: a temporary file in the same folder, then a rename.

Every file upspu_pin writes (URDF, CSV, NPZ, PNG, HTML) goes through
:func:`atomic_open`: the data goes to a hidden temporary file beside the
destination, which is flushed, synced and then renamed onto the destination
with :func:`os.replace`. A reader sees the old file or the new one, never half
of one; if the writer fails (an exception, a full disk, Ctrl-C) the old file
is left as it was and the temporary file is removed.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

from upspu_pin.errors import OutputError


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[bytes]]:
    """Open a temporary file beside ``path`` and rename it onto ``path`` on success.

    If the body raises, the temporary file is removed and ``path`` is left as
    it was.

    Args:
        path: The destination.
        mode: ``"wb"`` or ``"w"``.

    Raises:
        OutputError: The folder does not exist or cannot be written, ``path``
            is a folder, or writing fails (for example a full disk); the
            original :class:`OSError` is the cause.
    """
    dest = Path(path)
    folder = dest.parent if str(dest.parent) else Path(".")
    if dest.is_dir():
        raise OutputError(str(dest), "it is a folder, not a file")
    if not folder.is_dir():
        raise OutputError(str(dest), f"folder {str(folder)!r} does not exist")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{dest.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise OutputError(str(dest), exc.strerror or str(exc)) from exc
    try:
        with os.fdopen(fd, mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        if dest.exists():
            with contextlib.suppress(OSError):
                os.chmod(tmp, dest.stat().st_mode & 0o777)
        else:
            os.chmod(tmp, 0o644)
        os.replace(tmp, dest)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError(str(dest), exc.strerror or str(exc)) from exc
        raise


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically.

    Raises:
        OutputError: ``path`` cannot be written.
    """
    with atomic_open(path, "wb") as handle:
        handle.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Raises:
        OutputError: ``path`` cannot be written.
    """
    atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_with(path: str | os.PathLike[str], writer: Callable[[IO[bytes]], None]) -> None:
    """Call ``writer(handle)`` on a temporary file, then rename it onto ``path``.

    This is for writers that want a file object (``numpy.savez``, matplotlib's
    ``savefig``). If ``writer`` raises, ``path`` keeps its old content.

    Raises:
        OutputError: ``path`` cannot be written.
    """
    with atomic_open(path, "wb") as handle:
        writer(handle)
