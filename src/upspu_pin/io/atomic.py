"""Atomic file writes: a temporary file in the same folder, then a rename.

Every file upspu_pin writes (URDF, CSV, NPZ, PNG, HTML) goes through
:func:`atomic_open`: the data goes to a hidden temporary file beside the
destination, which is flushed, synced and then renamed onto the destination
with :func:`os.replace`. A reader sees the old file or the new one, never half
of one; if the writer fails (an exception, a full disk, Ctrl-C, SIGTERM in the
CLI) the old file is left as it was and the temporary file is removed.

What is replaced (:mod:`upspu_pin.io.target`): a symbolic link is followed and
its target replaced; a device, FIFO or socket is refused. The new file keeps
the mode and, where the user may set them, the owner and group of the file it
replaces; a new file gets ``0o666`` minus the umask. A hard link is broken, as
by every rename-based tool (``sed -i``, ``rsync``, ``git``): the other names of
the old file keep the old content. Temporary files left by a killed writer are
removed by the next write to the same destination (:mod:`upspu_pin.io.tempname`).

A folder (a Zarr store) is written the same way by :func:`atomic_folder`: into
a hidden, locked staging folder beside the destination, which then takes the
destination's place in one step (Linux's ``renameat2(RENAME_EXCHANGE)``; where
that is missing, two renames). Only a folder the caller recognises, or an
empty one, is replaced; a link is followed to its target.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, TypeVar

from upspu_pin.errors import OutputError
from upspu_pin.io import tempname
from upspu_pin.io.target import os_reason, resolve_folder, resolve_target

_Staged = TypeVar("_Staged", str, Path)  # a staging file's name, or a staging folder


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[bytes]]:
    """Open a temporary file beside ``path`` and rename it onto ``path`` on success.

    If the body raises, the temporary file is removed and ``path`` is left as
    it was.

    Args:
        path: The destination (a symbolic link is followed to its target).
        mode: ``"wb"`` or ``"w"`` (UTF-8).

    Raises:
        OutputError: The folder does not exist or cannot be written, ``path``
            is a folder, a device, a FIFO, a socket, a dangling link or a loop
            of links, or writing fails (for example a full disk); the original
            :class:`OSError` is the cause.
    """
    shown = os.fspath(path)
    dest, old = resolve_target(path)
    fd, tmp = _staging(dest, shown, tempname.create)
    try:
        _copy_metadata(fd, old)
        with tempname.handle_of(fd, mode) as handle:
            yield handle
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, dest)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise OutputError(shown, os_reason(exc)) from exc
        raise


@contextlib.contextmanager
def atomic_folder(
    path: str | os.PathLike[str], *, problem: Callable[[Path], str | None], accepted: str
) -> Iterator[Path]:
    """A new staging folder beside ``path``, put in ``path``'s place when the block ends well.

    A reader sees the old folder or the new one, never a part. The staging
    folder (and, after the swap, the old folder) is removed in any case; when
    the block raises, ``path`` is left as it was. A staging folder left by a
    killed writer is removed by the next write to the same destination.

    Args:
        path: The destination (a symbolic link is followed to its target).
        problem: Why an existing, non-empty folder at ``path`` may not be
            replaced, or None if it may (checked before and again just before
            the swap).
        accepted: What may be replaced, for the messages.

    Raises:
        OutputError: ``path`` is not a folder, a folder ``problem`` refuses, a
            dangling link..., or the folder cannot be made or renamed (or the
            block raised an OSError).
    """
    shown = os.fspath(path)
    dest, _ = resolve_folder(path, problem=problem, accepted=accepted)
    fd, tmp = _staging(dest, shown, tempname.create_folder)
    try:
        yield tmp
        dest, exists = resolve_folder(path, problem=problem, accepted=accepted)  # again, just before
        if exists:
            _swap(tmp, dest)  # tmp now holds the old folder, removed below
        else:
            os.rename(tmp, dest)
    except OSError as exc:
        raise OutputError(shown, os_reason(exc)) from exc
    finally:
        os.close(fd)
        with contextlib.suppress(OSError):
            if tmp.is_dir() and not tmp.is_symlink():
                shutil.rmtree(tmp)


def _staging(dest: Path, shown: str, create: Callable[[Path], tuple[int, _Staged]]) -> tuple[int, _Staged]:
    """What a killed writer left beside ``dest`` removed, a new staging file or folder from ``create``.

    Raises:
        OutputError: ``create`` fails (it names ``shown``, the path as the caller gave it).
    """
    tempname.remove_stale(dest)
    try:
        return create(dest)
    except OSError as exc:
        raise OutputError(shown, os_reason(exc)) from exc


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _swap(new: Path, old: Path) -> None:
    """Exchange the folders ``new`` and ``old`` atomically (two renames where Linux's exchange is missing)."""
    libc = ctypes.CDLL(None, use_errno=True)
    renameat2 = getattr(libc, "renameat2", None)
    if renameat2 is not None:
        if renameat2(_AT_FDCWD, os.fsencode(new), _AT_FDCWD, os.fsencode(old), _RENAME_EXCHANGE) == 0:
            return
        code = ctypes.get_errno()
        if code not in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
            raise OSError(code, os.strerror(code), os.fspath(old))
    aside = Path(tempfile.mkdtemp(prefix=f".{tempname.stem_for(old.name)}.{os.getpid()}.",
                                  suffix=tempname.SUFFIX, dir=old.parent))
    os.replace(old, aside)  # a folder onto an empty folder
    try:
        os.rename(new, old)
    except OSError:
        os.replace(aside, old)
        raise
    os.rename(aside, new)  # the old folder where the caller removes it


def _copy_metadata(fd: int, old: os.stat_result | None) -> None:
    """Give the temporary file the old file's mode, owner and group (or the umask's mode)."""
    if old is None:
        os.fchmod(fd, 0o666 & ~_umask())
        return
    with contextlib.suppress(OSError):  # as sed -i: keep what we may keep
        os.fchown(fd, old.st_uid, old.st_gid)
    with contextlib.suppress(OSError):
        os.fchown(fd, -1, old.st_gid)
    mode = stat.S_IMODE(old.st_mode)
    now = os.fstat(fd)
    if (now.st_uid, now.st_gid) != (old.st_uid, old.st_gid):
        mode &= ~(stat.S_ISUID | stat.S_ISGID)  # never hand set-id bits to another owner
    os.fchmod(fd, mode)


def _umask() -> int:
    """The process's umask, read without changing it where Linux allows."""
    with contextlib.suppress(OSError, ValueError), open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("Umask:"):
                return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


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
