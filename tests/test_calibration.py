"""Calibration (upspu_pin.accuracy): sensitivities, recovery, coverage, identifiability, hybrid, redundant."""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.accuracy.identification import identification_model, predict
from upspu_pin.hybrid import mount

HOME = [0.66, math.radians(10), 0.0]
TRUE_K = np.array([820.0, 1000.0, 1270.0])
SIGMA = (1e-6, 1e-5)
POSES = [[z, t2, t3] for z in (0.55, 0.72) for t2 in (-0.2, 0.2) for t3 in (-0.15, 0.15)]
LOADS = [[0, 0, -40.0, 0, 0, 0], [0, 0, 0, 1.0, 0, 0], [0, 0, 0, 0, 1.0, 0]]


def synthetic(machine, poses, loads, *, fit=("k",), truth, passive=None, k=None, columns=6):
    """A table of noise-free measurements of the 'true' machine, and the table's candidates."""
    pose = [p for p in poses for _ in loads]
    wrench = [w for _ in poses for w in loads]
    model = identification_model(machine, fit=fit, k=truth if k is None else k, passive=passive)
    candidates = up.measurement_table(machine, pose=pose, wrench=wrench)
    d = predict(
        model, candidates, np.asarray(truth if fit == ("k",) else model.parameters.start)
    ).displacement
    d[:, columns:] = np.nan
    return up.measurement_table(machine, pose=pose, wrench=wrench, displacement=d)


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


@pytest.fixture(scope="module")
def exact(robot: up.Robot) -> up.Measurements:
    return synthetic(robot, POSES, LOADS, truth=TRUE_K)


@pytest.mark.parametrize("case", ["rigid", "compliant", "hybrid"])
def test_sensitivities_match_finite_differences(robot: up.Robot, case: str) -> None:
    rows = [[0.66, 0.17, 0.0], [0.6, -0.1, 0.2]]
    wrench = [[1, 2, -30, 0.4, 0, 0.05], [0, 0, -20, 0, 0.3, 0]]
    if case == "hybrid":
        machine = mount(robot, "asr_twodof", joint_stiffness=[100.0, 200.0])
        rows = [[*r, 0.1, 0.2] for r in rows]
        wrench = [[1, 2, -3, 0.1, 0, 0.05], [0, 0, -2, 0, 0.03, 0]]
        model = identification_model(machine, fit=("k", "joint_stiffness"), k=[900, 1000, 1100])
    else:
        machine = robot
        passive = up.PassiveLegStiffness(2e3, 50.0) if case == "compliant" else None
        fit = ("k", "lateral", "torsion") if passive else ("k",)
        model = identification_model(robot, fit=fit, k=[900, 1000, 1100], passive=passive)
    table = up.measurement_table(machine, pose=rows, wrench=wrench)
    theta = np.array(model.parameters.start)
    exact_s = predict(model, table, theta).sensitivity
    for c in range(theta.size):
        h = theta[c] * 1e-6
        up_, down = theta.copy(), theta.copy()
        up_[c] += h
        down[c] -= h
        fd = (predict(model, table, up_).displacement - predict(model, table, down).displacement) / (2 * h)
        scale = np.abs(fd).max()
        assert scale > 0
        assert np.abs(fd - exact_s[:, :, c]).max() <= 1e-6 * scale, model.parameters.names[c]


@pytest.mark.slow
def test_noise_free_data_recover_unequal_k_to_1e8(robot: up.Robot, exact: up.Measurements) -> None:
    cal = up.calibrate(robot, exact, sigma=SIGMA)  # start: 1000 N/m for every leg
    assert np.abs(cal.value / TRUE_K - 1).max() <= 1e-8
    assert cal.chi2 < 1e-10
    assert cal.identifiability.identifiable
    np.testing.assert_allclose(cal.k, cal.value)


