"""Clearances and installation-space radius against brute-force point sampling."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.design.clearance import clearances, installation_radius, segment_distance

_SAMPLES = 1001
#: Points per segment on the robot: 2 mm apart on a 1.2 m leg.
_ROBOT_SAMPLES = 601


def _points(p: np.ndarray, q: np.ndarray, count: int = _SAMPLES) -> np.ndarray:
    return p + np.linspace(0.0, 1.0, count)[:, None] * (q - p)


def _brute_distance(p1: np.ndarray, q1: np.ndarray, p2: np.ndarray, q2: np.ndarray,
                    count: int = _SAMPLES) -> float:
    a, b = _points(p1, q1, count), _points(p2, q2, count)
    d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1)
    return float(np.sqrt(d2.min()))


def _special_cases(rng: np.random.Generator) -> list[tuple[np.ndarray, ...]]:
    p, d = rng.normal(size=3), rng.normal(size=3)
    off = np.cross(d, rng.normal(size=3))
    return [
        (p, p + d, p + 0.3 * off, p + 0.3 * off + d),  # parallel, overlapping
        (p, p + d, p + 2 * d, p + 3 * d),  # collinear, apart
        (p, p + d, p + 0.5 * d - off, p + 0.5 * d + off),  # crossing
        (p, p, p + off, p + off + d),  # a point and a segment
        (p, p + d, p + 0.4 * d + 3 * off, p + 0.4 * d + 3 * off),  # a segment and a point
        (p, p, p + off, p + off),  # two points
        (p, p + d, p - 0.5 * d + off, p - 2 * d + off),  # beyond an end, antiparallel
    ]


@pytest.mark.slow
def test_segment_distance_matches_sampling() -> None:
    rng = np.random.default_rng(61)
    cases = [tuple(rng.normal(size=(4, 3))) for _ in range(40)] + _special_cases(rng)
    exact = segment_distance(*(np.array([c[k] for c in cases]) for k in range(4)))
    for (p1, q1, p2, q2), got in zip(cases, exact):
        brute = _brute_distance(p1, q1, p2, q2)
        spacing = max(np.linalg.norm(q1 - p1), np.linalg.norm(q2 - p2)) / (_SAMPLES - 1)
        assert got <= brute + 1e-12
        assert brute - got <= spacing, (got, brute)


def _reference(robot: up.Robot, q: np.ndarray, r_leg: float, r_col: float) -> tuple[float, float, float]:
    """Clearances and radius from Pinocchio's frame placements, by sampling the segments and capsules."""
    model = robot.model
    data = model.createData()
    full = up.inverse_kinematics(robot, q).q
    pin.forwardKinematics(model, data, full)
    pin.updateFramePlacements(model, data)
    legs = [(data.oMi[leg.joint_ids[0]].translation.copy(), data.oMf[leg.tip_frame].translation.copy())
            for leg in robot.legs]
    top = data.oMf[robot.passive.platform_frame].translation.copy()
    column = (np.array([top[0], top[1], 0.0]), top)
    leg_leg = min(_brute_distance(*legs[i], *legs[j], _ROBOT_SAMPLES)
                  for i in range(len(legs)) for j in range(i))
    leg_col = min(_brute_distance(*leg, *column, _ROBOT_SAMPLES) for leg in legs)
    rng = np.random.default_rng(0)
    directions = rng.normal(size=(3000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    surface = [(_points(*seg, 201)[:, None, :] + r * directions[None, :, :]).reshape(-1, 3)
               for seg, r in [*((leg, r_leg) for leg in legs), (column, r_col)]]
    radius = max(float(np.hypot(s[:, 0], s[:, 1]).max()) for s in surface)
    return leg_leg - 2 * r_leg, leg_col - r_leg - r_col, radius


@pytest.mark.slow
@pytest.mark.parametrize("name", ["3ups_pu", "4ups_pu", "6ups_ppps"])
def test_clearances_match_sampling(name: str) -> None:
    robot = up.load(name)
    rng = np.random.default_rng(62)
    home = np.asarray(up.VARIANTS[name].home)
    poses = home + rng.uniform(-0.15, 0.15, (2, robot.n))
    result = clearances(robot, poses)
    assert result.leg_radius == robot.params.leg_radius  # type: ignore[union-attr]
    r_leg, r_col = result.leg_radius, result.column_radius
    spacing = 1.6 / (_ROBOT_SAMPLES - 1)  # legs and column are shorter than 1.6 m
    for i, q in enumerate(poses):
        leg_leg, leg_col, radius = _reference(robot, q, r_leg, r_col)
        assert leg_leg - spacing <= result.leg_leg[i] <= leg_leg + 1e-12
        assert leg_col - spacing <= result.leg_column[i] <= leg_col + 1e-12
        # sampled surface points lie on the capsules: never beyond the exact radius
        assert radius - 1e-12 <= result.installation_radius[i] <= radius + 1e-4
    assert result.min_leg_leg == result.leg_leg.min()
    assert result.max_installation_radius == result.installation_radius.max()
    # the radius alone (a design's installation_radius figure) is the same computation
    np.testing.assert_array_equal(installation_radius(robot, poses), result.installation_radius)


def test_fat_legs_collide() -> None:
    robot = up.load("3ups_pu")
    q = np.asarray(up.VARIANTS["3ups_pu"].home)
    thin = clearances(robot, q, leg_radius=0.01)
    fat = clearances(robot, q, leg_radius=0.2, column_radius=0.01)
    assert thin.min_leg_leg > 0 and thin.min_leg_column > 0
    assert fat.min_leg_leg == pytest.approx(thin.min_leg_leg - 0.38, abs=1e-12)
    assert fat.min_leg_column < 0
    assert fat.max_installation_radius == pytest.approx(thin.max_installation_radius + 0.19, abs=1e-12)


@pytest.mark.parametrize("bad", [-0.1, float("nan"), True, 20.0])
def test_bad_radius_is_an_error(bad: float) -> None:
    robot = up.load("3ups_pu")
    for check in (clearances, installation_radius):
        with pytest.raises(up.ParameterError, match="leg_radius"):
            check(robot, up.VARIANTS["3ups_pu"].home, leg_radius=bad)
        with pytest.raises(up.ParameterError, match="column_radius"):
            check(robot, up.VARIANTS["3ups_pu"].home, column_radius=bad)


@pytest.mark.slow
def test_the_radius_alone_is_the_clearances_radius_bit_for_bit() -> None:
    """installation_radius and clearances share one rule; a design's radius figure is either one."""
    from upspu_pin.design.evaluate import evaluate_design
    from upspu_pin.design.problem import Constraint, DesignProblem, Objective, Parameter

    rng = np.random.default_rng(8)
    for name in up.VARIANTS:
        robot = up.load(name, rb=float(rng.uniform(0.12, 0.25)), rp=float(rng.uniform(0.05, 0.1)))
        poses = np.asarray(up.VARIANTS[name].home) + rng.uniform(-0.1, 0.1, (7, robot.n))
        for leg_radius, column_radius in ((None, None), (0.03, None), (0.02, 0.05), (0.02, 0.5)):
            both = clearances(robot, poses, leg_radius=leg_radius, column_radius=column_radius)
            alone = installation_radius(robot, poses, leg_radius=leg_radius, column_radius=column_radius)
            np.testing.assert_array_equal(alone, both.installation_radius)
    # A platform wider than the base, tilted: the radius differs from pose to pose.
    workspace = [[0.6, 0.3, 0.0], [0.8, 0.0, -0.2], [1.0, 0.1, 0.1]]
    parameters = (Parameter("rb", 0.05, 0.3), Parameter("rp", 0.04, 0.15))
    radius = DesignProblem("3ups_pu", parameters=parameters, objectives=(Objective("installation_radius"),),
                           workspace=workspace)
    with_clearance = DesignProblem("3ups_pu", parameters=parameters,
                                   objectives=(Objective("installation_radius"),), workspace=workspace,
                                   constraints=(Constraint("leg_clearance", 0.0),))
    for x in ([0.05, 0.15], [0.08, 0.12], [0.3, 0.04]):
        robot = up.load("3ups_pu", rb=x[0], rp=x[1])
        valid = np.asarray(workspace)[up.sweep(robot, workspace, limits=True).valid]
        assert len(valid) >= 2
        per_pose = clearances(robot, valid).installation_radius
        assert x[0] > 0.2 or np.ptp(per_pose) > 1e-3  # the poses' radii differ (a mean is not the max)
        assert evaluate_design(radius, x).objectives[0] == per_pose.max()
        assert evaluate_design(with_clearance, x).objectives[0] == per_pose.max()


def test_bad_poses_are_an_error() -> None:
    robot = up.load("3ups_pu")
    with pytest.raises(up.ConfigurationError):
        clearances(robot, [[0.6, 0.0]])
    with pytest.raises(up.ConfigurationError):
        clearances(robot, [[0.6, float("nan"), 0.0]])
