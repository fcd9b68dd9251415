"""Issue 23 (zarr): what a Zarr sweep replaces, litter after SIGKILL, folder outputs, schedulers."""

from __future__ import annotations

import errno
import os
import subprocess
import sys
import textwrap
import threading
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch.cluster import connect, sweep_to_zarr
from upspu_pin.batch.writers import zarr_store_problem
from upspu_pin.cli import main
from upspu_pin.errors import format_seconds
from upspu_pin.io import tempname
from upspu_pin.io.atomic import atomic_write_text
from upspu_pin.io.target import make_folder

zarr = pytest.importorskip("zarr")

GRID = ["--grid", "z=0.5:0.9:5"]
SWEEP = ["sweep", "3ups_pu", *GRID, "--kernel", "numpy", "--workers", "1"]


def _files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def _sweep(out: Path, *extra: str) -> int:
    return main([*SWEEP, "--out", str(out), *extra])


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


# ------------------------------------------------------------ item 1: only a store is replaced


def test_a_folder_that_is_not_a_store_is_refused_untouched(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = tmp_path / "d.zarr"
    folder.mkdir()
    (folder / "thesis.tex").write_text("x")
    assert _sweep(folder) == 1
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "thesis.tex" in err and "Zarr store written by upspu-pin" in err
    assert _files(folder) == {"thesis.tex": b"x"} and _hidden(tmp_path) == []


@pytest.mark.slow
def test_a_store_with_a_foreign_file_inside_is_refused_untouched(
    tmp_path: Path, robot: up.Robot, capsys: pytest.CaptureFixture[str]
) -> None:
    store = tmp_path / "d.zarr"
    assert _sweep(store) == 0
    for foreign in ("notes.txt", "leg_lengths/notes.txt", "leg_lengths/c/notes.txt"):
        (store / foreign).write_text("mine")
        before = _files(store)
        assert _sweep(store) == 1
        assert foreign in capsys.readouterr().err
        assert _files(store) == before
        with pytest.raises(up.OutputError, match=foreign.replace("/", ".")):
            sweep_to_zarr(robot, np.array([[0.7, 0.0, 0.0]]), store, kernel="numpy")
        (store / foreign).unlink()
    assert _hidden(tmp_path) == []


def test_a_store_of_another_writer_is_refused(tmp_path: Path) -> None:
    store = tmp_path / "other.zarr"
    zarr.open_group(str(store), mode="w").create_array("x", shape=(3,), dtype="f8")
    problem = zarr_store_problem(store)
    assert problem is not None and "not that of a sweep's Zarr store" in problem


@pytest.mark.slow
def test_a_store_we_wrote_and_an_empty_folder_are_replaced(tmp_path: Path) -> None:
    store = tmp_path / "d.zarr"
    assert _sweep(store) == 0
    assert zarr_store_problem(store) is None
    assert main([*SWEEP[:2], "--grid", "z=0.5:0.9:3", "--kernel", "numpy", "--out", str(store)]) == 0
    assert zarr.open_group(str(store), mode="r")["leg_lengths"].shape == (3, 1, 1, 3)
    empty = tmp_path / "e.zarr"
    empty.mkdir()
    assert _sweep(empty) == 0 and zarr.open_group(str(empty), mode="r")["leg_lengths"].shape == (5, 1, 1, 3)
    assert _hidden(tmp_path) == []


@pytest.mark.slow
def test_a_link_to_a_store_stays_a_link_and_its_target_is_written(tmp_path: Path) -> None:
    real = tmp_path / "data" / "real.zarr"
    real.parent.mkdir()
    assert _sweep(real) == 0
    link = tmp_path / "link.zarr"
    link.symlink_to(real)
    assert main([*SWEEP[:2], "--grid", "z=0.5:0.9:4", "--kernel", "numpy", "--out", str(link)]) == 0
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert zarr.open_group(str(real), mode="r")["leg_lengths"].shape == (4, 1, 1, 3)
    assert _hidden(tmp_path) == [] and _hidden(real.parent) == []


@pytest.mark.parametrize("kind", ["file", "devnull-link", "dangling-link", "fifo"])
def test_anything_else_is_refused_without_being_touched(
    tmp_path: Path, kind: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "x.zarr"
    if kind == "file":
        out.write_text("keep")
    elif kind == "devnull-link":
        out.symlink_to(os.devnull)
    elif kind == "dangling-link":
        out.symlink_to(tmp_path / "nowhere.zarr")
    else:
        os.mkfifo(out)
    codes: list[int] = []
    worker = threading.Thread(target=lambda: codes.append(_sweep(out)), daemon=True)
    worker.start()
    worker.join(60)
    assert not worker.is_alive(), "the sweep blocked on the output"
    assert codes == [1]
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1
    expected = {"file": "it is a regular file, not a folder", "devnull-link": "it is a character device",
                "dangling-link": "which does not exist", "fifo": "it is a FIFO (named pipe), not a folder"}
    assert expected[kind] in err
    if kind == "file":
        assert out.read_text() == "keep"
    elif kind == "fifo":
        assert out.is_fifo()
    else:
        assert out.is_symlink()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.zarr"]


@pytest.mark.slow
def test_the_cluster_route_refuses_the_same(tmp_path: Path, robot: up.Robot) -> None:
    distributed = pytest.importorskip("distributed")
    folder = tmp_path / "d.zarr"
    folder.mkdir()
    (folder / "thesis.tex").write_text("x")
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1,
                            dashboard_address=":0") as client:
        with pytest.raises(up.OutputError, match=r"thesis\.tex"):
            sweep_to_zarr(robot, np.array([[0.7, 0.0, 0.0]]), folder, client=client, kernel="numpy")
        assert _files(folder) == {"thesis.tex": b"x"}
        link = tmp_path / "link.zarr"
        real = tmp_path / "real.zarr"
        sweep_to_zarr(robot, np.array([[0.7, 0.0, 0.0]]), real, kernel="numpy")
        link.symlink_to(real)
        sweep_to_zarr(robot, np.array([[0.7, 0.0, 0.0], [0.8, 0, 0]]), link, client=client,
                      kernel="numpy")
    assert link.is_symlink() and zarr.open_group(str(real), mode="r")["q"].shape == (2, 3)
    assert _hidden(tmp_path) == []


# ------------------------------------------------------------ item 3: litter after SIGKILL

_KILLED = textwrap.dedent(
    """
    import sys, time
    import numpy as np
    import upspu_pin as up
    from upspu_pin.batch.stream import sweep_chunks
    from upspu_pin.batch.writers import write_stream

    def stall(done, total):
        print("writing", flush=True)
        time.sleep(120)

    robot = up.load("3ups_pu")
    q = np.tile([0.7, 0.0, 0.0], (4, 1))
    write_stream(sweep_chunks(robot, q, kernel="numpy", chunk_size=2, workers=1, progress=stall),
                 sys.argv[1])
    """
)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["r.npz", "r.zarr"])
def test_a_sigkilled_sweep_leaves_a_staging_folder_that_the_next_run_removes(
    tmp_path: Path, name: str
) -> None:
    out = tmp_path / name
    env = dict(os.environ, PYTHONPATH=str(Path(up.__file__).parents[1]))
    proc = subprocess.Popen([sys.executable, "-c", _KILLED, str(out)], stdout=subprocess.PIPE,
                            text=True, env=env)
    assert proc.stdout is not None and proc.stdout.readline().strip() == "writing"
    live = _hidden(tmp_path)
    assert len(live) == 1 and live[0].startswith(f".{name}.{proc.pid}.")
    # an NPZ is written in place in the atomic write's temporary file; a Zarr store in a folder
    assert live[0].endswith(tempname.SUFFIX) and (tmp_path / live[0]).is_dir() == name.endswith(".zarr")
    assert _sweep(tmp_path / name) == 0  # the writer lives: its folder is left alone
    assert _hidden(tmp_path) == live
    proc.kill()
    proc.wait()
    assert _hidden(tmp_path) == live  # SIGKILL: nothing could clean up
    assert _sweep(tmp_path / name) == 0
    assert _hidden(tmp_path) == []


