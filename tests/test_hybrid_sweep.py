"""Hybrid sweeps against the per-pose route, pose by pose; masks against the per-pose errors."""

from __future__ import annotations

import math

import numpy as np
import pytest

import upspu_pin as up
import upspu_pin.hybrid as hy
from upspu_pin.hybrid.sweep import hybrid_grid, hybrid_sweep

AT = (0.0, -0.18, 0.0, -math.pi / 2, math.pi / 2, 0.0)
K = [1e5, 1.2e5, 0.9e5]
FORCE = (2.0, 0.0, -10.0)


@pytest.fixture(scope="module")
def hybrid() -> hy.HybridRobot:
    return hy.mount(up.load("3ups_pu"), "asr_twodof", at=AT, joint_stiffness=[30.0, 20.0])


@pytest.fixture(scope="module")
def poses(hybrid: hy.HybridRobot) -> tuple[np.ndarray, np.ndarray]:
    """Random poses, most valid, plus one of each invalid kind."""
    rng = np.random.default_rng(14)
    qp = np.array([0.66, math.radians(10), 0.0]) + rng.uniform(-1, 1, (30, 3)) * [0.15, 0.3, 0.3]
    qa = rng.uniform(-1.5, 1.5, (30, 2))
    # arm limits; passive limits; a stroke; passive limits and arm limits; a stroke and arm limits
    bad_p = [[0.66, 0.17, 0.0], [0.05, 0.0, 0.0], [1.49, 0.0, 0.0], [0.05, 0.17, 0.0], [0.1, -1.0472, 0.9599]]
    bad_a = [[0.0, 3.3], [0.0, 0.0], [0.0, 0.0], [-3.2, 0.0], [0.0, 3.3]]
    return np.vstack([qp, bad_p]), np.vstack([qa, bad_a])


PARALLEL_MASKS = ("outside_joint_limits", "outside_strokes", "outside_u_limits", "singular")


def _expected_masks(hybrid: hy.HybridRobot, qp: np.ndarray, qa: np.ndarray) -> dict[str, np.ndarray]:
    """The reference masks: the parallel module's batch route (first failing part), the arm's limits."""
    batch = up.sweep(hybrid.parallel, qp)
    out, seen = {}, np.zeros(len(qp), dtype=bool)
    for key in PARALLEL_MASKS:  # the validity rule's order
        out[key] = getattr(batch, key) & ~seen
        seen |= out[key]
    out["outside_arm_limits"] = ((qa < hybrid.arm_lower) | (qa > hybrid.arm_upper)).any(axis=1)
    return out


def test_sweep_equals_the_per_pose_route(hybrid: hy.HybridRobot,
                                         poses: tuple[np.ndarray, np.ndarray]) -> None:
    qp, qa = poses
    result = hybrid_sweep(hybrid, qp, qa, k=K, force=FORCE, full=True)
    assert len(result) == len(qp) and result.coordinates == hybrid.coordinates
    assert 20 <= int(result.valid.sum()) < len(qp)
    expected = _expected_masks(hybrid, qp, qa)
    for key, mask in expected.items():
        np.testing.assert_array_equal(getattr(result, key), mask, err_msg=key)
        assert mask.any() or key in ("outside_u_limits", "singular"), key  # the poses exercise it
    np.testing.assert_array_equal(result.valid, ~np.any(list(expected.values()), axis=0))
    for i in range(len(qp)):
        if not result.valid[i]:
            assert np.isnan(result.C_diag[i]).all() and np.isnan(result.tool_position[i]).all()
            continue
        tc = hy.tool_compliance(hybrid, qp[i], qa[i], k=K)
        np.testing.assert_array_equal(result.C[i], tc.C)
        np.testing.assert_array_equal(result.C_diag[i], np.diag(tc.C))
        np.testing.assert_array_equal(result.C_arm_diag[i], np.diag(tc.C_arm))
        np.testing.assert_array_equal(result.C_parallel_diag[i], np.diag(tc.C_parallel))
        assert result.C_trace_linear[i] == pytest.approx(np.trace(tc.C[:3, :3]), rel=1e-14)
        # the tool tip from the other route: inverse kinematics, then Pinocchio's frame placement
        np.testing.assert_allclose(result.tool_position[i], hy.tool_pose(hybrid, qp[i], qa[i]).translation,
                                   rtol=0, atol=1e-14)
        ref = hy.compare_with_arm_alone(hybrid, qp[i], qa[i], force=FORCE, k=K)
        assert result.stiffness_ratio is not None
        assert result.stiffness_ratio[i] == ref.stiffness_ratio