def test_large_deflections_are_not_biased(robot: up.Robot) -> None:
    # 150 N on ~1000 N/m legs: a deflection of over 5 cm at z = 0.55 m, far outside the linear range
    table = synthetic(robot, POSES[:4], [[0, 0, -150.0, 0, 0, 0], [0, 0, 0, 1.0, 0, 0]], truth=TRUE_K)
    assert np.abs(table.displacement[:, 2]).max() > 0.05
    cal = up.calibrate(robot, table, sigma=SIGMA)
    assert np.abs(cal.value / TRUE_K - 1).max() <= 1e-8


@pytest.mark.slow
def test_the_passive_legs_springs_and_k_together(robot: up.Robot) -> None:
    truth = up.PassiveLegStiffness(3e3, 80.0)
    loads = [*LOADS, [15.0, 0, 0, 0, 0, 0], [0, 15.0, 0, 0, 0, 0], [0, 0, 0, 0, 0, 1.0]]
    model = identification_model(robot, fit=("k", "lateral", "torsion"), k=TRUE_K, passive=truth)
    pose = [p for p in POSES[:4] for _ in loads]
    wrench = [w for _ in POSES[:4] for w in loads]
    cand = up.measurement_table(robot, pose=pose, wrench=wrench)
    d = predict(model, cand, model.parameters.start).displacement
    table = up.measurement_table(robot, pose=pose, wrench=wrench, displacement=d)
    cal = up.calibrate(
        robot, table, fit=("k", "lateral", "torsion"), passive=up.PassiveLegStiffness(2e3, 50.0), sigma=SIGMA
    )
    assert np.abs(cal.value / np.array([*TRUE_K, 3e3, 80.0]) - 1).max() <= 1e-8
    assert cal.passive == up.PassiveLegStiffness(cal.value[3], cal.value[4])
    assert cal.model_options["passive"] == cal.passive


def _coverage(
    robot: up.Robot, exact: up.Measurements, trials: int, *, start: object = 1000.0
) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(2024)
    noise = np.array([SIGMA[0]] * 3 + [SIGMA[1]] * 3)
    covered = np.zeros((trials, 3), bool)
    mahalanobis = np.zeros(trials)
    for t in range(trials):
        table = exact.with_displacement(
            exact.displacement + rng.normal(size=exact.displacement.shape) * noise
        )
        cal = up.calibrate(robot, table, sigma=SIGMA, k=start)
        covered[t] = (cal.interval[:, 0] <= TRUE_K) & (cal.interval[:, 1] >= TRUE_K)
        e = cal.value - TRUE_K
        mahalanobis[t] = e @ np.linalg.solve(cal.covariance, e)
    return covered, mahalanobis


@pytest.mark.slow
def test_intervals_cover_the_truth_quick(robot: up.Robot, exact: up.Measurements) -> None:
    # The same estimator as the 500-trial test, started at the truth (fewer iterations, same minimum).
    # 60 trials x 3 parameters: a 95 % interval covers 171 of 180 on average (binomial sd 2.9);
    # all 180 (probability 1e-4) would mean intervals too wide, below 88 % too narrow.
    covered, d2 = _coverage(robot, exact.rows(range(0, exact.size, 4)), 60, start=TRUE_K.tolist())
    assert 0.88 <= covered.mean() < 1.0
    # and the covariance itself: the sum of 60 chi2(3) has mean 180 and sd 19
    assert 180 - 4 * 19 < d2.sum() < 180 + 4 * 19


@pytest.mark.slow
def test_intervals_cover_the_truth_in_500_trials(robot: up.Robot, exact: up.Measurements) -> None:
    covered, _ = _coverage(robot, exact.rows(range(0, exact.size, 2)), 500)
    for c in range(3):
        assert 0.93 <= covered[:, c].mean() <= 0.97, (c, covered[:, c].mean())


