"""Sweeps at scale: streamed NPZ, CSV and Zarr output, streaming reductions, the size guard."""

from __future__ import annotations

import tracemalloc
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch import PoseGrid, budget, pose_grid, sweep
from upspu_pin.batch.export import write_csv, write_npz
from upspu_pin.batch.pipeline import Pipeline
from upspu_pin.batch.reduce import sweep_reduce
from upspu_pin.batch.stream import sweep_chunks
from upspu_pin.batch.writers import write_stream


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("4ups_ps", u_limit=35.0)


def grid_of(robot: up.Robot, z: int = 9) -> PoseGrid:
    # z runs past the upper limit (masked poses), rz over a range with ties in every column.
    return pose_grid(robot, {"z": f"0.3:1.7:{z}", "rx": "-0.2:0.2:5", "ry": "-0.3:0.3:7",
                             "rz": "-0.4:0.4:3"})


def test_grid_rows_are_the_grid_without_materialising_it(robot: up.Robot) -> None:
    grid = grid_of(robot)
    # The reference, written out by hand: last axis fastest.
    ref = np.array([(z, a, b, c) for z in grid.values[0] for a in grid.values[1]
                    for b in grid.values[2] for c in grid.values[3]])
    np.testing.assert_array_equal(grid.rows(0, grid.size), ref)
    np.testing.assert_array_equal(grid.rows(37, 212), ref[37:212])
    assert grid.rows(grid.size - 2, grid.size + 5).shape == (2, 4)


def test_grid_rows_take_memory_for_the_rows_only() -> None:
    # An early axis steps once every 10^6 rows: a chunk of 100 rows must not build 10^6 values.
    grid = PoseGrid(axes=("a", "b"), values=(np.arange(10.0), np.arange(1e6)), units=("m", "m"))
    tracemalloc.start()
    try:
        rows = grid.rows(3_999_950, 4_000_050)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert rows[:, 0].tolist() == [3.0] * 50 + [4.0] * 50
    assert peak < 100_000, peak


def test_grid_rows_of_random_grids_and_spans_are_the_hand_written_grid() -> None:
    rng = np.random.default_rng(5)
    for _ in range(200):
        axes = int(rng.integers(1, 5))
        values = tuple(rng.normal(size=int(rng.integers(1, 7))) for _ in range(axes))
        grid = PoseGrid(axes=tuple("abcd"[:axes]), values=values, units=("m",) * axes)
        ref = np.array([[values[j][i] for j, i in enumerate(index)]
                        for index in np.ndindex(*grid.shape)])  # last axis fastest
        start = int(rng.integers(0, grid.size + 1))
        stop = int(rng.integers(start, grid.size + 3))
        np.testing.assert_array_equal(grid.rows(start, stop), ref[start:stop].reshape(-1, axes))


@pytest.mark.parametrize("workers", [1, 2])
def test_streamed_npz_reads_back_as_the_in_memory_sweep(
    robot: up.Robot, tmp_path: Path, workers: int
) -> None:
    grid = grid_of(robot)
    ref = sweep(robot, grid.q, kernel="numpy", full=True, workers=1)
    assert ref.valid.any() and not ref.valid.all()
    write_npz(ref, tmp_path / "ref.npz")
    stream = sweep_chunks(robot, grid, kernel="numpy", full=True, chunk_size=100, workers=workers)
    summary = write_stream(stream, tmp_path / "out.npz")
    assert (summary.poses, summary.valid) == (len(ref), int(ref.valid.sum()))
    ours, theirs = np.load(tmp_path / "out.npz"), np.load(tmp_path / "ref.npz")
    assert list(ours.keys()) == list(theirs.keys())
    for key in theirs:
        assert ours[key].dtype == theirs[key].dtype, key
        np.testing.assert_array_equal(ours[key], theirs[key], err_msg=key)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npz", "ref.npz"]  # no spool left


