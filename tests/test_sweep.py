"""The batch sweep against the per-pose route, for every variant and both kernels."""

from __future__ import annotations

import os
import tracemalloc

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from conftest import VARIANT_NAMES, random_geometry, random_poses
from upspu_pin.batch import sweep
from upspu_pin.batch.geometry import chain_geometry
from upspu_pin.batch.kernel_numpy import platform_kinematics
from upspu_pin.batch.kernels import numba_available
from upspu_pin.batch.result import ARRAY_KEYS, FULL_KEYS, MASK_KEYS

# CI installs the test extras, numba included: there a missing numba is a failure, not a skip.
_NO_NUMBA = not numba_available() and not os.environ.get("CI")
KERNELS = [
    "numpy",
    pytest.param("numba", marks=pytest.mark.skipif(_NO_NUMBA, reason="no numba")),
]
RTOL = 1e-10


def assert_rel(ours: np.ndarray, ref: np.ndarray) -> None:
    """Equal to RTOL relative to the reference's largest entry."""
    ref = np.asarray(ref, dtype=float)
    scale = float(np.max(np.abs(ref)))
    assert scale > 0
    np.testing.assert_allclose(ours, ref, rtol=0, atol=RTOL * scale)


def assert_matches_per_pose(robot: up.Robot, q: np.ndarray, kernel: str, **kc: object) -> None:
    result = sweep(robot, q, kernel=kernel, full=True, **kc)  # type: ignore[arg-type]
    assert result.kernel == kernel
    assert result.valid.all()
    for i, qi in enumerate(q):
        ref = up.stiffness_models(robot, qi, **kc)  # type: ignore[arg-type]
        assert_rel(result.leg_lengths[i], ref.leg_lengths)
        assert_rel(result.tsm_C_diag[i], np.diag(ref.tsm.C))
        assert_rel(result.kcm_C_diag[i], np.diag(ref.kcm.C))
        assert_rel(result.dsm_C_diag[i], np.diag(ref.dsm.C))
        assert_rel(result.tsm_C_trace[i], np.trace(ref.tsm.C))
        assert_rel(result.kcm_C_trace[i], np.trace(ref.kcm.C))
        assert_rel(result.dsm_C_trace[i], np.trace(ref.dsm.C))
        assert_rel(result.sigma_min[i], ref.sigma_min)
        assert_rel(result.condition[i], ref.condition)
        assert result.full is not None
        assert_rel(result.full["tsm_K"][i], ref.tsm.K)
        assert_rel(result.full["tsm_C"][i], ref.tsm.C)
        assert_rel(result.full["kcm_C"][i], ref.kcm.C)
        assert_rel(result.full["dsm_K"][i], ref.dsm.K)
        assert_rel(result.full["dsm_C"][i], ref.dsm.C)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_sweep_equals_stiffness_models_near_home(
    robots: dict[str, up.Robot], name: str, kernel: str
) -> None:
    robot = robots[name]
    rng = np.random.default_rng(11)
    q = random_poses(robot, up.VARIANTS[name].home, rng, 25)
    assert_matches_per_pose(robot, q, kernel)
    k = rng.uniform(500, 2000, robot.m)
    c = rng.uniform(5e-4, 2e-3, robot.m)
    assert_matches_per_pose(robot, q[:8], kernel, k=k, c=c)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_sweep_equals_stiffness_models_at_random_geometry(name: str, kernel: str) -> None:
    rng = np.random.default_rng(23 + VARIANT_NAMES.index(name))
    robot = up.load(name, **random_geometry(rng))
    q = random_poses(robot, up.VARIANTS[name].home, rng, 10)
    assert_matches_per_pose(robot, q, kernel, k=2500.0, c=4e-4)