def test_vertical_loads_at_one_pose_identify_one_combination(robot: up.Robot) -> None:
    # a dial gauge on z (position only) under vertical loads at the symmetric pose: only the mean k
    table = synthetic(
        robot, [[0.66, 0.0, 0.0]], [[0, 0, -10.0, 0, 0, 0], [0, 0, -20.0, 0, 0, 0]], truth=TRUE_K, columns=3
    )
    with pytest.raises(up.UnidentifiableError) as info:
        up.calibrate(robot, table, sigma=SIGMA)
    err = info.value
    assert err.rank == 1 and len(err.parameters) == 3
    assert err.identified == ("1 k[leg1] + 1 k[leg2] + 1 k[leg3]",)
    assert len(err.unidentified) == 2
    assert "cannot see" in str(err)


def test_lateral_loads_on_a_rigid_passive_leg_identify_nothing(robot: up.Robot) -> None:
    table = synthetic(robot, POSES[:2], [[10.0, 0, 0, 0, 0, 0], [-10.0, 0, 0, 0, 0, 0]], truth=TRUE_K)
    with pytest.raises(up.UnidentifiableError) as info:
        up.calibrate(robot, table, sigma=SIGMA)
    assert info.value.rank == 0 and info.value.identified == ()


def test_redundant_legs_one_pose_one_direction_leave_one_combination() -> None:
    robot = up.load("4ups_pu")
    truth = np.array([900.0, 1000.0, 1100.0, 1200.0])
    one = synthetic(robot, [[0.66, 0.0, 0.0]], [[0, 0, -20.0, 0, 0, 0], [0, 0, -40.0, 0, 0, 0]], truth=truth)
    with pytest.raises(up.UnidentifiableError) as info:
        up.calibrate(robot, one, sigma=SIGMA)
    assert info.value.rank == 3
    assert info.value.unidentified == ("1 k[leg1] - 1 k[leg2] + 1 k[leg3] - 1 k[leg4]",)


def test_redundant_robot_goes_through_calibrate() -> None:
    robot = up.load("4ups_pu")
    truth = np.array([900.0, 1000.0, 1100.0, 1200.0])
    table = synthetic(robot, POSES[:4], LOADS, truth=truth)
    cal = up.calibrate(robot, table, sigma=SIGMA)
    assert np.abs(cal.value / truth - 1).max() <= 1e-8
    assert cal.parameters.names == ("k[leg1]", "k[leg2]", "k[leg3]", "k[leg4]")


@pytest.mark.slow
def test_hybrid_machine_at_the_tool_tip(robot: up.Robot) -> None:
    start = mount(robot, "asr_twodof", joint_stiffness=[150.0, 150.0])
    true_arm = np.array([120.0, 260.0])
    truth = mount(robot, "asr_twodof", joint_stiffness=true_arm)
    poses = [p + a for p in POSES[:4] for a in ([0.2, -0.3], [-0.4, 0.5])]
    loads = [[0, 0, -5.0, 0, 0, 0], [3.0, 0, 0, 0, 0, 0], [0, 0, 0, 0.2, 0, 0]]
    table = synthetic(truth, poses, loads, fit=("k", "joint_stiffness"), truth=TRUE_K, k=TRUE_K)
    cal = up.calibrate(start, table, fit=("k", "joint_stiffness"), sigma=SIGMA)
    assert np.abs(cal.value / np.array([*TRUE_K, *true_arm]) - 1).max() <= 1e-8
    np.testing.assert_allclose(cal.robot.joint_stiffness, cal.value[3:])
    assert cal.robot.name == start.name and start.joint_stiffness.tolist() == [150.0, 150.0]
    eq = up.hybrid_equilibrium(
        cal.robot,
        table.pose[0, :3],
        table.pose[0, 3:],
        force=table.wrench[0, :3],
        moment=table.wrench[0, 3:],
        **cal.model_options,
    )
    np.testing.assert_allclose(eq.deflection, table.displacement[0], atol=1e-12)


def test_link_modulus_is_refused_not_faked(robot: up.Robot, exact: up.Measurements) -> None:
    with pytest.raises(up.ParameterError, match="VJM") as info:
        up.calibrate(robot, exact, fit=("k", "E"), sigma=SIGMA)
    assert info.value.name == "fit" and info.value.value == "E"


