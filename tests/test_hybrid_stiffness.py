"""Tool-tip stiffness against the nonlinear statics of the whole hybrid chain.

References computed here from the public API alone: leg lengths from
``up.inverse_kinematics`` and the tool tip from ``tool_pose`` give the
potential energy U(x); its finite-difference gradient and Hessian check the
statics' residual and tangent, and the equilibrium under small loads checks
the linear compliance.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.hybrid import (
    HybridRobot,
    hybrid_equilibrium,
    mount,
    tool_compliance,
    tool_congruence_stiffness,
    tool_jacobian,
    tool_pose,
)

K_LEGS = [1000.0, 1200.0, 900.0]
K_ARM = [20.0, 15.0]
Q = np.array([0.66, np.radians(10), 0.05])
ARM_Q = np.array([0.3, -0.5])


@pytest.fixture(scope="module")
def hybrid() -> HybridRobot:
    at = pin.SE3(pin.rpy.rpyToMatrix(np.pi / 2, 0.0, 0.3), np.array([0.0, 0.01, 0.03]))
    return mount(up.load("3ups_pu"), "asr_twodof", at=at, joint_stiffness=K_ARM)


def _energy(hybrid: HybridRobot, x: np.ndarray, x0: np.ndarray, force: np.ndarray) -> float:
    robot = hybrid.parallel
    rest = up.inverse_kinematics(robot, x0[:3]).leg_lengths
    stretch = up.inverse_kinematics(robot, x[:3]).leg_lengths - rest
    turn = x[3:] - x0[3:]
    tip = tool_pose(hybrid, x[:3], x[3:]).translation
    return float(0.5 * stretch @ (np.array(K_LEGS) * stretch) + 0.5 * turn @ (np.array(K_ARM) * turn)
                 - force @ tip)


def _fd_hessian(f, x: np.ndarray, h: float = 1e-5) -> np.ndarray:  # type: ignore[no-untyped-def]
    n = x.size
    H = np.zeros((n, n))
    E = np.eye(n) * h
    for i in range(n):
        for j in range(n):
            H[i, j] = (f(x + E[i] + E[j]) - f(x + E[i] - E[j])
                       - f(x - E[i] + E[j]) + f(x - E[i] - E[j])) / (4 * h * h)
    return (H + H.T) / 2


def test_kcm_route_equals_tsm_route(hybrid: HybridRobot) -> None:
    """Ad C_KCM Ad^T + J_a K_a^-1 J_a^T == J_T diag(C_TSM, 1/k_a) J_T^T."""
    rng = np.random.default_rng(5)
    for _ in range(5):
        q = Q + rng.uniform(-1, 1, 3) * [0.1, 0.2, 0.2]
        a = rng.uniform(-1.5, 1.5, 2)
        tc = tool_compliance(hybrid, q, a, k=K_LEGS)
        J = tool_jacobian(hybrid, q, a).J
        C_tsm = up.traditional_stiffness(hybrid.parallel, q, k=K_LEGS).C
        C_x = np.zeros((5, 5))
        C_x[:3, :3] = C_tsm
        C_x[3:, 3:] = np.diag(1 / np.array(K_ARM))
        np.testing.assert_allclose(tc.C, J @ C_x @ J.T, rtol=0, atol=1e-12 * np.abs(tc.C).max())
        assert np.linalg.matrix_rank(tc.C, tol=1e-10 * np.abs(tc.C).max()) == 5  # 5 axes: one rigid direction


@pytest.mark.parametrize("moment", [(0.0, 0.0, 0.0), (0.3, -0.2, 0.5)])
def test_small_load_deflection_matches_linear_compliance(
    hybrid: HybridRobot, moment: tuple[float, ...]
) -> None:
    """To 1e-6 relative at a small load; the gap grows with the load (it is the nonlinearity)."""
    tc = tool_compliance(hybrid, Q, ARM_Q, k=K_LEGS)
    wrench = np.concatenate([[1.0, -2.0, 1.5], moment])
    gaps = []
    for scale in (1e-6, 1e-5):
        eq = hybrid_equilibrium(hybrid, Q, ARM_Q, force=scale * wrench[:3], moment=scale * wrench[3:],
                                k=K_LEGS)
        linear = tc.C @ (scale * wrench)
        gaps.append(float(np.abs(eq.deflection - linear).max() / np.abs(linear).max()))
    assert gaps[0] < 1e-6
    assert 5 < gaps[1] / gaps[0] < 20


def test_statics_residual_is_the_energy_gradient(hybrid: HybridRobot) -> None:
    """At the equilibrium of a large force, the FD gradient of U vanishes."""
    force = np.array([20.0, -10.0, -30.0])
    eq = hybrid_equilibrium(hybrid, Q, ARM_Q, force=force, k=K_LEGS)
    assert np.abs(eq.deflection[:3]).max() > 0.01  # a large deflection: nonlinear for sure
    x0 = np.concatenate([Q, ARM_Q])
    h = 1e-6
    grad = np.array([(_energy(hybrid, eq.x_loaded + h * e, x0, force)
                      - _energy(hybrid, eq.x_loaded - h * e, x0, force)) / (2 * h) for e in np.eye(5)])
    assert np.abs(grad).max() < 1e-6 * np.abs(force).max()
    shifted = eq.x_loaded + np.array([0.0, 0.0, 0.0, 0.01, 0.0])
    g_off = (_energy(hybrid, shifted + h * np.eye(5)[3], x0, force)
             - _energy(hybrid, shifted - h * np.eye(5)[3], x0, force)) / (2 * h)
    assert abs(g_off) > 1e-3  # the check can see a non-equilibrium


def test_cct_and_tangent_equal_the_energy_hessian(hybrid: HybridRobot) -> None:
    force = np.array([20.0, -10.0, -30.0])
    eq = hybrid_equilibrium(hybrid, Q, ARM_Q, force=force, k=K_LEGS)
    x0 = np.concatenate([Q, ARM_Q])
    H = _fd_hessian(lambda x: _energy(hybrid, x, x0, force), eq.x_loaded)
    cct = tool_congruence_stiffness(hybrid, eq.x_loaded[:3], eq.x_loaded[3:], force=force, k=K_LEGS)
    scale = np.abs(H).max()
    np.testing.assert_allclose(eq.K_tangent, H, atol=1e-5 * scale)
    np.testing.assert_allclose(cct.K, H, atol=1e-5 * scale)
    np.testing.assert_allclose(cct.actuator_forces, eq.actuator_forces, rtol=1e-8)
    unloaded = tool_compliance(hybrid, Q, ARM_Q, k=K_LEGS).K
    assert np.abs(cct.K - unloaded).max() > 1e-3 * scale  # the load changes the stiffness


def test_cct_at_zero_load_is_the_linear_model(hybrid: HybridRobot) -> None:
    cct = tool_congruence_stiffness(hybrid, Q, ARM_Q, k=K_LEGS)
    tc = tool_compliance(hybrid, Q, ARM_Q, k=K_LEGS)
    np.testing.assert_allclose(cct.K, tc.K, rtol=1e-12, atol=1e-12 * np.abs(tc.K).max())
    np.testing.assert_allclose(cct.C_cartesian, tc.C, atol=1e-12 * np.abs(tc.C).max())


def test_flexible_links_are_the_legs_series_stiffness(hybrid: HybridRobot) -> None:
    """VJM links: the rigid-link model with k_eff, and the statics with springs k_eff agree."""
    links = up.LinkStiffness(E=70e9, diameter=0.004)
    stiff = (1e4 * np.array(K_LEGS)).tolist()  # 1e7 N/m: then thin links matter
    flexible = tool_compliance(hybrid, Q, ARM_Q, k=stiff, links=links)
    assert (flexible.effective_k < 0.5 * np.array(stiff)).all()
    series = tool_compliance(hybrid, Q, ARM_Q, k=flexible.effective_k.tolist())
    np.testing.assert_allclose(flexible.C, series.C, rtol=0, atol=1e-10 * np.abs(series.C).max())
    wrench = 1e-6 * np.array([1.0, -2.0, 1.5, 0.0, 0.0, 0.0])
    eq = hybrid_equilibrium(hybrid, Q, ARM_Q, force=wrench[:3], k=flexible.effective_k.tolist())
    linear = flexible.C @ wrench
    assert np.abs(eq.deflection - linear).max() < 1e-6 * np.abs(linear).max()
    rigid = tool_compliance(hybrid, Q, ARM_Q, k=stiff)
    assert np.abs(flexible.C - rigid.C).max() > 1e-3 * np.abs(rigid.C).max()


@pytest.mark.parametrize("name", ["ur5", "panda", "z1"])
def test_six_and_seven_axis_arms_match_the_statics(name: str) -> None:
    """Redundant machines (9, 10 coordinates): full-rank tool compliance, same check."""
    hybrid = mount(up.load("3ups_pu"), name, at=(0, 0, -0.02, np.pi, 0, 0), joint_stiffness=60.0)
    q = np.array([0.7, 0.1, -0.05])
    arm_q = np.clip(np.random.default_rng(1).uniform(-0.5, 0.5, hybrid.n_arm),
                    hybrid.arm_lower + 0.05, hybrid.arm_upper - 0.05)
    tc = tool_compliance(hybrid, q, arm_q)
    assert np.linalg.matrix_rank(tc.C) == 6
    w = 1e-6 * np.array([1.0, -2.0, 1.5, 0.3, -0.2, 0.5])
    eq = hybrid_equilibrium(hybrid, q, arm_q, force=w[:3], moment=w[3:])
    assert np.abs(eq.deflection - tc.C @ w).max() < 1e-6 * np.abs(tc.C @ w).max()


def test_a_tool_load_that_buckles_the_arm_is_refused_with_its_eigenvalue(hybrid: HybridRobot) -> None:
    """The tool-tip CCT under a load its joints cannot hold: LoadCapacityError, not an indefinite K."""
    small = tool_congruence_stiffness(hybrid, Q, ARM_Q, force=[0.0, 0.0, -1.0], k=K_LEGS)
    assert np.linalg.eigvalsh(small.K + small.K.T)[0] > 0  # the control: a small load is carried
    with pytest.raises(up.LoadCapacityError) as info:
        tool_congruence_stiffness(hybrid, Q, ARM_Q, force=[0.0, 0.0, -1e3], k=K_LEGS)
    assert info.value.reason == "unstable" and info.value.value < 0
    assert f"{info.value.value:g}" in str(info.value)
