"""Design sweeps: in-process and on a Dask cluster, with the same results."""

from __future__ import annotations

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch import sweep
from upspu_pin.batch.grid import pose_grid
from upspu_pin.design.sweep import design_sweep

PARAMS = {"rb": [0.14, 0.18], "rp": [0.06, 0.09]}
Q_GRID = {"z": "0.4:1.0:9", "theta2": "-15:15:5deg", "theta3": [-0.2, 0.0, 0.2]}


def assert_same(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for key in a:
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_summaries_reduce_the_pose_sweep() -> None:
    result = design_sweep(PARAMS, Q_GRID, kernel="numpy")
    assert len(result) == 4
    arrays = result.as_arrays()
    np.testing.assert_array_equal(arrays["rb"], [0.14, 0.14, 0.18, 0.18])
    np.testing.assert_array_equal(arrays["rp"], [0.06, 0.09, 0.06, 0.09])
    robot = up.load("3ups_pu", rb=0.18, rp=0.06)
    grid = pose_grid(robot, Q_GRID)
    direct = sweep(robot, grid.q, kernel="numpy")
    third = result.designs[2]
    assert third.n_poses == grid.size == 9 * 5 * 3
    assert third.n_valid == int(direct.valid.sum())
    assert third.tsm_C_trace_max == np.max(direct.tsm_C_trace[direct.valid])
    assert third.kcm_C_trace_mean == pytest.approx(np.mean(direct.kcm_C_trace[direct.valid]))
    np.testing.assert_array_equal(third.kcm_C_diag_max, direct.kcm_C_diag[direct.valid].max(axis=0))
    assert third.sigma_min_min == np.min(direct.sigma_min)
    # A larger platform radius stiffens the rotations: lower worst-case TSM trace.
    assert arrays["tsm_C_trace_max"][1] < arrays["tsm_C_trace_max"][0]


def test_designs_with_other_passive_codes_use_their_home_for_missing_axes() -> None:
    designs = [{"passive": "PU", "m": 3}, {"passive": "PPPS", "m": 6, "base_stagger": -40.0,
                                           "platform_stagger": 40.0, "base_angle": 30.0,
                                           "platform_angle": 0.0}]
    result = design_sweep(designs, {"z": [0.5, 0.7], "rz": [0.0, 0.1]}, kernel="numpy")
    pu, ppps = result.designs
    assert pu.n_poses == 2  # PU has no rz axis: ignored
    assert ppps.n_poses == 4  # x, y, rx, ry at the 6ups_ppps home
    assert ppps.n_valid == 4 and np.isfinite(ppps.kcm_C_trace_max)
    with pytest.raises(up.UnknownNameError):
        design_sweep(designs, {"yaw": [0.0]}, kernel="numpy")


@pytest.mark.slow
def test_chunking_of_designs_does_not_change_results() -> None:
    one = design_sweep(PARAMS, Q_GRID, kernel="numpy", chunk_designs=1).as_arrays()
    four = design_sweep(PARAMS, Q_GRID, kernel="numpy", chunk_designs=4).as_arrays()
    assert_same(one, four)


@pytest.mark.slow
def test_dask_cluster_gives_identical_results() -> None:
    distributed = pytest.importorskip("distributed")
    local = design_sweep(PARAMS, Q_GRID, kernel="numpy", chunk_designs=2).as_arrays()
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as cluster, distributed.Client(cluster) as client:
        remote = design_sweep(PARAMS, Q_GRID, kernel="numpy", chunk_designs=2, client=client)
    assert_same(local, remote.as_arrays())
