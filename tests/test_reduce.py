"""Reductions and streams whose per-chunk work runs in the workers: the same bits, in chunk order."""

from __future__ import annotations

import io
import os
import threading
import time
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import upspu_pin as up
from upspu_pin.batch import PoseGrid, pose_grid, sweep
from upspu_pin.batch.export import columns, write_npz
from upspu_pin.batch.npz_layout import Crc32, NpzLayout, finish, pwrite_all
from upspu_pin.batch.reduce import SweepReduction, bin_counts, sweep_reduce
from upspu_pin.batch.result import SweepResult
from upspu_pin.batch.stream import sweep_chunks
from upspu_pin.batch.writers import write_stream

QUANTITIES = ["kcm_C_trace", "tsm_C_diag_passive_rz", "sigma_min", "condition", "passive_pz",
              "leg_length_2"]
BINS: dict[str, Any] = {"kcm_C_trace": np.linspace(0.0, 2.0, 17), "passive_pz": [0.0, 0.5, 0.8, 2.0],
                        "condition": np.geomspace(1.0, 1e3, 9)}
LEVELS = {"kcm_C_trace": [0.0, 12.5, 50.0, 99.9, 100.0], "passive_pz": [10.0, 50.0]}


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("4ups_ps", u_limit=35.0)


@pytest.fixture(scope="module")
def grid(robot: up.Robot) -> PoseGrid:
    # z runs past the upper limit (masked poses); passive_pz ties across chunks (first pose wins).
    return pose_grid(robot, {"z": "0.3:1.7:15", "rx": "-0.2:0.2:5", "ry": "-0.3:0.3:7",
                             "rz": "-0.4:0.4:3"})


def reduce(robot: up.Robot, grid: PoseGrid, *, workers: int, chunk_size: int) -> SweepReduction:
    return sweep_reduce(robot, grid, quantities=QUANTITIES, bins=BINS, percentiles=LEVELS,
                        kernel="numpy", chunk_size=chunk_size, workers=workers)


def figures(red: SweepReduction, *, mean: bool = True) -> list[Any]:
    """Every figure of ``red`` as exact values (floats by their hex digits)."""
    out: list[Any] = [red.poses, red.valid]
    for name in QUANTITIES:
        s = red[name]
        hist = None if s.histogram is None else s.histogram.tolist()
        out += [name, s.min.hex(), s.max.hex(), s.argmin, s.argmax, s.q_argmin.tobytes(),
                s.q_argmax.tobytes(), hist, {p: v.hex() for p, v in s.percentiles.items()}]
        out += [s.mean.hex()] if mean else []
    return out


def the_serial_fold(robot: up.Robot, grid: PoseGrid, *, chunk_size: int) -> dict[str, float]:
    """The means as the consumer folded them before (chunk by chunk, each chunk's numpy sum added)."""
    sums = dict.fromkeys(QUANTITIES, 0.0)
    count = 0
    for chunk in sweep_chunks(robot, grid, kernel="numpy", chunk_size=chunk_size, workers=1):
        table = {name: values for name, _, values in columns(chunk)}
        index = np.flatnonzero(chunk.valid)
        count += len(index)
        if len(index):
            for name in QUANTITIES:
                sums[name] += float(np.asarray(table[name], dtype=float)[index].sum())
    return {name: total / count for name, total in sums.items()}


@pytest.mark.slow
def test_reductions_with_one_and_two_workers_are_the_same_bits(robot: up.Robot, grid: PoseGrid) -> None:
    # 97 poses a chunk: 34 chunks, folded by 2 (and 3) workers and merged in chunk order.
    one = reduce(robot, grid, workers=1, chunk_size=97)
    assert 0 < one.valid < one.poses
    for workers in (2, 3):
        assert figures(reduce(robot, grid, workers=workers, chunk_size=97)) == figures(one), workers
    # The mean is the running sum of the chunks' sums, in chunk order, as the consumer summed them.
    means = the_serial_fold(robot, grid, chunk_size=97)
    assert [one[name].mean.hex() for name in QUANTITIES] == [means[n].hex() for n in QUANTITIES]


