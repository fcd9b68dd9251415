"""Where to measure (upspu_pin.plan_measurements): D- and G-optimal plans against random plans."""

from __future__ import annotations

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.accuracy.plan import RANDOM_PLANS

SIGMA = (1e-6, 1e-5)


@pytest.fixture(scope="module")
def setup() -> tuple[up.Robot, up.Measurements]:
    robot = up.load("3ups_pu")
    poses = [[z, t2, t3] for z in (0.5, 0.65, 0.8) for t2 in (-0.3, 0.0, 0.3) for t3 in (-0.3, 0.0, 0.3)]
    loads = np.vstack(
        [np.diag([10.0, 10.0, 10.0, 0.5, 0.5, 0.5]), -np.diag([10.0, 10.0, 10.0, 0.5, 0.5, 0.5])]
    )
    return robot, up.candidate_table(robot, poses, loads, sigma=SIGMA)


@pytest.mark.slow
def test_d_optimal_plans_beat_random_plans(setup: tuple[up.Robot, up.Measurements]) -> None:
    robot, candidates = setup
    plan = up.plan_measurements(robot, candidates, 8)
    assert plan.index.size == 8 and len(set(plan.index.tolist())) == 8
    assert plan.random_plans == RANDOM_PLANS
    assert plan.parameters.names == ("k[leg1]", "k[leg2]", "k[leg3]")  # the fit's ParameterSet (one home)
    assert plan.parameters.units == ("N/m",) * 3
    assert (plan.ratio < 0.8).all(), plan.ratio  # measured: about 0.55 (see docs/calibration.md)
    np.testing.assert_allclose(plan.ratio, plan.expected_std / plan.random_std)
    # its expected std is what a calibration on those rows reports
    model_rows = plan.table
    assert model_rows.size == 8 and np.array_equal(model_rows.pose, candidates.pose[plan.index])


@pytest.mark.slow
def test_expected_std_is_the_calibrations_std(setup: tuple[up.Robot, up.Measurements]) -> None:
    from upspu_pin.accuracy.identification import identification_model, predict

    robot, candidates = setup
    plan = up.plan_measurements(robot, candidates, 6)
    model = identification_model(robot, fit=("k",))
    d = predict(model, plan.table, model.parameters.start).displacement
    cal = up.calibrate(robot, plan.table.with_displacement(d), sigma=SIGMA)
    np.testing.assert_allclose(cal.std, plan.expected_std, rtol=1e-9)


@pytest.mark.slow
def test_g_plan_has_the_lowest_worst_prediction_variance(setup: tuple[up.Robot, up.Measurements]) -> None:
    robot, candidates = setup
    d_plan = up.plan_measurements(robot, candidates, 6, criterion="D")
    g_plan = up.plan_measurements(robot, candidates, 6, criterion="G")
    assert g_plan.worst_variance <= d_plan.worst_variance


@pytest.mark.slow
def test_d_plan_is_a_local_optimum_of_the_exchange(setup: tuple[up.Robot, up.Measurements]) -> None:
    from upspu_pin.accuracy.identification import identification_model, predict

    robot, candidates = setup
    plan = up.plan_measurements(robot, candidates, 5)
    model = identification_model(robot, fit=("k",))
    pred = predict(model, candidates, model.parameters.start)
    w = np.repeat([[1 / SIGMA[0], 1 / SIGMA[1]]], 3, axis=1)
    A = pred.sensitivity * (w[..., None] * model.parameters.start)
    F = np.einsum("nci,ncj->nij", A, A)
    best = np.linalg.slogdet(F[plan.index].sum(axis=0))[1]
    rng = np.random.default_rng(1)
    for _ in range(200):  # no single swap improves it
        slot, other = rng.integers(5), rng.integers(candidates.size)
        if other in plan.index:
            continue
        trial = plan.index.copy()
        trial[slot] = other
        assert np.linalg.slogdet(F[trial].sum(axis=0))[1] <= best + 1e-9


def test_bad_plan_inputs(setup: tuple[up.Robot, up.Measurements]) -> None:
    robot, candidates = setup
    with pytest.raises(up.UnknownNameError) as info:
        up.plan_measurements(robot, candidates, 5, criterion="A")
    assert info.value.choices == ("D", "G")
    for n in (0, candidates.size + 1, 2.5, True):
        with pytest.raises(up.ParameterError):
            up.plan_measurements(robot, candidates, n)  # type: ignore[arg-type]
    lateral = up.candidate_table(robot, [[0.66, 0.0, 0.0]], [[10.0, 0, 0, 0, 0, 0]], sigma=SIGMA)
    with pytest.raises(up.UnidentifiableError):
        up.plan_measurements(robot, lateral, 1)


def test_the_exchange_improves_on_the_greedy_start() -> None:
    from upspu_pin.accuracy.plan import _exchange

    # rank-one candidates in 2D: greedy takes the longest, (0.8, 0.8), then det = 0.64 with either
    # other one; the exchange swaps it out for det((1, 0), (0, 1)) = 1
    a = np.array([[0.8, 0.8], [1.0, 0.0], [0.0, 1.0]])
    F = np.einsum("ni,nj->nij", a, a)
    assert _exchange(F, 2, "D") == [1, 2]
