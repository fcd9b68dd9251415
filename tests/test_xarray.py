"""Labelled results (issue 26, item 1): sweeps as xarray Datasets, and Zarr stores that reopen as one."""

from __future__ import annotations

import math
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import upspu_pin as up
from upspu_pin.batch import PoseGrid, pose_grid, sweep_chunks, sweep_to_zarr, write_stream
from upspu_pin.batch.grid import GridBlocks
from upspu_pin.stiffness import registry

xr = pytest.importorskip("xarray")
pytest.importorskip("zarr")

#: A 3-D grid over (z, theta2, theta3) with 0.66 m on it; some poses are outside the limits.
AXES = {"z": "0.46:0.86:5", "theta2": "-1.2:1.2:5", "theta3": "-1.0:1.0:3"}


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


@pytest.fixture(scope="module")
def grid(robot: up.Robot) -> PoseGrid:
    return pose_grid(robot, AXES)


def test_a_grid_sweep_has_one_dimension_per_axis_and_its_slices_are_the_per_pose_values(
    robot: up.Robot, grid: PoseGrid
) -> None:
    result = up.sweep(robot, grid, kernel="numpy")
    assert result.grid is grid
    ds = result.to_xarray()
    assert ds.tsm_C_diag.dims == ("passive_pz", "passive_rx", "passive_ry", "passive_joint")
    assert ds.kcm_C_diag.dims == ("passive_pz", "passive_rx", "passive_ry", "twist_axis")
    for joint, values, unit in zip(grid.axes, grid.values, grid.units):
        np.testing.assert_array_equal(ds[joint].values, values)
        assert ds[joint].attrs["units"] == unit
    assert ds.passive_pz.attrs["aliases"] == ["pz", "z"]
    assert "theta2" in ds.passive_rx.attrs["aliases"]
    assert list(ds.passive_joint.values) == list(robot.passive_joints)
    assert list(ds.twist_axis.values) == list(result.kcm_axes)
    tsm = registry.get("tsm").quantities(robot.passive_joints, robot.passive.units)[0]
    assert ds.tsm_C_diag.attrs == {"long_name": tsm.long_name, "units": "mixed",
                                   "entry_units": tsm.units.tolist()}
    assert ds.kcm_C_trace.attrs["units"] == "mixed" and ds.leg_lengths.attrs["units"] == "m"
    assert ds.valid.dtype == bool and "q" not in ds  # the poses are the coordinates

    plane = ds.tsm_C_diag.sel(passive_pz=0.66, method="nearest")
    assert plane.dims == ("passive_rx", "passive_ry", "passive_joint")
    assert float(plane.passive_pz) == pytest.approx(0.66, abs=1e-15)
    valid = ds.valid.sel(passive_pz=0.66, method="nearest")
    assert 0 < int(valid.sum()) < valid.size  # invalid poses are NaN in the slice too
    for i, rx in enumerate(grid.values[1]):
        for j, ry in enumerate(grid.values[2]):
            got = plane.sel(passive_rx=rx, passive_ry=ry).values
            if not bool(valid[i, j]):
                assert np.isnan(got).all()
                continue
            C = up.stiffness_models(robot, (0.66, rx, ry)).tsm.C
            np.testing.assert_allclose(got, np.diag(C), rtol=1e-12, atol=1e-12 * np.abs(C).max())
            kcm = ds.kcm_C_diag.sel(passive_pz=0.66, passive_rx=rx, passive_ry=ry, method="nearest")
            np.testing.assert_allclose(kcm.values, np.diag(up.stiffness_models(robot, (0.66, rx, ry)).kcm.C),
                                       rtol=1e-10, atol=1e-15)


def test_the_dataset_is_the_result_reshaped_in_grid_order(robot: up.Robot, grid: PoseGrid) -> None:
    result = up.sweep(robot, grid, kernel="numpy", full=True)
    ds = result.to_xarray()
    flat = ds.stack(p=grid.axes).transpose("p", ...)  # back to pose order, the last axis fastest
    for key, value in result.as_arrays().items():
        if key != "q":
            np.testing.assert_array_equal(flat[key].values, value, err_msg=key)
    np.testing.assert_array_equal(np.stack([flat[j].values for j in grid.axes], axis=1), result.q)
    assert ds.tsm_C.dims[-2:] == ("passive_joint", "passive_joint_column")
    np.testing.assert_array_equal(  # rows and columns are labelled alike
        ds.tsm_C.sel(passive_joint="passive_rx", passive_joint_column="passive_rx").values,
        ds.tsm_C_diag.sel(passive_joint="passive_rx").values)