def test_a_stale_staging_folder_is_removed_by_the_next_write(tmp_path: Path) -> None:
    """The rule of the CSV temporaries, for folders: lock free and pid gone."""
    dead = 2**22 + 12345  # above the usual pid_max: no such process
    stale = tmp_path / f".r.zarr.{dead}.abcdefgh{tempname.SUFFIX}"
    (stale / "q").mkdir(parents=True)
    (stale / "q" / "zarr.json").write_text("{}")
    other = tmp_path / f".s.zarr.{dead}.abcdefgh{tempname.SUFFIX}"
    other.mkdir()
    assert _sweep(tmp_path / "r.zarr") == 0
    assert not stale.exists() and other.exists()
    spool = tmp_path / f".r.csv.{dead}.abcdefgh{tempname.SUFFIX}"
    spool.mkdir()
    atomic_write_text(tmp_path / "r.csv", "x")
    assert not spool.exists()


# ------------------------------------------------------------ item 4: folder outputs say what is there


def test_a_folder_output_says_what_is_there(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "file").write_text("x")
    cases = {os.devnull: f"it is not a folder: {os.devnull} is a character device",
             str(tmp_path / "dangling"): f"a symbolic link to '{tmp_path / 'nowhere'}', which does not exist",
             str(tmp_path / "file" / "sub"): f"'{tmp_path / 'file'}' is a regular file, not a folder"}
    for path, message in cases.items():
        with pytest.raises(up.OutputError) as caught:
            make_folder(path)
        assert message in str(caught.value) and "File exists" not in str(caught.value)
        for argv in (["urdf", "--all-variants", path], ["figures", "--out", path]):
            assert main(argv) == 1
            err = capsys.readouterr().err
            assert len(err.splitlines()) == 1 and message in err, argv
    assert make_folder(tmp_path / "a" / "b").is_dir()


