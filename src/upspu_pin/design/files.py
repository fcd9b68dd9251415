"""Reading the optimiser's input files safely: regular files only, every read bounded.

A problem file, a checkpoint and a written front are read by
:func:`read_regular_file`: anything that is not a regular file (a FIFO,
which would block the reader, a device such as ``/dev/zero``, which would
never end, a socket, a folder) is refused before it is opened; the file is
opened without blocking (``O_NONBLOCK``) and checked again on its descriptor
(it may have been swapped in between); and no more than ``limit`` bytes are
read: a larger file is refused with its size and the limit.
"""

from __future__ import annotations

import os
import stat

from upspu_pin.errors import ModelFileError
from upspu_pin.io.target import file_kind

#: The largest problem file read [bytes] (explicit poses: some 25 bytes a value).
PROBLEM_FILE_LIMIT = 64 << 20
#: The largest ``front.json`` read [bytes].
FRONT_FILE_LIMIT = 256 << 20
_CHUNK = 1 << 20


def read_regular_file(path: str | os.PathLike[str], *, limit: int, what: str) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them.

    Args:
        path: The file (a symbolic link is followed).
        limit: The largest size read [bytes].
        what: What the file should be, for the error (``"a problem file"``).

    Raises:
        ModelFileError: ``path`` does not exist, cannot be read, is not a
            regular file (FIFO, device, socket, folder), or is larger than ``limit``.
    """
    shown = os.fspath(path)
    try:
        status = os.stat(path)
    except FileNotFoundError:
        raise ModelFileError(shown, "file not found") from None
    except OSError as exc:
        raise ModelFileError(shown, f"cannot read: {exc.strerror or exc}") from exc
    _check_status(shown, status, limit=limit, what=what)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0)
                     | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ModelFileError(shown, f"cannot read: {exc.strerror or exc}") from exc
    try:
        _check_status(shown, os.fstat(fd), limit=limit, what=what)  # swapped since the stat?
        chunks: list[bytes] = []
        size = 0
        while size <= limit:
            chunk = os.read(fd, min(_CHUNK, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    except OSError as exc:
        raise ModelFileError(shown, f"cannot read: {exc.strerror or exc}") from exc
    finally:
        os.close(fd)
    if size > limit:  # it grew while read
        raise ModelFileError(shown, f"it is larger than the limit of {limit:,} bytes for {what}")
    return b"".join(chunks)


def _check_status(shown: str, status: os.stat_result, *, limit: int, what: str) -> None:
    if not stat.S_ISREG(status.st_mode):
        raise ModelFileError(shown, f"it is {file_kind(status.st_mode)}, not {what} (a regular file); "
                             "upspu-pin reads regular files only")
    if status.st_size > limit:
        raise ModelFileError(shown, f"it is {status.st_size:,} bytes, larger than the limit of "
                             f"{limit:,} bytes for {what}")
