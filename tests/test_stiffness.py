"""Properties of the paper's three models, on every variant and at random geometries."""

from __future__ import annotations

import numpy as np
import pytest

import upspu_pin as up
from conftest import random_geometry, random_poses


def _assert_spd(K: np.ndarray) -> None:
    assert np.abs(K - K.T).max() <= 1e-12 * np.abs(K).max()
    assert np.linalg.eigvalsh(K).min() > 0


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_model_identities(name: str, robots: dict[str, up.Robot]) -> None:
    robot, rng = robots[name], np.random.default_rng(20)
    eye = np.eye(robot.n)
    for q in random_poses(robot, up.VARIANTS[name].home, rng, 8):
        models = up.stiffness_models(robot, q, k=1000.0, c=1e-3)
        tsm, kcm, dsm = models.tsm, models.kcm, models.dsm
        for joint_model in (tsm, dsm):
            _assert_spd(joint_model.K)
            _assert_spd(joint_model.C)
            assert np.abs(joint_model.C @ joint_model.K - eye).max() <= 1e-9
        Js = up.platform_jacobian(robot, q).Js
        assert np.abs(kcm.C - Js @ tsm.C @ Js.T).max() <= 1e-12 * np.abs(kcm.C).max()
        assert np.linalg.eigvalsh(kcm.C).min() >= -1e-14 * np.abs(kcm.C).max()
        assert np.linalg.matrix_rank(kcm.C, tol=1e-12 * np.abs(kcm.C).max()) == robot.n
        assert np.abs(dsm.K * (models.sigma @ models.sigma) - tsm.K).max() <= 1e-12 * np.abs(tsm.K).max()


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_fast_path_equals_the_literal_equations(name: str, robots: dict[str, up.Robot]) -> None:
    robot, rng = robots[name], np.random.default_rng(21)
    for q in random_poses(robot, up.VARIANTS[name].home, rng, 5):
        fast = up.stiffness_models(robot, q, k=1500.0, c=2e-3)
        tsm = up.traditional_stiffness(robot, q, k=1500.0)
        kcm = up.kinetostatic_compliance(robot, q, c=2e-3)
        dsm = up.dexterous_stiffness(robot, q, k=1500.0)
        for a, b in ((fast.tsm.K, tsm.K), (fast.tsm.C, tsm.C), (fast.kcm.C, kcm.C),
                     (fast.dsm.K, dsm.K), (fast.dsm.C, dsm.C)):
            assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()


def test_per_actuator_stiffness_and_compliance(robots: dict[str, up.Robot]) -> None:
    robot = robots["4ups_pu"]
    q = up.VARIANTS["4ups_pu"].home
    k = np.array([800.0, 1000.0, 1200.0, 900.0])
    fast = up.stiffness_models(robot, q, k=k, c=1 / k)
    J = up.parallel_jacobians(robot, q).J_rigid
    K = J.T @ np.diag(k) @ J
    assert np.abs(fast.tsm.K - K).max() <= 1e-12 * np.abs(K).max()
    assert np.abs(up.kinetostatic_compliance(robot, q, c=1 / k).C - fast.kcm.C).max() <= 1e-15
    Js = up.platform_jacobian(robot, q).Js
    assert np.abs(fast.kcm.C - Js @ np.linalg.inv(K) @ Js.T).max() <= 1e-15


def test_redundant_kcm_is_the_compatible_virtual_work_solution(robots: dict[str, up.Robot]) -> None:
    """m > n: the KCM deflection under a wrench equals the spring-network solution."""
    robot = robots["4ups_pu"]
    q = np.array([0.7, 0.12, -0.05])
    c = np.array([1e-3, 2e-3, 1.5e-3, 0.5e-3])
    kcm = up.kinetostatic_compliance(robot, q, c=c)
    J = up.parallel_jacobians(robot, q).J_rigid
    Js = up.platform_jacobian(robot, q).Js
    w = np.array([3.0, -2.0, 10.0, 0.5, -0.7, 0.2])
    # equilibrium J^T tau = Js^T w with tau = C^-1 J dtheta (compatible deflections)
    dtheta = np.linalg.solve(J.T @ np.diag(1 / c) @ J, Js.T @ w)
    assert kcm.C @ w == pytest.approx(Js @ dtheta, abs=1e-14)


@pytest.mark.slow
def test_stiffness_at_random_geometries() -> None:
    rng = np.random.default_rng(22)
    for _ in range(3):
        robot = up.load("3ups_pu", **random_geometry(rng))
        for q in random_poses(robot, (0.66, 0.17, 0.0), rng, 4):
            models = up.stiffness_models(robot, q)
            assert np.abs(models.tsm.C @ models.tsm.K - np.eye(3)).max() <= 1e-9
            assert np.abs(models.kcm.C - up.kinetostatic_compliance(robot, q).C).max() <= 1e-15


def test_kcm_paper_order_is_a_permutation(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    ours = up.kinetostatic_compliance(robot, (0.66, 0.17, 0.0))
    paper = up.kinetostatic_compliance(robot, (0.66, 0.17, 0.0), order="paper")
    assert paper.axes == ("theta_y", "theta_x", "theta_z", "x", "y", "z")
    index = [ours.axes.index(a) for a in paper.axes]
    assert (ours.C[np.ix_(index, index)] == paper.C).all()
    with pytest.raises(up.UnknownNameError) as info:
        up.kinetostatic_compliance(robot, (0.66, 0.17, 0.0), order="zyx")
    assert "pinocchio" in info.value.choices


def test_kcm_is_zero_in_the_constrained_directions(robots: dict[str, up.Robot]) -> None:
    """PU: the platform centre cannot move in x or y; no rotation independent of theta2, theta3."""
    kcm = up.kinetostatic_compliance(robots["3ups_pu"], (0.66, 0.17, 0.0))
    assert np.abs(kcm.C[:2]).max() == 0.0


def test_singular_pose_raises_with_sigma_min() -> None:
    """Evenly spaced six legs on a PPPS leg: the leg lines lie on one regulus."""
    robot = up.load("6ups_ppps", base_stagger=0.0, platform_stagger=0.0)
    with pytest.raises(up.SingularConfigurationError) as info:
        up.stiffness_models(robot, up.VARIANTS["6ups_ppps"].home)
    assert info.value.sigma_min < 1e-9 * info.value.sigma_max
    for f in (up.traditional_stiffness, up.kinetostatic_compliance, up.dexterous_stiffness):
        with pytest.raises(up.SingularConfigurationError):
            f(robot, up.VARIANTS["6ups_ppps"].home)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan"), float("inf"), [1.0, 2.0]])
def test_bad_actuator_values_are_refused(bad: object, robots: dict[str, up.Robot]) -> None:
    with pytest.raises(up.ParameterError) as info:
        up.stiffness_models(robots["3ups_pu"], (0.66, 0.17, 0.0), k=bad)  # type: ignore[arg-type]
    assert info.value.name == "k"


def test_results_carry_axes_and_units(robots: dict[str, up.Robot]) -> None:
    models = up.stiffness_models(robots["3ups_pu"], (0.66, 0.17, 0.0))
    assert models.tsm.axes == ("passive_pz", "passive_rx", "passive_ry")
    assert models.tsm.units == ("m", "rad", "rad")
    assert models.kcm.axes == up.TWIST_AXES and models.kcm.frame == up.CARTESIAN_FRAME
    assert models.tsm.compliance_sum == pytest.approx(np.trace(models.tsm.C))
    assert models.condition == pytest.approx(models.sigma[0] / models.sigma[-1])
