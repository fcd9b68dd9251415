"""The tool-tip Jacobian and its derivative against finite differences of the tool pose."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.hybrid import HybridRobot, mount, tool_jacobian, tool_pose
from upspu_pin.hybrid.kinematics import tool_kinematics

HOME = np.array([0.66, np.radians(10), 0.0])
STEP = 1e-6


def _hybrid(name: str) -> HybridRobot:
    robot = up.load("3ups_pu")
    at = pin.SE3(pin.rpy.rpyToMatrix(np.pi / 2, 0.1, 0.2), np.array([0.01, 0.0, 0.03]))
    return mount(robot, name, at=at, joint_stiffness=20.0)


def _poses(hybrid: HybridRobot, seed: int, count: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    spread = np.array([0.1, np.radians(12), np.radians(12)])
    middle = (hybrid.arm_lower + hybrid.arm_upper) / 2
    half = np.minimum((hybrid.arm_upper - hybrid.arm_lower) / 2, 1.2) * 0.8
    return [np.concatenate([HOME + rng.uniform(-1, 1, 3) * spread,
                            middle + rng.uniform(-1, 1, hybrid.n_arm) * half]) for _ in range(count)]


def _fd_jacobian(hybrid: HybridRobot, x: np.ndarray) -> np.ndarray:
    """Central differences of the tool placement: [dT/dx; log3(R(x+h) R(x-h)^T) / 2h]."""
    n_p = hybrid.parallel.n
    J = np.zeros((6, hybrid.n))
    for i in range(hybrid.n):
        up_, down = x.copy(), x.copy()
        up_[i] += STEP
        down[i] -= STEP
        a, b = tool_pose(hybrid, up_[:n_p], up_[n_p:]), tool_pose(hybrid, down[:n_p], down[n_p:])
        J[:3, i] = (a.translation - b.translation) / (2 * STEP)
        J[3:, i] = pin.log3(a.rotation @ b.rotation.T) / (2 * STEP)
    return J


@pytest.mark.parametrize("name", ["asr_twodof", "ur5"])
def test_tool_jacobian_matches_finite_differences(name: str) -> None:
    hybrid = _hybrid(name)
    for x in _poses(hybrid, seed=11, count=4):
        n_p = hybrid.parallel.n
        jac = tool_jacobian(hybrid, x[:n_p], x[n_p:])
        assert jac.J.shape == (6, hybrid.n)
        assert jac.coordinates == hybrid.coordinates
        np.testing.assert_allclose(jac.J, _fd_jacobian(hybrid, x), atol=1e-8)
        np.testing.assert_allclose(jac.tool_position, tool_pose(hybrid, x[:n_p], x[n_p:]).translation,
                                   atol=1e-15)


@pytest.mark.parametrize("name", ["asr_twodof", "ur5"])
def test_tool_jacobian_derivative_matches_finite_differences(name: str) -> None:
    hybrid = _hybrid(name)
    for x in _poses(hybrid, seed=12, count=3):
        kin = tool_kinematics(hybrid, x)
        fd = np.zeros_like(kin.J_dx)
        for b in range(hybrid.n):
            up_, down = x.copy(), x.copy()
            up_[b] += STEP
            down[b] -= STEP
            fd[:, :, b] = (tool_kinematics(hybrid, up_, hessians=False).J
                           - tool_kinematics(hybrid, down, hessians=False).J) / (2 * STEP)
        np.testing.assert_allclose(kin.J_dx, fd, atol=1e-8)
        assert np.abs(fd).max() > 0.1  # not trivially zero


def test_platform_columns_are_the_lever_on_js() -> None:
    """Passive columns = Ad(T - P) J_s: the tool rides the platform."""
    hybrid = _hybrid("asr_twodof")
    x = _poses(hybrid, seed=13, count=1)[0]
    jac = tool_jacobian(hybrid, x[:3], x[3:])
    Js = up.platform_jacobian(hybrid.parallel, x[:3]).Js
    r = jac.tool_position - jac.platform_position
    expected = np.vstack([Js[:3] + np.cross(Js[3:].T, r).T, Js[3:]])  # v_T = v_P + omega x r
    np.testing.assert_allclose(jac.J_passive, expected, atol=1e-14)