def _perturbed(name: str, seed: int) -> up.Robot:
    """A variant whose passive placements and platform frame are moved off identity."""
    rng = np.random.default_rng(seed)
    robot = up.load(name)
    for jid in robot.passive.joint_ids:
        rotation = pin.utils.rpyToMatrix(*rng.uniform(-0.15, 0.15, 3))
        robot.model.jointPlacements[jid] = pin.SE3(rotation, rng.uniform(-0.02, 0.02, 3))
    rotation = pin.utils.rpyToMatrix(*rng.uniform(-0.2, 0.2, 3))
    robot.model.frames[robot.passive.platform_frame].placement = pin.SE3(
        rotation, rng.uniform(-0.02, 0.02, 3)
    )
    robot.data = robot.model.createData()
    return robot


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_platform_pose_and_jacobian_equal_pinocchio_for_moved_placements(name: str) -> None:
    robot = _perturbed(name, 5)
    rng = np.random.default_rng(5)
    q = random_poses(robot, up.VARIANTS[name].home, rng, 12)
    P, Q, Js = platform_kinematics(chain_geometry(robot), q)
    model, data = robot.model, robot.model.createData()
    for i, qi in enumerate(q):
        full = pin.neutral(model)
        full[list(robot.passive.idx_q)] = qi
        ref_J = pin.computeFrameJacobian(
            model, data, full, robot.passive.platform_frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[:, list(robot.passive.idx_v)]
        oMf = pin.updateFramePlacement(model, data, robot.passive.platform_frame)
        np.testing.assert_allclose(P[i], oMf.translation, atol=1e-13)
        np.testing.assert_allclose(Q[i], oMf.rotation, atol=1e-13)
        np.testing.assert_allclose(Js[i], ref_J, atol=1e-13)


@pytest.mark.parametrize("kernel", KERNELS)
def test_sweep_follows_moved_placements(kernel: str) -> None:
    robot = _perturbed("4ups_ps", 9)
    q = random_poses(robot, up.VARIANTS["4ups_ps"].home, np.random.default_rng(9), 10)
    assert_matches_per_pose(robot, q, kernel)


@pytest.mark.parametrize("kernel", KERNELS)
def test_out_of_limits_poses_are_flagged_and_nan(robots: dict[str, up.Robot], kernel: str) -> None:
    robot = robots["3ups_pu"]
    home = np.array(up.VARIANTS["3ups_pu"].home)
    z_max = float(robot.passive.upper[0])
    q = np.array([home, home + np.array([0, 0, 2.0]), home, [z_max + 0.05, 0.17, 0.0], home])
    long = home.copy()
    long[0] = z_max - 0.01  # inside the z limits, legs longer than their stroke
    q = np.vstack([q, long])
    result = sweep(robot, q, kernel=kernel)
    assert result.outside_joint_limits.tolist() == [False, True, False, True, False, False]
    assert result.outside_strokes[-1], result.leg_lengths[-1]
    assert result.valid.tolist() == [True, False, True, False, True, False]
    arrays = result.as_arrays()
    for key in ARRAY_KEYS:
        values = arrays[key]
        finite = np.isfinite(values).reshape(len(q), -1).all(axis=1)
        if key.startswith(("tsm", "kcm", "dsm")):
            assert (finite == result.valid).all(), key
        else:
            assert finite.all(), key
    # The per-pose route refuses exactly those poses.
    for qi, ok in zip(q, result.valid):
        if ok:
            up.stiffness_models(robot, qi)
        else:
            with pytest.raises((up.JointLimitError, up.UnreachablePoseError)):
                up.stiffness_models(robot, qi)
    unmasked = sweep(robot, q, kernel=kernel, limits=False)
    assert unmasked.valid.all()
    assert unmasked.outside_joint_limits.tolist() == result.outside_joint_limits.tolist()
    np.testing.assert_array_equal(unmasked.tsm_C_diag[result.valid], result.tsm_C_diag[result.valid])


@pytest.mark.parametrize("kernel", KERNELS)
def test_singular_poses_are_flagged_not_raised(kernel: str) -> None:
    # Evenly spaced points: every pose of the 6-6 platform is singular.
    robot = up.load("6ups_ppps", base_stagger=0.0, platform_stagger=0.0)
    q = random_poses(robot, up.VARIANTS["6ups_ppps"].home, np.random.default_rng(3), 6)
    result = sweep(robot, q, kernel=kernel, full=True)
    assert result.singular.all() and not result.valid.any()
    assert np.isnan(result.tsm_C_diag).all() and np.isnan(result.kcm_C_trace).all()
    assert result.full is not None and np.isnan(result.full["kcm_C"]).all()
    assert np.isfinite(result.sigma_min).all()
    assert (result.sigma_min <= 1e-9 * result.sigma_min * result.condition).all()
    for qi, smin in zip(q, result.sigma_min):
        with pytest.raises(up.SingularConfigurationError) as info:
            up.stiffness_models(robot, qi)
        assert info.value.sigma_min <= info.value.threshold
        assert abs(smin) <= 1e-9 * info.value.sigma_max


def test_kernels_agree_on_many_poses(robots: dict[str, up.Robot]) -> None:
    if _NO_NUMBA:
        pytest.skip("no numba")
    for name in VARIANT_NAMES:
        robot = robots[name]
        q = random_poses(robot, up.VARIANTS[name].home, np.random.default_rng(1), 3000)
        a = sweep(robot, q, kernel="numpy", full=True, chunk_size=700).as_arrays()
        b = sweep(robot, q, kernel="numba", full=True).as_arrays()
        assert a.keys() == b.keys()
        for key in a:
            if a[key].dtype == bool:
                np.testing.assert_array_equal(a[key], b[key])
            else:
                scale = np.nanmax(np.abs(a[key]))
                np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-11 * scale, err_msg=key)


