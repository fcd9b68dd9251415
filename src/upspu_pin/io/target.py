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
  replacing it; on a read-only file system the message says so.

A folder output (a Zarr store, :func:`resolve_folder`) follows links the same
way and replaces only an existing folder that its caller recognises (or an
empty one); anything else is refused without being touched. A folder to
write files into (:func:`make_folder`) is created with its parents if
missing; a path that is something else is named for what it is.
"""

from __future__ import annotations

import errno
import os
import stat
from collections.abc import Callable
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


#: The reason given for a path on a read-only file system.
READ_ONLY = "the file system is read-only (EROFS)"


def read_only(path: Path) -> bool:
    """Whether ``path`` lies on a file system mounted read-only."""
    try:
        return bool(os.statvfs(path).f_flag & os.ST_RDONLY)
    except OSError:
        return False


def _follow(given: str) -> Path:
    """``given`` with its symbolic links followed to the final target (a link need not exist).

    Raises:
        OutputError: ``given`` is a loop of links or a dangling link.
    """
    dest = Path(given)
    try:
        link = dest.is_symlink()
    except OSError as exc:
        raise OutputError(given, exc.strerror or str(exc)) from exc
    if not link:
        return dest
    try:
        return Path(os.path.realpath(given, strict=True))
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(given, "it is a loop of symbolic links") from exc
        target = os.readlink(given)
        raise OutputError(
            given, f"it is a symbolic link to {target!r}, which does not exist; "
            "upspu-pin does not write through a dangling link"
        ) from exc


def os_reason(exc: OSError) -> str:
    """The reason of an :class:`OSError`, in words (a read-only file system named as such)."""
    if exc.errno == errno.EROFS:
        return READ_ONLY
    return exc.strerror or str(exc)


def resolve_target(path: str | os.PathLike[str]) -> tuple[Path, os.stat_result | None]:
    """The file an atomic write to ``path`` replaces, and its status (None if new).

    Symbolic links are followed to their final target.

    Raises:
        OutputError: ``path`` is a loop of links, a dangling link, a folder,
            a device, a FIFO or a socket, an existing file the user may not
            write, or its folder does not exist.
    """
    given = os.fspath(path)
    dest = _follow(given)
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
        if read_only(dest):
            raise OutputError(given, READ_ONLY)
        raise OutputError(given, "permission denied (the existing file is not writable)")
    folder = dest.parent if str(dest.parent) else Path(".")
    if not folder.is_dir():
        raise OutputError(given, f"folder {str(folder)!r} does not exist")
    return dest, status


def resolve_folder(
    path: str | os.PathLike[str], *, problem: Callable[[Path], str | None], accepted: str
) -> tuple[Path, bool]:
    """The folder an atomic folder write to ``path`` replaces (links followed), and whether it exists.

    Args:
        path: The destination.
        problem: Called with an existing, non-empty folder: why it may not be
            replaced (for example ``"it holds 'thesis.tex', ..."``), or None
            if it may.
        accepted: What may be at ``path``, for the messages (for example
            ``"a Zarr store written by upspu-pin"``).

    Raises:
        OutputError: ``path`` is a loop of links, a dangling link, not a
            folder, a folder ``problem`` refuses, or its parent folder does
            not exist. Nothing is opened or changed.
    """
    given = os.fspath(path)
    dest = _follow(given)
    try:
        status = os.stat(dest)
    except FileNotFoundError:
        status = None
    except OSError as exc:
        raise OutputError(given, os_reason(exc)) from exc
    refusal = f"upspu-pin replaces only {accepted} or an empty folder there, or creates a new one"
    if status is None:
        folder = dest.parent if str(dest.parent) else Path(".")
        if not folder.is_dir():
            raise OutputError(given, f"folder {str(folder)!r} does not exist")
        return dest, False
    if not stat.S_ISDIR(status.st_mode):
        raise OutputError(given, f"it is {file_kind(status.st_mode)}, not a folder; {refusal}")
    try:
        empty = not os.listdir(dest)
    except OSError as exc:
        raise OutputError(given, os_reason(exc)) from exc
    why = None if empty else problem(dest)
    if why is not None:
        raise OutputError(given, f"{why}; {refusal}")
    return dest, True


def make_folder(path: str | os.PathLike[str]) -> Path:
    """Create the folder ``path`` (and its parents) if missing, to write files into; return it.

    Raises:
        OutputError: ``path`` (or a parent) is not a folder (a file, a device,
            a dangling link...: the message says which), or it cannot be
            created (a read-only file system is named as such).
    """
    given = os.fspath(path)
    folder = _follow(given)
    try:
        status = os.stat(folder)
    except (FileNotFoundError, NotADirectoryError):
        status = None
    except OSError as exc:
        raise OutputError(given, os_reason(exc)) from exc
    if status is not None:
        if not stat.S_ISDIR(status.st_mode):
            raise OutputError(given, f"it is not a folder: {given} is {file_kind(status.st_mode)}")
        return folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        if exc.errno in (errno.ENOTDIR, errno.EEXIST):
            for parent in folder.parents:
                with_kind = _kind_if_not_folder(parent)
                if with_kind is not None:
                    raise OutputError(given, f"{str(parent)!r} is {with_kind}, not a folder") from exc
        raise OutputError(given, os_reason(exc)) from exc
    return folder


def _kind_if_not_folder(path: Path) -> str | None:
    """What ``path`` is if it exists and is not a folder (links followed), else None."""
    try:
        mode = os.stat(path).st_mode
    except OSError:
        return None
    return None if stat.S_ISDIR(mode) else file_kind(mode)
