"""Issue 11, items 1, 5 and 8: what --out replaces, kills during a write, long names."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

import upspu_pin as up
from upspu_pin.io import tempname
from upspu_pin.io.atomic import atomic_open, atomic_write_text


def _temporaries(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".tmp"))


# ------------------------------------------------------------ item 1: what is replaced


def test_a_symlink_is_written_through_to_its_target(tmp_path: Path) -> None:
    target = tmp_path / "real" / "model.urdf"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / "link.urdf"
    link.symlink_to(target)
    atomic_write_text(link, "new")
    assert link.is_symlink() and os.readlink(link) == str(target)
    assert target.read_text() == "new"
    assert _temporaries(target.parent) == [] and _temporaries(tmp_path) == []


def test_a_chain_of_symlinks_reaches_the_final_target(tmp_path: Path) -> None:
    target = tmp_path / "final.txt"
    target.write_text("old")
    (tmp_path / "b").symlink_to("final.txt")
    (tmp_path / "a").symlink_to("b")
    atomic_write_text(tmp_path / "a", "new")
    assert target.read_text() == "new" and (tmp_path / "a").is_symlink() and (tmp_path / "b").is_symlink()


def test_a_dangling_symlink_and_a_loop_are_refused(tmp_path: Path) -> None:
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere" / "x")
    with pytest.raises(up.OutputError, match="does not exist"):
        atomic_write_text(tmp_path / "dangling", "x")
    (tmp_path / "loop1").symlink_to("loop2")
    (tmp_path / "loop2").symlink_to("loop1")
    with pytest.raises(up.OutputError, match="loop of symbolic links"):
        atomic_write_text(tmp_path / "loop1", "x")
    assert _temporaries(tmp_path) == []


def test_a_fifo_is_neither_replaced_nor_written(tmp_path: Path) -> None:
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    with pytest.raises(up.OutputError, match="FIFO") as info:
        atomic_write_text(fifo, "x")
    assert info.value.path == str(fifo)
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert _temporaries(tmp_path) == []


def test_a_character_device_is_refused() -> None:
    before = os.stat("/dev/null")
    with pytest.raises(up.OutputError, match="character device"):
        atomic_write_text("/dev/null", "x")
    after = os.stat("/dev/null")
    assert stat.S_ISCHR(after.st_mode) and after.st_ino == before.st_ino


def test_a_symlink_to_a_device_is_refused(tmp_path: Path) -> None:
    (tmp_path / "null").symlink_to("/dev/null")
    with pytest.raises(up.OutputError, match="character device"):
        atomic_write_text(tmp_path / "null", "x")
    assert (tmp_path / "null").is_symlink()


def test_cli_refuses_dev_null_with_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.cli import main

    assert main(["urdf", "--variant", "3ups_pu", "--out", "/dev/null"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "character device" in err[0] and err[0].startswith("upspu-pin urdf: error:")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_mode_setid_bits_and_owner_are_kept(tmp_path: Path) -> None:
    path = tmp_path / "f.txt"
    path.write_text("old")
    os.chmod(path, 0o640)
    before = path.stat()
    atomic_write_text(path, "new")
    after = path.stat()
    assert stat.S_IMODE(after.st_mode) == 0o640
    assert (after.st_uid, after.st_gid) == (before.st_uid, before.st_gid)
    assert after.st_ino != before.st_ino  # replaced by a rename, not rewritten in place


@pytest.mark.skipif(os.geteuid() != 0, reason="changing a file's owner needs root")
def test_as_root_the_owner_of_the_replaced_file_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "f.txt"
    path.write_text("old")
    os.chown(path, 12345, 23456)
    atomic_write_text(path, "new")
    assert (path.stat().st_uid, path.stat().st_gid) == (12345, 23456)


def test_a_new_file_follows_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o077)
    try:
        atomic_write_text(tmp_path / "private.txt", "x")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "private.txt").stat().st_mode) == 0o600


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write any file")
def test_a_read_only_file_is_not_replaced(tmp_path: Path) -> None:
    path = tmp_path / "ro.txt"
    path.write_text("old")
    os.chmod(path, 0o444)
    with pytest.raises(up.OutputError, match="not writable"):
        atomic_write_text(path, "new")
    assert path.read_text() == "old"


def test_a_hard_link_is_broken_like_sed_i_does(tmp_path: Path) -> None:
    """Documented choice: the path gets the new file, the other name keeps the old content."""
    path = tmp_path / "a.txt"
    path.write_text("old")
    other = tmp_path / "b.txt"
    os.link(path, other)
    atomic_write_text(path, "new")
    assert path.read_text() == "new" and other.read_text() == "old"
    assert path.stat().st_nlink == 1


# ------------------------------------------------------------ item 8: long names


@pytest.mark.parametrize("length", [200, 254, 255])
def test_a_name_up_to_255_bytes_can_be_written(tmp_path: Path, length: int) -> None:
    path = tmp_path / ("n" * (length - 5) + ".urdf")
    atomic_write_text(path, "x")
    assert path.read_text() == "x" and _temporaries(tmp_path) == []


def test_a_long_multibyte_name_is_cut_on_a_character_boundary(tmp_path: Path) -> None:
    name = "é" * 127  # 254 bytes
    atomic_write_text(tmp_path / name, "x")
    assert (tmp_path / name).read_text() == "x"
    stem = tempname.stem_for(name)
    assert len(os.fsencode(stem)) <= tempname.NAME_MAX - 31 and name.startswith(stem)


def test_a_name_over_255_bytes_is_an_output_error(tmp_path: Path) -> None:
    with pytest.raises(up.OutputError, match="too long"):
        atomic_write_text(tmp_path / ("n" * 256), "x")


# ------------------------------------------------------------ item 5: killed writers


_WRITER = textwrap.dedent(
    """
    import sys, time
    from upspu_pin.io.atomic import atomic_open
    with atomic_open(sys.argv[1]) as handle:
        handle.write(b"half of it")
        handle.flush()
        print("writing", flush=True)
        time.sleep(60)
    """
)


def _start_writer(path: Path) -> subprocess.Popen[str]:
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(path)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "writing"
    return proc


@pytest.mark.slow
def test_a_sigkilled_writer_leaves_a_recognisable_temporary_that_the_next_write_removes(
    tmp_path: Path,
) -> None:
    path = tmp_path / "result.urdf"
    path.write_text("old")
    proc = _start_writer(path)
    live = _temporaries(tmp_path)
    assert len(live) == 1 and live[0].startswith(f".result.urdf.{proc.pid}.")
    assert live[0].endswith(tempname.SUFFIX)
    # While the writer lives, another write to the same file leaves its temporary alone.
    atomic_write_text(path, "second")
    assert _temporaries(tmp_path) == live
    proc.kill()
    proc.wait()
    assert _temporaries(tmp_path) == live  # SIGKILL: nothing could clean up
    assert path.read_text() == "second"
    atomic_write_text(path, "third")
    assert _temporaries(tmp_path) == [] and path.read_text() == "third"


def test_a_locked_temporary_is_never_removed_even_if_its_pid_is_gone(tmp_path: Path) -> None:
    """The lock, not the pid, proves a writer alive (pids are reused, and differ across containers)."""
    import fcntl

    dead = 2**22 + 12345  # above the usual pid_max: no such process
    busy = tmp_path / f".r.txt.{dead}.abcdefgh{tempname.SUFFIX}"
    busy.write_text("being written elsewhere")
    with open(busy, "rb") as holder:
        fcntl.flock(holder.fileno(), fcntl.LOCK_EX)
        atomic_write_text(tmp_path / "r.txt", "x")
        assert busy.exists()
    atomic_write_text(tmp_path / "r.txt", "y")
    assert not busy.exists()


def test_other_destinations_temporaries_are_not_touched(tmp_path: Path) -> None:
    other = tmp_path / ".other.urdf.999999.abcdefgh.upspu.tmp"
    other.write_text("someone else's")
    mine = tmp_path / ".result.urdf.1.abcdefgh.tmp"  # not our pattern
    mine.write_text("not ours")
    atomic_write_text(tmp_path / "result.urdf", "x")
    assert other.exists() and mine.exists()


@pytest.mark.slow
def test_sigterm_during_a_cli_write_removes_the_temporary(tmp_path: Path) -> None:
    """The CLI turns SIGTERM into a clean stop: the old file whole, no temporary, exit 143."""
    path = tmp_path / "out.urdf"
    path.write_text("old")
    script = textwrap.dedent(
        """
        import sys, time
        import upspu_pin.io.atomic as atomic
        real = atomic.os.fsync
        def slow(fd):
            print("syncing", flush=True)
            time.sleep(30)
            real(fd)
        atomic.os.fsync = slow
        from upspu_pin.cli import main
        sys.exit(main(["urdf", "--variant", "3ups_pu", "--out", sys.argv[1]]))
        """
    )
    proc = subprocess.Popen([sys.executable, "-c", script, str(path)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "syncing"
    assert len(_temporaries(tmp_path)) == 1
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 128 + signal.SIGTERM
    assert err.strip() == "upspu-pin urdf: terminated by SIGTERM"
    assert path.read_text() == "old" and _temporaries(tmp_path) == []


def test_stale_after_an_hour_even_if_the_pid_lives(tmp_path: Path) -> None:
    """A free lock on an old temporary: stale even if its pid was reused by a live process."""
    path = tmp_path / "r.txt"
    old = tmp_path / f".r.txt.{os.getppid()}.abcdefgh{tempname.SUFFIX}"
    old.write_text("left over")
    an_hour_ago = time.time() - tempname.STALE_AFTER - 10
    os.utime(old, (an_hour_ago, an_hour_ago))
    young = tmp_path / f".r.txt.{os.getppid()}.ijklmnop{tempname.SUFFIX}"
    young.write_text("maybe being written")
    with atomic_open(path) as handle:
        handle.write(b"x")
    assert not old.exists() and young.exists()