@pytest.mark.slow
def test_other_chunk_sizes_give_the_same_bits_but_the_mean(robot: up.Robot, grid: PoseGrid) -> None:
    # min, max, argmin/argmax, histograms and percentiles do not depend on the chunks; the
    # mean's sums are associated by chunk, so it agrees to rounding only.
    ref = sweep(robot, grid.q, kernel="numpy", workers=1)
    base = reduce(robot, grid, workers=2, chunk_size=97)
    for chunk_size in (13, 40, 4096):
        other = reduce(robot, grid, workers=2, chunk_size=chunk_size)
        assert figures(other, mean=False) == figures(base, mean=False), chunk_size
        for name in QUANTITIES:
            np.testing.assert_allclose(other[name].mean, base[name].mean, rtol=1e-13, atol=0)
    valid = ref.valid
    assert base["kcm_C_trace"].histogram is not None
    np.testing.assert_array_equal(base["kcm_C_trace"].histogram,
                                  np.histogram(ref.kcm_C_trace[valid], BINS["kcm_C_trace"])[0])
    assert base["passive_pz"].argmin == int(np.flatnonzero(valid)[np.argmin(ref.q[valid, 0])])


@pytest.mark.slow
def test_map_chunks_runs_in_the_workers_and_hands_over_in_chunk_order(robot: up.Robot,
                                                                        grid: PoseGrid) -> None:
    stream = sweep_chunks(robot, grid, kernel="numpy", chunk_size=50, workers=2)
    done: list[int] = []

    def fn(start: int, chunk: SweepResult) -> tuple[int, str]:
        if start == 0:
            time.sleep(0.2)  # the first chunk finishes after later ones
        return start, threading.current_thread().name

    got = list(stream.map_chunks(fn))
    starts = [start for start, _ in got]
    assert starts == list(range(0, grid.size, 50))
    assert all(name.startswith("upspu-sweep") for _, name in got), {name for _, name in got}
    progress = sweep_chunks(robot, grid, kernel="numpy", chunk_size=50, workers=2,
                            progress=lambda d, _: done.append(d))
    assert len(list(progress.map_chunks(fn))) == len(starts)
    assert done == [min(grid.size, s + 50) for s in starts]


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(edges=st.lists(st.floats(-10, 10), min_size=2, max_size=8, unique=True),
       extra=st.lists(st.sampled_from([np.nan, np.inf, -np.inf, -0.0, 0.0, 1e300]), max_size=4),
       picks=st.lists(st.integers(0, 7), max_size=20), seed=st.integers(0, 2**32 - 1))
def test_bin_counts_are_numpys_histogram(edges: list[float], extra: list[float], picks: list[int],
                                         seed: int) -> None:
    # Values on the edges (the last edge counts in the last bin), outside them, NaN and infinities.
    e = np.sort(np.asarray(edges))
    rng = np.random.default_rng(seed)
    on_edges = e[np.minimum(np.asarray(picks, dtype=int), len(e) - 1)]
    values = np.concatenate([rng.uniform(e[0] - 1, e[-1] + 1, 30), on_edges,
                             np.asarray(extra, dtype=float)])
    rng.shuffle(values)
    got = bin_counts(values, e)
    expected = np.histogram(values[~np.isnan(values)], bins=e)[0]
    np.testing.assert_array_equal(got, expected)
    assert got.dtype == expected.dtype


@settings(max_examples=100, deadline=None)
@given(parts=st.lists(st.binary(max_size=300), max_size=6), head=st.binary(max_size=20))
def test_crc32_of_parts_joined_in_order_is_the_crc32_of_the_whole(parts: list[bytes], head: bytes) -> None:
    crc = Crc32(zlib.crc32(head))
    for part in parts:
        crc.join(zlib.crc32(part), len(part))
    assert crc.value == zlib.crc32(head + b"".join(parts))


def test_an_npz_stream_with_two_workers_writes_the_in_memory_sweep(robot: up.Robot, grid: PoseGrid,
                                                                   tmp_path: Path) -> None:
    ref = sweep(robot, grid.q, kernel="numpy", workers=1)
    write_npz(ref, tmp_path / "ref.npz")
    counts = []
    for workers in (1, 2):
        path = tmp_path / f"w{workers}.npz"
        summary = write_stream(sweep_chunks(robot, grid, kernel="numpy", chunk_size=97,
                                            workers=workers), path)
        counts.append((summary.poses, summary.valid, summary.singular, summary.out_of_limits))
        with np.load(path) as data:
            for key, array in ref.as_arrays().items():
                np.testing.assert_array_equal(data[key], array, err_msg=key)
                assert data[key].dtype == array.dtype, key
            assert data["passive_joints"].tolist() == list(ref.passive_joints)
        with zipfile.ZipFile(path) as archive, zipfile.ZipFile(tmp_path / "ref.npz") as expected:
            assert archive.testzip() is None  # every member's CRC-32
            assert archive.namelist() == expected.namelist()
    valid = int(ref.valid.sum())
    assert counts[0] == counts[1] and counts[0][:2] == (len(ref), valid) and valid < len(ref)


