"""Workspace sweeps on a Dask cluster: the same Zarr store as a local run, file for file."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch import pose_grid, sweep
from upspu_pin.batch.cluster import map_ordered, sweep_to_zarr
from upspu_pin.batch.pipeline import Pipeline
from upspu_pin.batch.poses import default_chunk
from upspu_pin.cli import main

#: Every test here starts a Dask cluster (worker threads or processes).
pytestmark = pytest.mark.slow

distributed = pytest.importorskip("distributed")
zarr = pytest.importorskip("zarr")

#: 805 poses in chunks of 100: 9 chunks, the last of 5 poses.
AXES = {"z": "0.1:2.3:23", "theta2": "-1.2:1.2:7", "theta3": "-1.0:1.0:5"}  # some outside limits
CHUNK = 100


def _two_workers(*, processes: bool) -> Iterator[Any]:
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=processes,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        yield client


@pytest.fixture(scope="module")
def process_client() -> Iterator[Any]:
    """Two worker processes: every task's inputs are pickled to them."""
    yield from _two_workers(processes=True)


@pytest.fixture(scope="module")
def thread_client() -> Iterator[Any]:
    """Two workers in this process (a monkeypatch reaches them)."""
    yield from _two_workers(processes=False)


def files(store: Path) -> dict[str, bytes]:
    """Every file of a store by relative path, with its bytes."""
    return {str(p.relative_to(store)): p.read_bytes() for p in sorted(store.rglob("*")) if p.is_file()}


def assert_same_store(remote: Path, local: Path) -> None:
    """The two stores hold the same files, byte for byte (metadata, attributes, every chunk)."""
    a, b = files(remote), files(local)
    assert a.keys() == b.keys()
    assert [key for key in a if a[key] != b[key]] == []


def assert_store_is_the_sweep(store: Path, ref: up.SweepResult) -> None:
    """The store against the in-memory sweep (computed without the stream or any writer)."""
    opened = zarr.open_group(str(store), mode="r")
    arrays = ref.as_arrays()
    grid = ref.grid  # a grid store: one dimension per axis, q in its coordinates
    if grid is not None:
        del arrays["q"]
    labels = {"leg", "passive_joint", "twist_axis", *(grid.axes if grid is not None else ())}
    labels |= {"passive_joint_column", "twist_axis_column"} if ref.full is not None else set()
    assert sorted(opened.array_keys()) == sorted([*arrays, *labels])
    for key, value in arrays.items():
        array = opened[key]
        pose_chunks = (2, 7, 5) if grid is not None else (CHUNK,)  # blocks of whole rows, <= CHUNK poses
        assert array.chunks == (*pose_chunks, *value.shape[1:]) and array.dtype == value.dtype, key
        np.testing.assert_array_equal(np.asarray(array[:]).reshape(value.shape), value, err_msg=key)
    assert dict(opened.attrs) == {
        "passive_joints": list(ref.passive_joints), "units": list(ref.units),
        "kcm_axes": list(ref.kcm_axes), "k": ref.k.tolist(), "c": ref.c.tolist(),
        "frame": ref.frame, "models": list(ref.models),
    }


def test_grid_sweep_on_worker_processes_equals_the_local_store(
    process_client: Any, tmp_path: Path
) -> None:
    robot = up.load("3ups_pu", rb=0.17)  # generator parameters travel with the robot
    grid = pose_grid(robot, AXES, stored=False)
    options: dict[str, Any] = {"kernel": "numpy", "chunk_size": CHUNK, "k": [900.0, 1000.0, 1100.0],
                               "full": True}
    sweep_to_zarr(robot, grid, tmp_path / "local.zarr", workers=2, **options)
    done: list[tuple[int, int]] = []
    summary = sweep_to_zarr(robot, grid, tmp_path / "remote.zarr", client=process_client,
                            chunks_per_task=2, progress=lambda d, t: done.append((d, t)), **options)
    assert_same_store(tmp_path / "remote.zarr", tmp_path / "local.zarr")
    ref = sweep(robot, grid, workers=1, **options)
    assert_store_is_the_sweep(tmp_path / "remote.zarr", ref)
    assert 0 < int(ref.valid.sum()) < len(ref)  # masks and NaN are compared too
    assert (summary.poses, summary.valid) == (805, int(ref.valid.sum()))
    # per task (two blocks of 2 x 7 x 5 = 70 poses, the last block 35), in order
    assert done == [(140, 805), (280, 805), (420, 805), (560, 805), (700, 805), (805, 805)]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["local.zarr", "remote.zarr"]


def test_array_sweep_on_the_cluster_equals_the_local_store(
    process_client: Any, thread_client: Any, tmp_path: Path
) -> None:
    robot = up.load("4ups_ps")
    rng = np.random.default_rng(3)
    q = np.array(up.VARIANTS["4ups_ps"].home) + rng.uniform(-1, 1, (730, 4)) * [0.9, 1.2, 1.2, 1.2]
    options: dict[str, Any] = {"kernel": "numpy", "chunk_size": CHUNK}
    sweep_to_zarr(robot, q, tmp_path / "local.zarr", **options)
    for name, client, per_task in (("p.zarr", process_client, 3), ("t.zarr", thread_client, 1)):
        sweep_to_zarr(robot, q, tmp_path / name, client=client, chunks_per_task=per_task, **options)
        assert_same_store(tmp_path / name, tmp_path / "local.zarr")
    ref = sweep(robot, q, workers=1, **options)
    assert 0 < int(ref.valid.sum()) < len(ref)
    assert_store_is_the_sweep(tmp_path / "p.zarr", ref)
    sweep_to_zarr(robot, q[:0], tmp_path / "empty.zarr", **options)  # no pose: no task
    sweep_to_zarr(robot, q[:0], tmp_path / "e.zarr", client=thread_client, **options)
    assert_same_store(tmp_path / "e.zarr", tmp_path / "empty.zarr")