def test_a_model_computed_per_pose_is_labelled_too(robot: up.Robot) -> None:
    grid = pose_grid(robot, {"z": "0.6:0.7:2", "theta2": "0:10:2deg", "theta3": "0"})
    ds = up.sweep(robot, grid, kernel="numpy", models=("ksm",), full=True).to_xarray()
    ksm = registry.get("ksm").quantities(robot.passive_joints, robot.passive.units, full=True)
    assert ds.ksm_C_diag.dims[-1] == "twist_axis"
    assert ds.ksm_K.dims[-2:] == ("twist_axis", "twist_axis_column")
    assert ds.ksm_C_diag.attrs["entry_units"] == ksm[0].units.tolist()
    assert ds.ksm_K.attrs["entry_units"] == ksm[3].units.tolist()
    assert ds.ksm_failed.dtype == bool and ds.attrs["models"] == ["tsm", "kcm", "dsm", "ksm"]
    value = registry.evaluate("ksm", robot, (0.7, math.radians(10), 0.0))
    got = ds.ksm_C_diag.sel(passive_pz=0.7, passive_rx=math.radians(10), passive_ry=0.0)
    np.testing.assert_array_equal(got.values, np.diag(value.C))  # the per-pose function's numbers


def test_a_sweep_over_an_array_of_poses_has_one_pose_dimension(robot: up.Robot) -> None:
    q = np.array([[0.66, 0.1, 0.0], [0.7, 0.0, 0.2], [5.0, 0.0, 0.0]])
    result = up.sweep(robot, q, kernel="numpy")
    ds = result.to_xarray()
    assert result.grid is None and ds.sizes["pose"] == 3
    assert ds.q.dims == ("pose", "passive_joint") and ds.q.attrs["entry_units"] == ["m", "rad", "rad"]
    np.testing.assert_array_equal(ds.q.values, q)
    assert ds.valid.values.tolist() == [True, True, False]
    assert ds.outside_joint_limits.values.tolist() == [False, False, True]


def test_a_grid_of_other_axes_is_refused(robot: up.Robot) -> None:
    other = pose_grid(up.load("4ups_ps"), {"z": "0.6:0.7:2"})
    with pytest.raises(up.ConfigurationError, match="passive_rz"):
        up.sweep(robot, other)


@pytest.mark.slow
@pytest.mark.parametrize("models", [(), ("ksm",)])
def test_open_zarr_of_a_streamed_grid_store_is_the_in_memory_dataset(
    robot: up.Robot, grid: PoseGrid, tmp_path: Path, models: tuple[str, ...]
) -> None:
    options: dict[str, Any] = {"kernel": "numpy", "full": True, "models": models}
    ref = up.sweep(robot, grid, **options).to_xarray()
    write_stream(sweep_chunks(robot, grid, chunk_size=7, workers=2, **options), tmp_path / "s.zarr")
    with xr.open_zarr(tmp_path / "s.zarr") as ds:  # consolidated: no warning, one read of the metadata
        assert ds.tsm_C_diag.chunks is not None  # Dask-backed
        assert ds.tsm_C_diag.chunks[:3] == ((1,) * 5, (2, 2, 1), (3,))  # blocks of whole rows, <= 7 poses
        xr.testing.assert_identical(ds, ref)
        assert ds.passive_pz.attrs["units"] == "m" and ds.tsm_C_diag.attrs["units"] == "mixed"


@pytest.mark.slow
def test_open_zarr_of_an_array_store_is_the_in_memory_dataset(robot: up.Robot, tmp_path: Path) -> None:
    rng = np.random.default_rng(5)
    q = np.array([0.66, 0.17, 0.0]) + rng.uniform(-0.5, 0.5, (57, 3))
    sweep_to_zarr(robot, q, tmp_path / "a.zarr", kernel="numpy", chunk_size=10)
    with xr.open_zarr(tmp_path / "a.zarr") as ds:
        xr.testing.assert_identical(ds, up.sweep(robot, q, kernel="numpy").to_xarray())