def test_result_shapes_keys_and_labels(robots: dict[str, up.Robot]) -> None:
    robot = robots["5ups_pppu"]
    q = random_poses(robot, up.VARIANTS["5ups_pppu"].home, np.random.default_rng(2), 7)
    result = sweep(robot, q, kernel="numpy")
    arrays = result.as_arrays()
    assert tuple(arrays) == ARRAY_KEYS + MASK_KEYS
    n, m = robot.n, robot.m
    shapes = {"q": (7, n), "leg_lengths": (7, m), "tsm_C_diag": (7, n), "kcm_C_diag": (7, 6),
              "dsm_C_diag": (7, n)}
    for key in ARRAY_KEYS:
        assert arrays[key].shape == shapes.get(key, (7,)), key
    assert result.kcm_axes == up.TWIST_AXES
    assert result.passive_joints == robot.passive_joints
    assert len(result) == 7
    full = sweep(robot, q, kernel="numpy", full=True).as_arrays()
    assert tuple(full) == ARRAY_KEYS + MASK_KEYS + FULL_KEYS
    assert full["kcm_C"].shape == (7, 6, 6) and full["tsm_K"].shape == (7, n, n)
    assert sweep(robot, np.empty((0, n)), kernel="numpy").q.shape == (0, n)


def test_bad_inputs_raise_with_the_data(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    with pytest.raises(up.ConfigurationError):
        sweep(robot, np.zeros((4, 2)))
    q = np.tile(up.VARIANTS["3ups_pu"].home, (5, 1))
    q[3, 1] = np.nan
    with pytest.raises(up.ConfigurationError, match="pose 3"):
        sweep(robot, q)
    with pytest.raises(up.UnknownNameError, match="numpy"):
        sweep(robot, q[:2], kernel="fortran")
    with pytest.raises(up.ParameterError):
        sweep(robot, q[:2], k=-1.0)
    with pytest.raises(up.ParameterError):
        sweep(robot, q[:2], chunk_size=0)


def test_chunking_does_not_change_results(robots: dict[str, up.Robot]) -> None:
    robot = robots["4ups_pu"]
    q = random_poses(robot, up.VARIANTS["4ups_pu"].home, np.random.default_rng(4), 1000)
    one = sweep(robot, q, kernel="numpy", chunk_size=1000).as_arrays()
    many = sweep(robot, q, kernel="numpy", chunk_size=97).as_arrays()
    for key in one:
        np.testing.assert_array_equal(one[key], many[key])


def test_progress_is_reported_per_chunk(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    q = np.tile(up.VARIANTS["3ups_pu"].home, (250, 1))
    calls: list[tuple[int, int]] = []
    sweep(robot, q, kernel="numpy", chunk_size=100, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(100, 250), (200, 250), (250, 250)]


def test_working_memory_is_bounded(robots: dict[str, up.Robot]) -> None:
    robot = robots["6ups_ppps"]
    home = up.VARIANTS["6ups_ppps"].home
    excess = []
    for count in (20_000, 60_000):
        q = random_poses(robot, home, np.random.default_rng(6), count)
        tracemalloc.start()
        result = sweep(robot, q, kernel="numpy", full=True)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        kept = sum(a.nbytes for a in result.as_arrays().values()) + 2 * result.sigma_min.nbytes
        excess.append(peak - kept)
    assert max(excess) < 200e6, excess
    assert excess[1] < 1.5 * excess[0] + 20e6, excess  # does not grow with N


@pytest.mark.parametrize("kernel", KERNELS)
def test_large_angles_outside_the_limits_are_computed_right(
    robots: dict[str, up.Robot], kernel: str
) -> None:
    # The numba kernel's own sin/cos: Cody-Waite reduction, libm beyond 1e5 rad.
    robot = robots["4ups_ps"]
    home = np.array(up.VARIANTS["4ups_ps"].home)
    turns = np.array([0.0, 2 * np.pi, -6 * np.pi, 2e3 * np.pi, 2e5 * np.pi])
    q = np.tile(home, (len(turns), 1))
    q[:, 3] += turns  # rz: the same pose up to rounding of the angle
    result = sweep(robot, q, kernel=kernel, limits=False)
    assert result.outside_joint_limits[1:].all() and result.valid.all()
    for key in ("kcm_C_diag", "tsm_C_trace", "sigma_min"):
        values = getattr(result, key)
        np.testing.assert_allclose(values, np.broadcast_to(values[0], values.shape), rtol=1e-9)


def test_auto_falls_back_to_numpy_without_numba(
    robots: dict[str, up.Robot], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    from upspu_pin.batch import kernels

    monkeypatch.setitem(sys.modules, "numba", None)  # import numba -> ImportError
    monkeypatch.delitem(sys.modules, "upspu_pin.batch.kernel_numba", raising=False)
    # The package, not up.sweep (the function that shadows it once exported).
    monkeypatch.delattr(sys.modules["upspu_pin.batch"], "kernel_numba", raising=False)
    assert not kernels.numba_available()
    robot = robots["3ups_pu"]
    q = np.array([up.VARIANTS["3ups_pu"].home])
    assert sweep(robot, q).kernel == "numpy"
    with pytest.raises(up.UpspuError, match=r"upspu-pin\[fast\]") as info:
        sweep(robot, q, kernel="numba")
    assert isinstance(info.value, ImportError)