def test_cli_scheduler_writes_the_local_store(process_client: Any, tmp_path: Path) -> None:
    # 20 x 21 x 50 = 21000 poses: chunks of 8192 (numpy), the last of 4616.
    grid = ["--grid", "z=0.1:2.0:20", "theta2=-1.2:1.2:21", "theta3=-1.1:1.1:50"]
    common = ["sweep", "3ups_pu", *grid, "--kernel", "numpy", "--no-progress"]
    assert main([*common, "--out", str(tmp_path / "local.zarr")]) == 0
    assert main([*common, "--out", str(tmp_path / "remote.zarr"),
                 "--scheduler", process_client.scheduler.address]) == 0
    assert_same_store(tmp_path / "remote.zarr", tmp_path / "local.zarr")
    # blocks of whole rows of at most 8192 poses: 7 values of z, 7 x 21 x 50 = 7350 poses
    assert zarr.open_group(str(tmp_path / "remote.zarr"), mode="r")["leg_lengths"].chunks == (7, 21, 50, 3)
    assert default_chunk("numpy") == 8192


@pytest.mark.parametrize("bad_chunk", ["first", "last"])
def test_a_failed_task_leaves_nothing_at_the_destination(
    thread_client: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, bad_chunk: str
) -> None:
    robot = up.load("3ups_pu")
    grid = pose_grid(robot, AXES, stored=False)
    fill = Pipeline.fill
    lock = threading.Lock()

    def failing(self: Pipeline, q: np.ndarray, *args: Any, **kwargs: Any) -> None:
        with lock:  # the last block of the store is 1 x 7 x 5 = 35 poses
            bad = q.shape[0] == 35 if bad_chunk == "last" else q[0].tolist() == grid.rows(0, 1)[0].tolist()
        if bad:
            raise RuntimeError("boom")
        fill(self, q, *args, **kwargs)

    monkeypatch.setattr(Pipeline, "fill", failing)  # the workers run in this process
    with pytest.raises(RuntimeError, match="boom"):
        sweep_to_zarr(robot, grid, tmp_path / "new.zarr", client=thread_client, kernel="numpy",
                      chunk_size=CHUNK, chunks_per_task=1)
    assert list(tmp_path.iterdir()) == []  # no store, no hidden folder left by any task
    old = tmp_path / "old.zarr"
    sweep_to_zarr(robot, np.array([[0.7, 0.0, 0.0]]), old, kernel="numpy")
    before = files(old)
    with pytest.raises(RuntimeError, match="boom"):
        sweep_to_zarr(robot, grid, old, client=thread_client, kernel="numpy", chunk_size=CHUNK,
                      chunks_per_task=2)
    assert [p.name for p in tmp_path.iterdir()] == ["old.zarr"] and files(old) == before


def test_scheduler_needs_a_zarr_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out.csv"
    code = main(["sweep", "3ups_pu", "--grid", "z=0.5:0.7:3", "--out", str(out), "--scheduler", "local"])
    err = capsys.readouterr().err
    assert code == 2 and not out.exists()
    assert err.count("\n") == 1 and err.startswith("upspu-pin sweep: error: ")
    assert "--scheduler" in err and ".zarr" in err


def test_bad_clients_are_refused_before_any_work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    robot = up.load("3ups_pu")
    q = np.array([[0.7, 0.0, 0.0]])
    with pytest.raises(up.ParameterError, match="client"):
        sweep_to_zarr(robot, q, tmp_path / "a.zarr", client=object())

    class Client:
        def map(self, *args: Any, **kwargs: Any) -> Any: ...
        def gather(self, *args: Any) -> Any: ...

    with pytest.raises(up.ParameterError, match="chunks_per_task"):
        sweep_to_zarr(robot, q, tmp_path / "a.zarr", client=Client(), chunks_per_task=0)
    monkeypatch.setitem(__import__("sys").modules, "distributed", None)  # not installed
    with pytest.raises(up.MissingDependencyError, match="dask"):
        sweep_to_zarr(robot, q, tmp_path / "a.zarr", client=object())
    assert list(tmp_path.iterdir()) == []


def test_map_ordered_keeps_order_failures_and_progress(thread_client: Any) -> None:
    def work(item: int, *, scale: int) -> int:
        if item == 3:
            raise ValueError("three")
        return item * scale

    seen: list[tuple[int, int]] = []
    outcomes = list(map_ordered(thread_client, work, [5, 1, 3, 4], weights=[2, 2, 2, 1],
                                progress=lambda d, t: seen.append((d, t)), scale=10))
    assert [o.value for o in outcomes] == [50, 10, None, 40]
    assert isinstance(outcomes[2].error, ValueError) and outcomes[3].error is None
    assert seen == [(2, 7), (4, 7), (6, 7), (7, 7)]