@pytest.mark.slow
def test_threads_give_the_serial_answer(robot: up.Robot, exact: up.Measurements) -> None:
    table = exact.rows(range(0, exact.size, 3))
    serial = up.calibrate(robot, table, sigma=SIGMA).value
    out: list[np.ndarray] = []

    def work() -> None:
        out.append(up.calibrate(robot, table, sigma=SIGMA).value)

    threads = [threading.Thread(target=work) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(out) == 3 and all(np.array_equal(v, serial) for v in out)


@pytest.mark.slow
def test_the_plot_draws_residuals_and_ellipses(robot: up.Robot, exact: up.Measurements, tmp_path) -> None:
    pytest.importorskip("matplotlib")
    from upspu_pin.figures.calibration_plot import confidence_ellipse

    rng = np.random.default_rng(5)
    noise = np.array([SIGMA[0]] * 3 + [SIGMA[1]] * 3)
    cal = up.calibrate(
        robot,
        exact.with_displacement(exact.displacement + rng.normal(size=(exact.size, 6)) * noise),
        sigma=SIGMA,
    )
    path = tmp_path / "calibration.png"
    up.plot_calibration(cal, path, truth=TRUE_K)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    cov = cal.covariance[:2, :2]
    boundary = confidence_ellipse(cal.value[:2], cov, confidence=0.95)
    e = boundary - cal.value[:2]
    np.testing.assert_allclose(
        np.einsum("ni,ij,nj->n", e, np.linalg.inv(cov), e), 5.991464547107979, rtol=1e-9
    )


@pytest.mark.slow
def test_simulated_measurements_are_the_statics_plus_seeded_noise(
    robot: up.Robot, exact: up.Measurements
) -> None:
    same = up.simulate_measurements(robot, exact, k=TRUE_K.tolist())
    assert np.array_equal(same.displacement, exact.displacement)
    a = up.simulate_measurements(robot, exact, k=TRUE_K.tolist(), sigma=SIGMA, seed=3)
    b = up.simulate_measurements(robot, exact, k=TRUE_K.tolist(), sigma=SIGMA, seed=3)
    assert np.array_equal(a.displacement, b.displacement)
    z = (a.displacement - exact.displacement) / np.array([SIGMA[0]] * 3 + [SIGMA[1]] * 3)
    assert 0.8 < z.std() < 1.2 and abs(z.mean()) < 0.3  # 144 standard normal draws


@pytest.mark.slow
def test_an_estimate_on_a_bound_warns(robot: up.Robot, exact: up.Measurements) -> None:
    with pytest.warns(UserWarning, match=r"k\[leg3\] ended on a bound"):
        cal = up.calibrate(robot, exact, sigma=SIGMA, bounds={"k": (500.0, 1200.0)})
    assert cal.at_bound.tolist() == [False, False, True] and cal.value[2] == pytest.approx(1200.0)
    # the names, units, start values and bounds are the fit's own (one home), read-only
    params = cal.parameters
    assert params.names == ("k[leg1]", "k[leg2]", "k[leg3]")
    assert params.units == ("N/m",) * 3 and params.groups == ("k",) * 3
    assert params.lower.tolist() == [500.0] * 3 and params.upper.tolist() == [1200.0] * 3
    assert params.start.tolist() == [1000.0] * 3
    for array in (params.start, params.lower, params.upper):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 0.0


def test_as_many_components_as_parameters_is_no_chi2_test(robot: up.Robot, exact: up.Measurements) -> None:
    one = exact.rows([0])  # 6 components, 3 parameters: dof 3
    assert up.calibrate(robot, one, sigma=SIGMA).dof == 3
    d = np.full((1, 6), np.nan)
    d[0, 2:5] = exact.displacement[0, 2:5]  # dz, rx, ry: 3 components for 3 parameters
    three = up.measurement_table(robot, pose=exact.pose[:1], wrench=exact.wrench[:1], displacement=d)
    cal = up.calibrate(robot, three, sigma=SIGMA, k=TRUE_K.tolist())
    assert cal.dof == 0 and cal.p_value is None
