"""Where an atomic write really goes: symbolic links followed, devices and FIFOs refused.

The rules, chosen as the most trusted tools do them (see ``docs/errors.md``):

* a symbolic link is followed to its final target, and the target is replaced
  atomically (as ``sed -i --follow-symlinks`` and editors do); the link stays
  a link. A dangling link or a loop of links is refused (as GNU ``cp``
  refuses "not writing through dangling symlink");
* anything that is not a regular file (a character or block device such as
  ``/dev/null``, a FIFO, a socket) is refused: it is never replaced, and it is
  never written in place (``sed -i`` refuses "not a regular file");
* an existing file that the user may not write is refused (as a shell
  redirection ``>`` and ``cp`` refuse), although the folder would allow
  replacing it.
"""

from __future__ import annotations

import errno
import os
import stat
from pathlib import Path

from upspu_pin.errors import OutputError

_KINDS = (
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
    (stat.S_ISDIR, "a folder"),
)


def file_kind(mode: int) -> str:
    """What a ``st_mode`` is, in words: ``"a regular file"``, ``"a FIFO (named pipe)"``..."""
    for test, name in _KINDS:
        if test(mode):
            return name
    return "a regular file" if stat.S_ISREG(mode) else "not a regular file"


def resolve_target(path: str | os.PathLike[str]) -> tuple[Path, os.stat_result | None]:
    """The file an atomic write to ``path`` replaces, and its status (None if new).

    Symbolic links are followed to their final target.

    Raises:
        OutputError: ``path`` is a loop of links, a dangling link, a folder,
            a device, a FIFO or a socket, an existing file the user may not
            write, or its folder does not exist.
    """
    given = os.fspath(path)
    dest = Path(given)
    try:
        link = dest.is_symlink()
    except OSError as exc:
        raise OutputError(given, exc.strerror or str(exc)) from exc
    if link:
        try:
            dest = Path(os.path.realpath(given, strict=True))
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise OutputError(given, "it is a loop of symbolic links") from exc
            target = os.readlink(given)
            raise OutputError(
                given, f"it is a symbolic link to {target!r}, which does not exist; "
                "upspu-pin does not write through a dangling link"
            ) from exc
    try:
        status: os.stat_result | None = os.stat(dest)
    except FileNotFoundError:
        status = None
    except OSError as exc:
        raise OutputError(given, exc.strerror or str(exc)) from exc
    if status is not None and not stat.S_ISREG(status.st_mode):
        kind = file_kind(status.st_mode)
        if stat.S_ISDIR(status.st_mode):
            raise OutputError(given, "it is a folder, not a file")
        raise OutputError(
            given, f"it is {kind}; upspu-pin writes regular files only and never replaces "
            "or writes into a device, FIFO or socket"
        )
    if status is not None and not os.access(dest, os.W_OK):
        raise OutputError(given, "permission denied (the existing file is not writable)")
    folder = dest.parent if str(dest.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(given, f"folder {str(folder)!r} does not exist")
    return dest, status