def test_streamed_csv_is_the_in_memory_csv(robot: up.Robot, tmp_path: Path) -> None:
    grid = grid_of(robot)
    write_csv(sweep(robot, grid.q, kernel="numpy", workers=1), tmp_path / "ref.csv")
    write_stream(sweep_chunks(robot, grid, kernel="numpy", chunk_size=77, workers=2),
                 tmp_path / "out.csv")
    assert (tmp_path / "out.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()


def test_a_failed_stream_leaves_the_old_file_and_no_spool(
    robot: up.Robot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out.npz"
    out.write_bytes(b"old")
    fill = Pipeline.fill
    calls: list[int] = []

    def failing(self: Pipeline, *args: object, **kwargs: object) -> None:
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("boom")
        fill(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Pipeline, "fill", failing)
    for name in ("out.npz", "out.csv"):
        with pytest.raises(RuntimeError, match="boom"):
            write_stream(sweep_chunks(robot, grid_of(robot), kernel="numpy", chunk_size=50,
                                      workers=1), tmp_path / name)
        calls.clear()
    assert [p.name for p in tmp_path.iterdir()] == ["out.npz"] and out.read_bytes() == b"old"


def test_the_npz_stream_allocates_its_file_first_and_a_full_disk_fails_before_any_chunk(
    robot: up.Robot, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``npz_layout.reserve``: the members' blocks are allocated before the first chunk is computed.

    A full disk (ENOSPC) is then an ``OutputError`` before any chunk is computed, and the
    old file stays; a file system without ``fallocate`` (EOPNOTSUPP) is written as before.
    """
    import errno
    import os

    from upspu_pin.batch import npz_layout

    grid = grid_of(robot)
    ref = sweep(robot, grid.q, kernel="numpy", workers=1)
    write_npz(ref, tmp_path / "ref.npz")
    # The space is allocated: a reserved file's blocks cover its members.
    plan = npz_layout.NpzLayout.plan(ref.as_arrays(), len(ref))
    with open(tmp_path / "reserved.bin", "wb") as handle:
        npz_layout.reserve(handle.fileno(), plan)
        assert os.fstat(handle.fileno()).st_size >= plan.end
        assert os.fstat(handle.fileno()).st_blocks * 512 >= plan.end
    (tmp_path / "reserved.bin").unlink()

    fill = Pipeline.fill
    calls: list[int] = []

    def counted(self: Pipeline, *args: object, **kwargs: object) -> None:
        calls.append(1)
        fill(self, *args, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(Pipeline, "fill", counted)
    asked: list[int] = []

    def full(fd: int, offset: int, length: int) -> None:
        asked.append(length)
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "posix_fallocate", full)
    out = tmp_path / "out.npz"
    out.write_bytes(b"old")
    with pytest.raises(up.OutputError, match="No space left on device"):
        write_stream(sweep_chunks(robot, grid, kernel="numpy", chunk_size=100, workers=2), out)
    assert asked == [plan.end] and calls == []  # refused before the first chunk
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.npz", "ref.npz"] and out.read_bytes() == b"old"

    def unsupported(fd: int, offset: int, length: int) -> None:
        raise OSError(errno.EOPNOTSUPP, os.strerror(errno.EOPNOTSUPP))

    monkeypatch.setattr(os, "posix_fallocate", unsupported)
    write_stream(sweep_chunks(robot, grid, kernel="numpy", chunk_size=100, workers=2), out)
    ours, theirs = np.load(out), np.load(tmp_path / "ref.npz")
    for key in theirs:
        np.testing.assert_array_equal(ours[key], theirs[key], err_msg=key)


@pytest.mark.slow
def test_zarr_store_is_chunked_and_equal_to_the_in_memory_sweep(
    robot: up.Robot, tmp_path: Path
) -> None:
    zarr = pytest.importorskip("zarr")
    grid = grid_of(robot)
    ref = sweep(robot, grid.q, kernel="numpy", full=True, workers=1)
    store = tmp_path / "out.zarr"
    write_stream(sweep_chunks(robot, grid.q[:3], kernel="numpy", workers=1), store)  # an old store
    write_stream(sweep_chunks(robot, grid, kernel="numpy", full=True, chunk_size=128, workers=2),
                 store)
    opened = zarr.open(str(store), mode="r")
    # One dimension per grid axis, chunked in blocks of whole rows of at most 128 poses
    # (9 x 5 x 7 x 3: one value of z, 105 poses, a block); q is the axes' coordinates.
    for key, value in ref.as_arrays().items():
        if key == "q":
            assert key not in opened
            continue
        array = opened[key]
        assert array.chunks == (1, 5, 7, 3, *value.shape[1:]), key
        assert array.shape == (*grid.shape, *value.shape[1:]), key
        np.testing.assert_array_equal(array[:].reshape(value.shape), value, err_msg=key)
    for joint, values in zip(grid.axes, grid.values):
        np.testing.assert_array_equal(opened[joint][:], values)
    assert opened.attrs["passive_joints"] == list(robot.passive_joints)
    assert opened.attrs["k"] == ref.k.tolist()
    assert [p.name for p in tmp_path.iterdir()] == ["out.zarr"]  # the old store replaced, no litter


@pytest.mark.slow
def test_streamed_memory_does_not_grow_with_the_poses(tmp_path: Path) -> None:
    robot = up.load("3ups_pu")
    excess = []
    for z in (100, 400):
        grid = pose_grid(robot, {"z": f"0.3:1.0:{z}", "theta2": "-0.3:0.3:25",
                                 "theta3": "-0.3:0.3:25"})
        stream = sweep_chunks(robot, grid, kernel="numpy", chunk_size=4096, workers=2)
        tracemalloc.start()
        write_stream(stream, tmp_path / "big.npz")
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        excess.append(peak)
    # 62 500 and 250 000 poses: held in memory, 250 000 take about 60 MB.
    assert excess[1] < 1.3 * excess[0] + 2e6, excess
    assert excess[1] < 40e6, excess


def test_reductions_equal_those_of_the_in_memory_sweep(robot: up.Robot) -> None:
    grid = grid_of(robot, z=15)
    ref = sweep(robot, grid.q, kernel="numpy", workers=1)
    quantities = ["kcm_C_trace", "tsm_C_diag_passive_rz", "sigma_min", "condition",
                  "passive_pz", "leg_length_2"]
    bins: dict[str, Any] = {"kcm_C_trace": np.linspace(0.0, 2.0, 17),
                            "passive_pz": [0.0, 0.5, 0.8, 2.0]}
    red = sweep_reduce(robot, grid, quantities=quantities, bins=bins, kernel="numpy",
                       chunk_size=101, workers=2)
    index = np.flatnonzero(ref.valid)
    assert (red.poses, red.valid) == (len(ref), len(index)) and 0 < len(index) < len(ref)
    columns = {"kcm_C_trace": ref.kcm_C_trace, "tsm_C_diag_passive_rz": ref.tsm_C_diag[:, 3],
               "sigma_min": ref.sigma_min, "condition": ref.condition,
               "passive_pz": ref.q[:, 0], "leg_length_2": ref.leg_lengths[:, 1]}
    for name, values in columns.items():
        figure, valid = red[name], values[index]
        assert figure.min == valid.min() and figure.max == valid.max(), name
        assert figure.argmin == index[np.argmin(valid)], name  # the first of ties
        assert figure.argmax == index[np.argmax(valid)], name
        np.testing.assert_array_equal(figure.q_argmin, ref.q[figure.argmin])
        np.testing.assert_array_equal(figure.q_argmax, ref.q[figure.argmax])
        np.testing.assert_allclose(figure.mean, valid.mean(), rtol=1e-13, err_msg=name)
        if name in bins:
            assert figure.histogram is not None
            np.testing.assert_array_equal(figure.histogram, np.histogram(valid, bins[name])[0])
            assert figure.histogram.sum() > 0
        else:
            assert figure.histogram is None
    assert red["kcm_C_trace"].unit == "mixed" and red["passive_pz"].unit == "m"


def test_reductions_of_an_array_and_bad_names(robot: up.Robot) -> None:
    q = grid_of(robot).q[::7]
    ref = sweep(robot, q, kernel="numpy", workers=1)
    red = sweep_reduce(robot, q, kernel="numpy", workers=1)
    assert red["dsm_C_trace"].max == np.nanmax(ref.dsm_C_trace)
    with pytest.raises(up.UnknownNameError, match="kcm_C_diag_z"):
        sweep_reduce(robot, q, quantities=["kcm_trace"])
    with pytest.raises(up.ParameterError, match="bins"):
        sweep_reduce(robot, q, quantities=["sigma_min"], bins={"condition": [0, 1]})
    with pytest.raises(up.ParameterError, match="increasing"):
        sweep_reduce(robot, q, quantities=["sigma_min"], bins={"sigma_min": [1, 0]})
    none = sweep_reduce(robot, q[:0], quantities=["sigma_min"])
    assert none.valid == 0 and np.isnan(none["sigma_min"].mean) and none["sigma_min"].argmin == -1


def test_the_size_guard_counts_streamed_results_as_not_held() -> None:
    held = budget.sweep_estimate(10**9, n=3, m=3)
    streamed = budget.sweep_estimate(10**9, n=3, m=3, stored=False)
    assert streamed.seconds == held.seconds
    assert streamed.memory == budget.sweep_estimate(budget.STREAMED_POSES, n=3, m=3).memory
    assert streamed.memory < 1e9 < held.memory
    assert budget.check_poses(10**9, n=3, m=3, max_poses=10**9, stored=False).memory < 1e9
    with pytest.raises(up.SizeLimitError, match="max_poses"):
        budget.check_poses(10**9, n=3, m=3, stored=False)  # the pose limit still holds
    robot = up.load("3ups_pu")
    with pytest.raises(up.SizeLimitError):
        sweep_chunks(robot, pose_grid(robot, {"z": "0.3:1.0:20"}), max_poses=10)
    with pytest.raises(up.ConfigurationError):
        sweep_chunks(robot, grid_of(up.load("4ups_ps")))


@pytest.mark.slow
@pytest.mark.parametrize(("limit", "bins"), [(1 << 20, 4096), (7, 3)])
def test_percentiles_are_exact(
    robot: up.Robot, monkeypatch: pytest.MonkeyPatch, limit: int, bins: int
) -> None:
    # (7, 3): the selection narrows over several counting passes before it collects.
    monkeypatch.setattr("upspu_pin.batch.reduce.SELECT_LIMIT", limit)
    monkeypatch.setattr("upspu_pin.batch.reduce.SELECT_BINS", bins)
    grid = grid_of(robot, z=15)
    ref = sweep(robot, grid.q, kernel="numpy", workers=1)
    levels = [0.0, 0.1, 12.5, 50.0, 73.3, 99.9, 100.0]
    wanted = {"kcm_C_trace": levels, "passive_pz": levels, "condition": [50.0, 90.0]}
    red = sweep_reduce(robot, grid, quantities=list(wanted), percentiles=wanted,
                       kernel="numpy", chunk_size=97, workers=2)
    columns = {"kcm_C_trace": ref.kcm_C_trace, "passive_pz": ref.q[:, 0],
               "condition": ref.condition}
    for name, values in columns.items():
        valid = values[ref.valid]
        expected = np.percentile(valid, wanted[name])
        got = [red[name].percentiles[p] for p in wanted[name]]
        np.testing.assert_array_equal(got, expected, err_msg=name)
    with pytest.raises(up.ParameterError, match="percentiles"):
        sweep_reduce(robot, grid.q[:5], quantities=["sigma_min"], percentiles={"condition": [5]})
    with pytest.raises(up.ParameterError, match=r"\[0, 100\]"):
        sweep_reduce(robot, grid.q[:5], quantities=["sigma_min"], percentiles={"sigma_min": [101]})
    none = sweep_reduce(robot, grid.q[:0], quantities=["sigma_min"],
                        percentiles={"sigma_min": [50]})
    assert np.isnan(none["sigma_min"].percentiles[50.0])


def test_rank_selection_with_values_on_the_bin_edges(monkeypatch: pytest.MonkeyPatch) -> None:
    from upspu_pin.batch.reduce import select_ranks

    # Integers with ties fall on the edges of the bins (0, 2, 4, 6, 8 for 4 bins).
    monkeypatch.setattr("upspu_pin.batch.reduce.SELECT_LIMIT", 1)
    monkeypatch.setattr("upspu_pin.batch.reduce.SELECT_BINS", 4)
    values = np.random.default_rng(5).integers(0, 9, size=200).astype(float)
    ordered = np.sort(values)

    def passes() -> Iterator[np.ndarray]:
        return iter(np.array_split(values, 7))

    ranks = list(range(200))
    found = select_ranks(passes, ranks, 200, float(ordered[0]), float(ordered[-1]))
    np.testing.assert_array_equal([found[r] for r in ranks], ordered)


def test_big_output_arrays_start_on_huge_pages_and_are_plain_arrays_otherwise() -> None:
    from upspu_pin.batch.outputs import BIG_ARRAY, Outputs, empty

    for shape, dtype in [((300_000, 6), float), ((BIG_ARRAY,), bool), ((200_000,), float), ((3, 4), float),
                         ((0, 6, 6), float), ((), float)]:
        a = empty(shape, dtype)
        assert a.shape == shape and a.dtype == np.dtype(dtype) and a.flags.c_contiguous and a.flags.writeable
        if a.nbytes >= BIG_ARRAY:
            assert a.ctypes.data % (1 << 21) == 0, shape
            # its own buffer, of its size and two huge pages more (address space), nobody else's
            assert a.base is not None and a.base.base is None  # type: ignore[union-attr]
            assert a.nbytes <= a.base.nbytes <= a.nbytes + 2 * (1 << 21)  # type: ignore[union-attr]
        else:
            assert a.base is None
    # The arrays of one Outputs are separate: writing one leaves the others as they were.
    out = Outputs.allocate(200_000, 3, 3, full=False)
    for i, array in enumerate(out):
        assert array.nbytes < BIG_ARRAY or array.ctypes.data % (1 << 21) == 0, Outputs._fields[i]
        array[...] = i % 2
    for i, array in enumerate(out):
        assert (array == i % 2).all(), Outputs._fields[i]


def test_grid_rows_into_a_buffer_are_the_rows() -> None:
    grid = PoseGrid(axes=("a", "b", "c"), values=(np.arange(3.0), np.arange(4.0) / 7, np.arange(5.0) / 3),
                    units=("m", "rad", "rad"))
    buffer = np.full((60, 3), np.nan)
    for start, stop in ((0, 60), (7, 31), (59, 60), (12, 12), (55, 99)):
        got = grid.rows(start, stop, out=buffer)
        np.testing.assert_array_equal(got, grid.rows(start, stop))
        assert got.shape[0] == 0 or np.shares_memory(got, buffer)
    for bad in (np.empty((20, 3)), np.empty((60, 2)), np.empty((60, 3), dtype=np.float32)):
        with pytest.raises(up.ParameterError, match="at least 24 rows and 3 columns"):
            grid.rows(7, 31, out=bad)


def _copies(start: int, chunk: up.SweepResult) -> tuple[int, dict[str, np.ndarray]]:
    return start, {key: np.array(value, copy=True) for key, value in chunk.as_arrays().items()}


@pytest.mark.parametrize("workers", [1, 2])
@pytest.mark.parametrize(("full", "models"), [(False, ()), (True, ("ksm",))])
def test_chunks_computed_into_reused_buffers_are_the_fresh_chunks_bit_for_bit(
    robot: up.Robot, workers: int, full: bool, models: tuple[str, ...]
) -> None:
    """Each worker computing chunk after chunk into its own buffers leaves nothing of the last one.

    The chunks alternate between poses that are all valid and poses beyond the limits
    (NaN, masks, per-pose models skipped), and the last chunk is shorter: whatever a chunk
    does not write would show the previous chunk's values.
    """
    home = np.asarray(up.VARIANTS["4ups_ps"].home)
    q = np.repeat(home[None, :], 7 * 12 + 5, axis=0)
    q[:, 0] += np.linspace(-0.05, 0.05, len(q))
    beyond = (np.arange(len(q)) // 12) % 2 == 1
    q[beyond, 0] += 5.0  # z far beyond its limit
    grid = pose_grid(robot, {"z": "0.5:2.5:9", "rx": "-0.2:0.2:3", "ry": "0", "rz": "-0.3:0.3:4"})
    for poses in (q, grid):
        stream = sweep_chunks(robot, poses, kernel="numpy", chunk_size=12, workers=workers, full=full,
                              models=models)
        fresh = list(stream.map_chunks(_copies))
        reused = list(sweep_chunks(robot, poses, kernel="numpy", chunk_size=12, workers=workers, full=full,
                                   models=models).map_chunks(_copies, keeps_chunk=False))
        assert [s for s, _ in reused] == [s for s, _ in fresh]
        assert any(not a["valid"].any() for _, a in fresh) and any(a["valid"].all() for _, a in fresh)
        for (_, a), (_, b) in zip(fresh, reused):
            assert a.keys() == b.keys()
            for key in a:
                np.testing.assert_array_equal(b[key], a[key], err_msg=key)


def test_only_the_columns_asked_for_are_those_of_every_column(robot: up.Robot) -> None:
    from upspu_pin.batch.export import columns

    home = np.asarray(up.VARIANTS["4ups_ps"].home)
    q = home + np.linspace(-0.1, 2.0, 9)[:, None] * np.array([1.0, 0.0, 0.0, 0.0])  # some beyond the limits
    for result in (sweep(robot, q, kernel="numpy"),
                   sweep(robot, q, kernel="numpy", full=True, models=("ksm",))):
        every = columns(result)
        names = [name for name, _, _ in every]
        assert len(set(names)) == len(names)
        for pick in (names, names[::3], ["dsm_C_trace", "valid", names[-1]], []):
            got = columns(result, only=pick)
            assert [name for name, _, _ in got] == [name for name in names if name in pick]
            table = {name: (unit, values) for name, unit, values in every}
            for name, unit, values in got:
                assert unit == table[name][0]
                np.testing.assert_array_equal(values, table[name][1], err_msg=name)


@pytest.mark.slow
def test_compiled_grid_rows_are_the_grid_rows_bit_for_bit() -> None:
    grid_numba = pytest.importorskip("upspu_pin.batch.grid_numba")
    rng = np.random.default_rng(8)
    for _ in range(300):
        axes = int(rng.integers(1, 7))
        values = tuple(rng.normal(size=int(rng.integers(1, 9))) for _ in range(axes))
        grid = PoseGrid(axes=tuple("abcdefg"[:axes]), values=values, units=("m",) * axes)
        start = int(rng.integers(0, grid.size + 1))
        stop = int(rng.integers(start, grid.size + 3))
        buffer = np.full((stop - start + 2, axes), np.nan)
        got = grid_numba.rows_into(grid, start, stop, buffer)
        np.testing.assert_array_equal(got, grid.rows(start, stop))
    with pytest.raises(up.ParameterError, match="at least"):
        grid_numba.rows_into(grid, 0, grid.size, np.empty((0, axes)))


@pytest.mark.slow  # compiles the grid rows and loads the kernel
@pytest.mark.parametrize("workers", [1, 2])
def test_a_numba_stream_of_a_grid_is_the_in_memory_sweep_bit_for_bit(robot: up.Robot, workers: int) -> None:
    pytest.importorskip("numba")
    grid = grid_of(robot, z=23)
    whole = sweep(robot, grid.q, kernel="numba", workers=1).as_arrays()
    stream = sweep_chunks(robot, grid, kernel="numba", chunk_size=97, workers=workers)
    parts = list(stream.map_chunks(_copies, keeps_chunk=False))
    for key, array in whole.items():
        np.testing.assert_array_equal(np.concatenate([p[key] for _, p in parts]), array, err_msg=key)
