"""Temporary files and folders of atomic writes: names that fit, that say whose they are, clean-up.

A temporary file (or folder: the staging folder of a Zarr store) is named
``.<name>.<pid>.<random>.upspu.tmp`` beside its
destination ``<name>``, with ``<name>`` shortened (on a UTF-8 character
boundary) so that the whole name fits the usual limit of 255 bytes. While it
is written, the writer holds an exclusive :func:`fcntl.flock` on it.

A writer killed by SIGKILL (or a power cut) cannot remove its temporary file
or folder. The next atomic write to the same destination removes such
leftovers (one rule for files and folders): a temporary of that destination
whose lock is free and whose writer (the ``<pid>`` in its name) is gone, or
that is older than :data:`STALE_AFTER`. A live writer's file is never
touched: it holds the lock.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import stat
import tempfile
import time
from pathlib import Path
from typing import IO

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: no locks, no clean-up of others' files
    fcntl = None  # type: ignore[assignment]

#: The longest file name most file systems allow [bytes].
NAME_MAX = 255
#: The end of every temporary file's name.
SUFFIX = ".upspu.tmp"
#: A free-locked temporary file older than this is stale even if its pid lives [s].
STALE_AFTER = 3600.0
#: Bytes kept for ``.``, ``.<pid>.``, mkstemp's 8 random characters and :data:`SUFFIX`.
_RESERVED = 1 + 1 + 10 + 1 + 8 + len(SUFFIX)


def stem_for(name: str) -> str:
    """``name`` shortened so that a temporary name built from it fits :data:`NAME_MAX` bytes."""
    budget = NAME_MAX - _RESERVED
    raw = os.fsencode(name)
    if len(raw) <= budget:
        return name
    cut = raw[:budget]
    while cut:
        try:
            return os.fsdecode(cut.decode("utf-8").encode("utf-8"))
        except UnicodeDecodeError:  # cut inside a character: drop its first bytes
            cut = cut[:-1]
    return "x"


def create(dest: Path) -> tuple[int, str]:
    """Create and lock a new temporary file for ``dest``; return its descriptor and path."""
    prefix = f".{stem_for(dest.name)}.{os.getpid()}."
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=SUFFIX, dir=dest.parent)
    if fcntl is not None:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    return fd, tmp


def create_folder(dest: Path) -> tuple[int, Path]:
    """Create and lock a new temporary folder for ``dest``; return its locked descriptor and path.

    The caller closes the descriptor (which frees the lock) when it is done.
    """
    prefix = f".{stem_for(dest.name)}.{os.getpid()}."
    path = Path(tempfile.mkdtemp(prefix=prefix, suffix=SUFFIX, dir=dest.parent))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    except OSError:
        with contextlib.suppress(OSError):
            os.rmdir(path)
        raise
    if fcntl is not None:
        with contextlib.suppress(OSError):
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    return fd, path


def remove_stale(dest: Path) -> list[str]:
    """Remove the temporary files and folders that dead writers left for ``dest``; return their names."""
    if fcntl is None:
        return []
    pattern = re.compile(
        rf"^\.{re.escape(stem_for(dest.name))}\.(\d+)\.[A-Za-z0-9_]{{8}}{re.escape(SUFFIX)}$"
    )
    removed: list[str] = []
    try:
        names = os.listdir(dest.parent)
    except OSError:
        return removed
    for name in names:
        match = pattern.match(name)
        if match is None or int(match.group(1)) == os.getpid():
            continue
        path = dest.parent / name
        kind = _stale_kind(path, int(match.group(1)))
        if kind is not None:
            with contextlib.suppress(OSError):
                if kind == "folder":
                    shutil.rmtree(path)  # never follows a link inside
                else:
                    os.unlink(path)
                removed.append(name)
    return removed


def _stale_kind(path: Path, pid: int) -> str | None:
    """``"file"`` or ``"folder"`` if ``path`` is a stale temporary (see the module), else None."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK)
    except OSError:
        return None
    try:
        mode = os.fstat(fd).st_mode
        if not (stat.S_ISREG(mode) or stat.S_ISDIR(mode)):
            return None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return None  # a live writer holds it
        old = time.time() - os.fstat(fd).st_mtime > STALE_AFTER
        if not (old or not _alive(pid)):
            return None
        return "folder" if stat.S_ISDIR(mode) else "file"
    finally:
        os.close(fd)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def handle_of(fd: int, mode: str) -> IO[bytes]:
    """A file object on ``fd`` (binary ``"wb"`` or text ``"w"``, UTF-8)."""
    if "b" in mode:
        return os.fdopen(fd, mode)
    return os.fdopen(fd, mode, encoding="utf-8")  # type: ignore[return-value]