def test_no_load_no_ratio(hybrid: hy.HybridRobot, poses: tuple[np.ndarray, np.ndarray]) -> None:
    result = hybrid_sweep(hybrid, *poses, k=K)
    assert result.stiffness_ratio is None and result.C is None


def test_threads_give_the_serial_answer(hybrid: hy.HybridRobot, poses: tuple[np.ndarray, np.ndarray]) -> None:
    serial = hybrid_sweep(hybrid, *poses, k=K, force=FORCE)
    threaded = hybrid_sweep(hybrid, *poses, k=K, force=FORCE, workers=3)
    for key, value in serial.as_arrays().items():
        np.testing.assert_array_equal(threaded.as_arrays()[key], value, err_msg=key)
    assert threaded.workers == 3


def test_grid_is_every_combination_first_axis_slowest(hybrid: hy.HybridRobot) -> None:
    values = {"passive_pz": [0.6, 0.7], "passive_rx": [0.1], "passive_ry": [0.0, 0.05, 0.1],
              "J1": [0.2, 0.3], "J2": [0.5]}
    qp, qa = hybrid_grid(hybrid, values)
    assert qp.shape == (12, 3) and qa.shape == (12, 2)
    assert qp[0].tolist() == [0.6, 0.1, 0.0] and qa[0].tolist() == [0.2, 0.5]
    assert qa[1].tolist() == [0.3, 0.5] and qp[2].tolist() == [0.6, 0.1, 0.05]
    assert qp[6, 0] == 0.7 and len({tuple(r) for r in np.hstack([qp, qa])}) == 12


def test_grid_errors(hybrid: hy.HybridRobot) -> None:
    full = {"passive_pz": [0.6], "passive_rx": [0.1], "passive_ry": [0.0], "J1": [0.2], "J2": [0.5]}
    with pytest.raises(up.UnknownNameError, match="J3"):
        hybrid_grid(hybrid, full | {"J3": [0.0]})
    with pytest.raises(up.ParameterError, match="J2"):
        hybrid_grid(hybrid, {k: v for k, v in full.items() if k != "J2"})
    with pytest.raises(up.ParameterError, match="the limit is 4"):
        hybrid_grid(hybrid, full | {"J1": np.linspace(0, 1, 5)}, max_poses=4)


@pytest.mark.parametrize(("args", "kwargs", "error"), [
    (([[0.66, 0.17, 0.0]], [[0.0, 0.0], [0.0, 0.0]]), {}, up.ConfigurationError),
    (([[0.66, 0.17]], [[0.0, 0.0]]), {}, up.ConfigurationError),
    (([[0.66, 0.17, float("nan")]], [[0.0, 0.0]]), {}, up.ConfigurationError),
    (([[0.66, 0.17, 0.0]], [[0.0, 0.0]]), {"workers": 0}, up.ParameterError),
    (([[0.66, 0.17, 0.0]], [[0.0, 0.0]]), {"force": (0, 0, float("nan"))}, up.ParameterError),
])
def test_bad_sweep_inputs(hybrid: hy.HybridRobot, args: tuple, kwargs: dict, error: type) -> None:  # type: ignore[type-arg]
    with pytest.raises(error):
        hybrid_sweep(hybrid, *args, **kwargs)