def test_a_read_only_file_system_is_named(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "r.txt"
    path.write_text("x")

    class ReadOnly:
        f_flag = os.ST_RDONLY

    monkeypatch.setattr(os, "access", lambda *args, **kwargs: False)
    monkeypatch.setattr(os, "statvfs", lambda *args: ReadOnly())
    with pytest.raises(up.OutputError, match=r"the file system is read-only \(EROFS\)"):
        atomic_write_text(path, "y")
    monkeypatch.undo()

    def refuse(*args: Any, **kwargs: Any) -> None:
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(Path, "mkdir", refuse)
    with pytest.raises(up.OutputError, match=r"read-only \(EROFS\)"):
        make_folder(tmp_path / "new")


# ------------------------------------------------------------ item 5: the library makes the folder


def test_write_paper_figures_refuses_what_the_cli_refuses(tmp_path: Path) -> None:
    from upspu_pin.figures.paper_figures import write_paper_figures

    with pytest.raises(up.OutputError, match="is a character device"):
        write_paper_figures(os.devnull)


@pytest.mark.slow
def test_write_paper_figures_creates_its_folder(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from upspu_pin.figures.paper_figures import write_paper_figures

    paths = write_paper_figures(tmp_path / "figs2" / "sub")
    assert [p.name for p in paths] == [f"fig{i}.png" for i in range(2, 9)] and all(p.is_file() for p in paths)


# ------------------------------------------------------------ item 8: schedulers


@pytest.mark.parametrize("address", ["tls://127.0.0.1:8786", "ucx://127.0.0.1:8786", "inproc://x"])
def test_an_unsupported_scheduler_scheme_is_a_clear_error(
    address: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("distributed")
    with pytest.raises(up.ParameterError, match="scheme is not supported"), connect(address):
        pass
    assert _sweep(tmp_path / "s.zarr", "--scheduler", address) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "tcp://host:port" in err and "internal error" not in err


# ------------------------------------------------------------ item 6: the time, per kernel and writer


def test_the_estimate_is_per_kernel_and_per_writer() -> None:
    from upspu_pin.batch import budget

    count = 10**7
    numpy_s = budget.sweep_estimate(count, n=3, m=3, kernel="numpy").seconds
    numba_s = budget.sweep_estimate(count, n=3, m=3, kernel="numba").seconds
    assert numpy_s > 10 * numba_s  # measured: about 2.5 us against 0.2 us a pose (3ups_pu)
    assert 10 < numpy_s < 100  # 10^7 poses of 3ups_pu on one core: 20-30 s, not 10 s
    zarr_s = budget.sweep_estimate(count, n=3, m=3, kernel="numba", output="zarr").seconds
    csv_s = budget.sweep_estimate(count, n=3, m=3, kernel="numba", output="csv").seconds
    assert zarr_s == pytest.approx(count * (budget.seconds_per_pose("numba", n=3, m=3)
                                            + budget.SECONDS_PER_POSE_WRITTEN["zarr"]))
    assert csv_s > zarr_s > numba_s
    assert budget.sweep_estimate(count, n=6, m=6, kernel="numpy").seconds > 3 * numpy_s


def test_auto_is_estimated_with_the_kernel_auto_picks(monkeypatch: pytest.MonkeyPatch) -> None:
    from upspu_pin.batch import budget, kernels

    for picked in ("numpy", "numba"):
        monkeypatch.setattr(kernels, "auto_kernel", lambda count, *args, picked=picked: picked)
        assert budget.sweep_kernel("auto", 10**7) == picked
        assert budget.sweep_estimate(10**7, n=3, m=3).seconds == \
            budget.sweep_estimate(10**7, n=3, m=3, kernel=picked).seconds
    assert budget.sweep_kernel("numpy", 10**9) == "numpy"


def test_a_refused_cli_sweep_gives_the_time_of_its_kernel_and_writer(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from upspu_pin.batch import budget

    grid = ["--grid", "z=0.2:1.2:1000", "theta2=-0.3:0.3:100", "theta3=-0.3:0.3:1000"]
    for out in ("a.csv", "a.zarr"):
        assert main(["sweep", "3ups_pu", *grid, "--kernel", "numpy", "--out", str(tmp_path / out)]) == 2
        err = capsys.readouterr().err
        seconds = budget.check_poses(10**8, n=3, m=3, max_poses=10**8, stored=False, kernel="numpy",
                                     output=out[2:]).seconds
        assert f"and {format_seconds(seconds)};" in err, err
    assert not list(tmp_path.iterdir())


def test_numpy_for_a_large_sweep_without_numba_says_what_fast_would_gain(
    monkeypatch: pytest.MonkeyPatch, robot: up.Robot
) -> None:
    from upspu_pin.batch import kernels, stream
    from upspu_pin.batch.grid import pose_grid

    monkeypatch.setattr(kernels, "numba_available", lambda: False)
    monkeypatch.setattr(stream, "numba_available", lambda: False)
    said: list[str] = []
    big = pose_grid(robot, {"z": "0.3:1.0:1000", "theta2": "-0.2:0.2:1000", "theta3": "0"}, stored=False)
    assert stream.sweep_chunks(robot, big, notify=said.append).kernel == "numpy"
    assert len(said) == 1 and "upspu-pin[fast]" in said[0] and "1,000,000 poses" in said[0]
    assert "x faster" in said[0]
    said.clear()
    stream.sweep_chunks(robot, pose_grid(robot, {"z": "0.3:1.0:1000"}), notify=said.append)
    stream.sweep_chunks(robot, big, kernel="numpy", notify=said.append)  # chosen: nothing to say
    assert said == []


def test_the_progress_bar_shows_an_eta(monkeypatch: pytest.MonkeyPatch) -> None:
    import io

    from upspu_pin.batch import progress

    now = [100.0]
    monkeypatch.setattr(progress.time, "perf_counter", lambda: now[0])
    out = io.StringIO()
    bar = progress.ProgressBar("sweep", stream=out, force=True, interval=0.0, width=10)
    now[0] = 110.0
    bar(25, 100)  # 10 s for a quarter: 30 s left
    now[0] = 140.0
    bar(100, 100)
    bar.close()
    first, last = out.getvalue().split("\r")[1:]
    assert "ETA 30 s" in first and "ETA" not in last and last.endswith("\n")


@pytest.mark.slow
def test_without_renameat2_the_store_is_replaced_by_two_renames(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import upspu_pin.io.atomic as atomic

    store = tmp_path / "d.zarr"
    assert _sweep(store) == 0

    class NoExchange:  # a C library without renameat2 (old glibc, another system)
        def __init__(self, *args: Any, **kwargs: Any) -> None:
            pass

    monkeypatch.setattr(atomic.ctypes, "CDLL", NoExchange)
    assert main([*SWEEP[:2], "--grid", "z=0.5:0.9:2", "--kernel", "numpy", "--out", str(store)]) == 0
    assert zarr.open_group(str(store), mode="r")["leg_lengths"].shape == (2, 1, 1, 3)
    assert _hidden(tmp_path) == []


def test_the_swap_is_one_exchange_where_linux_has_it(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import ctypes

    import upspu_pin.io.atomic as atomic

    if getattr(ctypes.CDLL(None), "renameat2", None) is None:
        pytest.skip("no renameat2 in this C library")

    def no_rename(*args: Any) -> None:
        raise AssertionError("renamed in two steps")

    monkeypatch.setattr(atomic.os, "replace", no_rename)
    monkeypatch.setattr(atomic.os, "rename", no_rename)
    new, old = tmp_path / "new", tmp_path / "old"
    new.mkdir()
    (new / "n").write_text("new")
    old.mkdir()
    (old / "o").write_text("old")
    atomic._swap(new, old)
    monkeypatch.undo()
    assert (old / "n").read_text() == "new" and (new / "o").read_text() == "old"


def test_the_cli_refuses_a_foreign_folder_before_starting_a_cluster(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from upspu_pin.cli import sweep as sweep_cli

    def no_cluster(*args: Any, **kwargs: Any) -> None:
        raise AssertionError("a cluster was started")

    monkeypatch.setattr(sweep_cli, "connect", no_cluster)
    folder = tmp_path / "d.zarr"
    folder.mkdir()
    (folder / "thesis.tex").write_text("x")
    assert _sweep(folder, "--scheduler", "local") == 1
    assert "thesis.tex" in capsys.readouterr().err and _files(folder) == {"thesis.tex": b"x"}