def test_an_npz_stream_refuses_a_chunk_that_does_not_fit_its_layout(
    robot: up.Robot, grid: PoseGrid, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # The layout comes from a sweep of no pose; chunks without one of its arrays would leave zeros.
    original = SweepResult.as_arrays

    def fewer(self: SweepResult) -> dict[str, np.ndarray]:
        arrays = original(self)
        if len(self):
            del arrays["condition"]
        return arrays

    monkeypatch.setattr(SweepResult, "as_arrays", fewer)
    path = tmp_path / "x.npz"
    path.write_bytes(b"old")
    with pytest.raises(up.OutputError, match="layout"):
        write_stream(sweep_chunks(robot, grid, kernel="numpy", chunk_size=97, workers=2), path)
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["x.npz"]


@pytest.mark.slow
def test_a_zarr_stream_written_by_two_workers_is_the_in_memory_sweep(robot: up.Robot, grid: PoseGrid,
                                                                     tmp_path: Path) -> None:
    zarr = pytest.importorskip("zarr")
    ref = sweep(robot, grid.q, kernel="numpy", workers=1)
    path = tmp_path / "w2.zarr"
    stream = sweep_chunks(robot, ref.q, kernel="numpy", chunk_size=97, workers=2)
    summary = write_stream(stream, path)
    group = zarr.open_group(str(path), mode="r")
    for key, array in ref.as_arrays().items():
        np.testing.assert_array_equal(np.asarray(group[key][...]), array, err_msg=key)
    assert (summary.poses, summary.valid) == (len(ref), int(ref.valid.sum()))


def test_an_npz_layout_past_4_gib_is_a_zip64_file_that_zipfile_and_numpy_read(tmp_path: Path) -> None:
    # A sparse file: the member of 2^29 + 5 rows of 8 bytes passes 4 GiB; only its headers and
    # last row are written, the rest is a hole (zeros), whose CRC-32 is joined block by block.
    count = (1 << 29) + 5
    template = {"a": np.empty((0,)), "b": np.empty((0, 2), dtype=bool)}
    plan = NpzLayout.plan(template, count)
    last = {"a": np.array([3.25]), "b": np.array([[True, False]])}
    path = tmp_path / "big.npz"
    fd = os.open(path, os.O_CREAT | os.O_WRONLY, 0o600)
    try:
        crcs = {}
        zeros = bytes(1 << 20)
        block = zlib.crc32(zeros)
        for key, member in plan.members.items():
            pwrite_all(fd, member.npy_header, member.data_offset)
            pwrite_all(fd, last[key].tobytes(), member.rows_offset(count - 1))
            crc = Crc32(zlib.crc32(member.npy_header))
            hole = (count - 1) * member.row_bytes
            for _ in range(hole >> 20):
                crc.join(block, 1 << 20)
            crc.join(zlib.crc32(bytes(hole & ((1 << 20) - 1))), hole & ((1 << 20) - 1))
            crc.join(zlib.crc32(last[key].tobytes()), last[key].nbytes)
            crcs[key] = crc.value
        finish(fd, plan, crcs, {"k": np.array([1.0, 2.0])})
    finally:
        os.close(fd)
    assert plan.members["b"].header_offset > 1 << 32
    with zipfile.ZipFile(path) as archive:
        assert archive.namelist() == ["a.npy", "b.npy", "k.npy"]
        infos = {info.filename: info for info in archive.infolist()}
        for key, member in plan.members.items():
            info = infos[f"{key}.npy"]
            assert (info.file_size, info.header_offset, info.CRC) == (member.size, member.header_offset,
                                                                      crcs[key])
            with archive.open(info) as handle:  # the local header is read and checked
                np.lib.format.read_magic(handle)
                shape, _, dtype = np.lib.format.read_array_header_1_0(handle)
            assert shape == (count, *template[key].shape[1:]) and dtype == template[key].dtype
        np.testing.assert_array_equal(np.load(io.BytesIO(archive.read("k.npy"))), [1.0, 2.0])
    with open(path, "rb") as raw:
        raw.seek(plan.members["a"].rows_offset(count - 1))
        assert raw.read(8) == last["a"].tobytes()


@pytest.mark.slow
def test_the_compiled_fold_is_numpys_argmin_argmax_and_sum_bit_for_bit() -> None:
    """Every size class of numpy's pairwise sum (< 8, <= 128, halved above); strides, ties, -0, NaN."""
    fold = pytest.importorskip("upspu_pin.batch.fold_numba").fold
    rng = np.random.default_rng(3)
    sizes = [*range(1, 140), 255, 256, 257, 1000, 1023, 1024, 1025, 4097, 16384, 20011]
    for trial, n in enumerate(sizes * 3):
        size = n + int(rng.integers(0, 40))
        table = rng.normal(size=(size, 3)) * 10.0 ** rng.integers(-6, 6, size=(size, 3))
        column = table[:, trial % 3] if trial % 2 else np.ascontiguousarray(table[:, 0])
        if trial % 5 == 0:
            column[rng.integers(0, size, size=max(1, size // 3))] = -0.0
        if trial % 7 == 0:
            column[rng.integers(0, size, size=max(1, size // 4))] = column[0]  # ties
        if trial % 11 == 0:
            column[int(rng.integers(0, size))] = np.nan
        index = np.sort(rng.choice(size, size=n, replace=False))
        values = column[index]
        finite = values[np.isfinite(values)]
        spread = (finite.min(), finite.max()) if len(finite) else (0.0, 1.0)
        edges = np.unique(np.concatenate([np.linspace(*spread, int(rng.integers(2, 30))) * 0.9,
                                          values[: int(rng.integers(0, 4))]]))  # some values on edges
        edges = edges[np.isfinite(edges)]
        if len(edges) < 2:
            edges = np.array([-1.0, 1.0])
        counts = np.zeros(len(edges) - 1, dtype=np.int64)
        low, high, total = fold(column, index, edges, counts)
        assert (low, high) == (int(np.argmin(values)), int(np.argmax(values))), (n, trial)
        assert np.float64(total).tobytes() == values.sum().tobytes(), (n, trial, total, values.sum())
        np.testing.assert_array_equal(counts, bin_counts(values, edges))
        empty = np.zeros(0, dtype=np.int64)
        assert fold(column, index, np.empty(0), empty)[:2] == (low, high)


@pytest.mark.slow  # compiles the fold (seconds, cold)
def test_a_reduction_folded_in_compiled_code_is_the_numpy_fold_bit_for_bit(
    robot: up.Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("numba")
    from upspu_pin.batch import reduce

    grid = pose_grid(robot, {"z": "0.3:1.7:41", "rx": "-0.2:0.2:9", "ry": "-0.3:0.3:7", "rz": "-0.4:0.4:3"})
    names = ("tsm_C_trace", "kcm_C_diag_theta_x", "dsm_C_trace", "sigma_min", "condition", "leg_length_2")
    bins = {"tsm_C_trace": np.linspace(1.0, 15.0, 17), "kcm_C_diag_theta_x": np.geomspace(1e-6, 1.0, 9)}
    options: dict[str, Any] = {"quantities": names, "chunk_size": 500, "kernel": "numba", "bins": bins}
    calls: list[bool] = []
    chunk_figures = reduce.chunk_figures

    def spy(*args: Any, compiled: bool = False, **kwargs: Any) -> Any:
        calls.append(compiled)
        return chunk_figures(*args, compiled=compiled, **kwargs)

    monkeypatch.setattr(reduce, "chunk_figures", spy)
    runs = {}
    for workers in (1, 2):
        runs["compiled", workers] = sweep_reduce(robot, grid, workers=workers, **options)
    assert calls and all(calls)
    monkeypatch.setattr(reduce, "chunk_figures",
                        lambda *a, compiled=False, **k: chunk_figures(*a, compiled=False, **k))
    runs["numpy", 1] = sweep_reduce(robot, grid, workers=1, **options)
    reference = runs["numpy", 1]
    assert 0 < reference.valid < reference.poses
    for run in runs.values():
        assert run.valid == reference.valid
        for name in names:
            a, b = run.stats[name], reference.stats[name]
            for key in ("min", "max", "mean", "argmin", "argmax"):
                same = np.float64(getattr(a, key)).tobytes() == np.float64(getattr(b, key)).tobytes()
                assert same, (name, key)
            np.testing.assert_array_equal(a.q_argmin, b.q_argmin)
            np.testing.assert_array_equal(a.q_argmax, b.q_argmax)
            if name in bins:
                assert a.histogram is not None and b.histogram is not None and b.histogram.sum() > 0
                np.testing.assert_array_equal(a.histogram, b.histogram)
