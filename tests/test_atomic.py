"""Atomic writes: an interrupted write leaves the old file whole and no temporary file behind."""

from __future__ import annotations

import errno
import io
import os
import stat
from pathlib import Path
from typing import IO

import numpy as np
import pytest

import upspu_pin as up
import upspu_pin.io.atomic as atomic
from upspu_pin.io.atomic import atomic_open, atomic_write_bytes, atomic_write_text, atomic_write_with

OLD = "the old content, whole\n" * 100


@pytest.fixture()
def old_file(tmp_path: Path) -> Path:
    path = tmp_path / "result.urdf"
    path.write_text(OLD)  # the fixture's starting state
    os.chmod(path, 0o600)
    return path


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


def test_a_new_file_is_written_whole(tmp_path: Path) -> None:
    path = tmp_path / "new.txt"
    atomic_write_text(path, "héllo\n")
    assert path.read_text(encoding="utf-8") == "héllo\n"
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert _leftovers(tmp_path) == []


def test_replacing_keeps_the_permissions(old_file: Path) -> None:
    atomic_write_bytes(old_file, b"new")
    assert old_file.read_bytes() == b"new"
    assert stat.S_IMODE(old_file.stat().st_mode) == 0o600


@pytest.mark.parametrize("interruption", [RuntimeError("writer failed"), KeyboardInterrupt()])
def test_an_interrupted_writer_leaves_the_old_file_whole(
    old_file: Path, interruption: BaseException
) -> None:
    def writer(handle: IO[bytes]) -> None:
        handle.write(b"half of the new conte")
        raise interruption

    with pytest.raises(type(interruption)):
        atomic_write_with(old_file, writer)
    assert old_file.read_text() == OLD
    assert _leftovers(old_file.parent) == []


def test_a_full_disk_is_an_output_error_and_the_old_file_stays(
    old_file: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_space(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(atomic.os, "fsync", no_space)
    with pytest.raises(up.OutputError, match="No space left") as info:
        atomic_write_text(old_file, "new")
    assert isinstance(info.value.__cause__, OSError)
    assert old_file.read_text() == OLD
    assert _leftovers(old_file.parent) == []


def test_a_failed_rename_is_an_output_error_and_the_old_file_stays(
    old_file: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(src: str, dst: object) -> None:
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(atomic.os, "replace", refuse)
    with pytest.raises(up.OutputError, match="Permission denied"):
        atomic_write_text(old_file, "new")
    assert old_file.read_text() == OLD
    assert _leftovers(old_file.parent) == []


def test_generate_urdf_interrupted_keeps_the_old_urdf(
    old_file: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The package's own writer, interrupted while writing: the old URDF is still whole."""
    real_fdopen = os.fdopen

    class Exploding(io.BufferedWriter):
        def write(self, data: object) -> int:
            super().write(bytes(data)[:100])  # type: ignore[call-overload]
            raise OSError(errno.EIO, "Input/output error")

    def fdopen(fd: int, mode: str = "r", *args: object, **kwargs: object) -> object:
        return Exploding(real_fdopen(fd, mode.replace("b", "") + "b", buffering=0))

    monkeypatch.setattr(atomic.os, "fdopen", fdopen)
    with pytest.raises(up.OutputError, match="Input/output error"):
        up.generate_urdf(up.VARIANTS["3ups_pu"].params, out=old_file)
    assert old_file.read_text() == OLD
    assert _leftovers(old_file.parent) == []


def test_numpy_writers_go_through_a_file_object(tmp_path: Path) -> None:
    path = tmp_path / "data.npz"
    atomic_write_with(path, lambda handle: np.savez(handle, a=np.arange(3)))
    with np.load(path) as data:
        assert data["a"].tolist() == [0, 1, 2]


def test_bad_destinations_are_output_errors(tmp_path: Path) -> None:
    with pytest.raises(up.OutputError, match="does not exist") as missing:
        atomic_write_text(tmp_path / "no" / "such" / "file.txt", "x")
    assert missing.value.path.endswith("file.txt")
    with pytest.raises(up.OutputError, match="folder"):
        atomic_write_text(tmp_path, "x")
    with pytest.raises(up.OutputError), atomic_open(tmp_path / "no" / "f.txt"):
        pass
    assert _leftovers(tmp_path) == []