@pytest.fixture(scope="module")
def cluster_client() -> Iterator[Any]:
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, distributed.Client(cluster) as client:
        yield client


@pytest.mark.slow
def test_open_zarr_of_a_store_written_on_a_local_cluster_is_the_in_memory_dataset(
    robot: up.Robot, grid: PoseGrid, tmp_path: Path, cluster_client: Any
) -> None:
    options: dict[str, Any] = {"kernel": "numpy", "models": ("ksm",), "chunk_size": 15}
    sweep_to_zarr(robot, grid, tmp_path / "c.zarr", client=cluster_client, chunks_per_task=2, **options)
    with xr.open_zarr(tmp_path / "c.zarr") as ds:
        xr.testing.assert_identical(ds, up.sweep(robot, grid, **options).to_xarray())


def test_a_hybrid_sweep_has_one_pose_dimension_and_the_csv_units() -> None:
    import upspu_pin.hybrid as hy
    from upspu_pin.hybrid.export import columns

    hybrid = hy.mount(up.load("3ups_pu"), "asr_twodof", joint_stiffness=[30.0, 20.0])
    result = hy.hybrid_sweep(hybrid, [[0.66, 0.1, 0.0], [0.7, 0.0, 0.0], [5.0, 0.0, 0.0]],
                             [[0.0, 0.2], [0.1, 0.1], [0.0, 0.0]], k=1e5, full=True, force=(0, 0, -10))
    ds = result.to_xarray()
    assert ds.C.dims == ("pose", "twist_axis", "twist_axis_column")
    assert ds.arm_q.dims == ("pose", "arm_joint")
    assert list(ds.arm_joint.values) == ["J1", "J2"] and ds.valid.values.tolist() == [True, True, False]
    units = {name: unit for name, unit, _ in columns(result)}  # the CSV header's units
    assert ds.C_diag.attrs["entry_units"] == [units[f"C_diag_{a}"] for a in result.axes]
    assert ds.C_diag.attrs["entry_units"] == ["m/N"] * 3 + ["rad/(N*m)"] * 3
    assert ds.C.attrs["entry_units"][3][0] == units["C_theta_x_x"]
    assert ds.arm_q.attrs["units"] == units["J1"] == units["J2"] == "rad"
    assert ds.q_passive.attrs["entry_units"] == [units[j] for j in result.coordinates[:3]]
    assert ds.C_trace_linear.attrs["units"] == units["C_trace_linear"] == "m/N"
    for key, value in result.as_arrays().items():
        np.testing.assert_array_equal(ds[key].values, value, err_msg=key)


def test_without_xarray_the_error_names_the_extra(robot: up.Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    result = up.sweep(robot, [[0.66, 0.1, 0.0]], kernel="numpy")
    monkeypatch.setitem(sys.modules, "xarray", None)  # not installed
    with pytest.raises(up.MissingDependencyError, match=r"upspu-pin\[xarray\]") as info:
        result.to_xarray()
    assert (info.value.package, info.value.extra) == ("xarray", "xarray")


@pytest.mark.slow
@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(1, 9), min_size=1, max_size=4), st.integers(1, 400))
def test_grid_blocks_tile_the_grid_in_pose_order(shape: list[int], target: int) -> None:
    blocks = GridBlocks.of(tuple(shape), target)
    filled = np.full(shape, -1)
    stop = 0
    for start, end in blocks.bounds():
        assert start == stop and end > start  # consecutive, in order
        assert end - start <= target  # at most the chunk size
        region = blocks.region(start, end)
        assert all(r.stop - r.start == c for r, c in zip(region, blocks.chunks)) or end == (
            # only the last block of a row may be shorter along the cut axis
            start + (shape[blocks.axis] % blocks.length) * blocks.stride)
        assert (filled[region] == -1).all()
        filled[region] = np.arange(start, end).reshape(filled[region].shape)
        stop = end
    assert stop == math.prod(shape)
    np.testing.assert_array_equal(filled.reshape(-1), np.arange(stop))  # C order: the poses' order
