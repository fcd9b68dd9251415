"""The fast design build (moved attachment points) against ``up.load``; categorical parameters."""

from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from upspu_pin.design import builder, clearances, workspace_indices
from upspu_pin.design.builder import design_robot
from upspu_pin.design.evaluate import evaluate_design
from upspu_pin.design.problem import DesignProblem, Objective, Parameter

FIELDS = ("tsm_C_trace", "kcm_C_trace", "dsm_C_trace", "condition")


@pytest.mark.slow
@pytest.mark.parametrize(("variant", "seed"), [("3ups_pu", 1), ("4ups_ps", 2), ("5ups_pppu", 3),
                                               ("6ups_ppps", 4)])
def test_the_fast_build_is_the_xacro_build(variant: str, seed: int) -> None:
    """Sweeps and clearances of the fast robot equal those of ``up.load``'s, pose by pose.

    The poses spread far enough that some are out of the workspace (the
    validity rule must agree too).
    """
    rng = np.random.default_rng(seed)
    params = {"rb": rng.uniform(0.1, 0.3), "rp": rng.uniform(0.04, 0.15), "base_angle": rng.uniform(0, 60),
              "platform_angle": rng.uniform(60, 120), "base_stagger": rng.uniform(-10, 10),
              "platform_stagger": rng.uniform(-10, 10)}
    home = np.array(up.VARIANTS[variant].home)
    fast, slow = design_robot(variant, params, fast=True), up.load(variant, **params)
    spread = np.array([{"passive_pz": 0.9, "passive_px": 0.3, "passive_py": 0.3}.get(j, 0.8)
                       for j in slow.passive_joints])
    Q = home + rng.uniform(-1, 1, (60, len(home))) * spread
    a, b = up.sweep(fast, Q, limits=True), up.sweep(slow, Q, limits=True)
    np.testing.assert_array_equal(a.valid, b.valid)
    assert 0 < np.mean(b.valid) < 1
    for name in FIELDS:
        got, expected = np.asarray(getattr(a, name))[b.valid], np.asarray(getattr(b, name))[b.valid]
        np.testing.assert_allclose(got, expected, rtol=1e-9, err_msg=name)
    ca = clearances(fast, Q[b.valid], leg_radius=0.016)
    cb = clearances(slow, Q[b.valid])
    np.testing.assert_allclose([ca.min_leg_leg, ca.min_leg_column, ca.max_installation_radius],
                               [cb.min_leg_leg, cb.min_leg_column, cb.max_installation_radius], rtol=1e-12)


def _same(a: object, b: object, what: str) -> None:
    """Equal, bit for bit, arrays and tuples of them included."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        assert isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and a.dtype == b.dtype, what
        assert a.shape == b.shape and a.tobytes() == b.tobytes(), what
    elif isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), what
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{what}[{i}]")
    elif isinstance(a, slice):
        assert a == b, what
    else:
        assert type(a) is type(b) and a == b, what


@pytest.mark.slow
@pytest.mark.parametrize("variant", list(up.VARIANTS))
def test_the_fast_robot_is_with_models_robot_bit_for_bit(
    variant: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    """``with_moved_attachments`` gives the robot ``with_model`` reads from the same edited model.

    Every field of the geometry and of each leg, the loop closures, and the
    per-pose models and a sweep, compared bit for bit.
    """
    pairs: list[tuple[up.Robot, up.Robot]] = []
    moved = builder.with_moved_attachments

    def both(robot: up.Robot, model: pin.Model, *, name: str) -> up.Robot:
        pairs.append((moved(robot, model, name=name), robot.with_model(model, name=name)))
        return pairs[-1][0]

    monkeypatch.setattr(builder, "with_moved_attachments", both)
    rng = np.random.default_rng(sum(map(ord, variant)))
    for _ in range(3):
        params = {"rb": rng.uniform(0.1, 0.3), "rp": rng.uniform(0.04, 0.15),
                  "base_angle": rng.uniform(0, 60), "platform_angle": rng.uniform(0, 120),
                  "base_stagger": rng.uniform(-30, 30), "platform_stagger": rng.uniform(-30, 30)}
        design_robot(variant, params, fast=True)
    assert len(pairs) == 3
    home = np.array(up.VARIANTS[variant].home)
    for fast, slow in pairs:
        for f in dataclasses.fields(slow.geometry):
            _same(getattr(fast.geometry, f.name), getattr(slow.geometry, f.name), f"geometry.{f.name}")
        for fast_leg, slow_leg in zip(fast.legs, slow.legs, strict=True):
            for f in dataclasses.fields(slow_leg):
                _same(getattr(fast_leg, f.name), getattr(slow_leg, f.name), f"{slow_leg.name}.{f.name}")
        for f in dataclasses.fields(slow.passive):
            _same(getattr(fast.passive, f.name), getattr(slow.passive, f.name), f"passive.{f.name}")
        assert (fast.name, fast.source, fast.params) == (slow.name, slow.source, slow.params)
        for a, b in zip(fast.constraint_models, slow.constraint_models, strict=True):
            assert (a.name, a.joint1_id, a.joint2_id) == (b.name, b.joint1_id, b.joint2_id)
            _same(a.joint1_placement.homogeneous, b.joint1_placement.homogeneous, f"{a.name} placement 1")
            _same(a.joint2_placement.homogeneous, b.joint2_placement.homogeneous, f"{a.name} placement 2")
        q = home + rng.uniform(-0.05, 0.05, (4, len(home)))
        _same(up.stiffness_models(fast, q[0]).kcm.C, up.stiffness_models(slow, q[0]).kcm.C, "kcm C")
        sa, sb = up.sweep(fast, q, kernel="numpy", full=True), up.sweep(slow, q, kernel="numpy", full=True)
        for key, value in sb.as_arrays().items():
            _same(np.asarray(sa.as_arrays()[key]), np.asarray(value), f"sweep {key}")


def test_a_problem_uses_the_fast_build_only_without_inertia() -> None:
    q = np.array([[0.8, 0.0, 0.0]])
    fast = DesignProblem("3ups_pu", (Parameter("rb", 0.1, 0.3),), (Objective("worst_compliance"),), q)
    assert fast.fast_build
    assert not DesignProblem("3ups_pu", (Parameter("rb", 0.1, 0.3),), (Objective("lowest_frequency"),),
                             q).fast_build
    assert not DesignProblem("3ups_pu", (Parameter("leg_max", 1.2, 1.5),), (Objective("worst_compliance"),),
                             q).fast_build


@pytest.mark.slow
def test_categorical_m_and_passive_code_are_the_chosen_designs() -> None:
    """m in (4, 6), passive in (PU, PS): each decoded design is ``up.load``'s, over its own workspace."""
    rng = np.random.default_rng(5)
    pu = np.c_[rng.uniform(0.6, 0.9, 8), rng.uniform(-0.2, 0.2, (8, 2))]
    ps = np.c_[pu, rng.uniform(-0.2, 0.2, 8)]
    problem = DesignProblem(
        "4ups_ps",
        parameters=(Parameter("m", choices=(4, 6)), Parameter("passive", choices=("PU", "PS")),
                    Parameter("rb", 0.12, 0.2)),
        objectives=(Objective("worst_compliance"), Objective("gci")),
        workspace={"PU": pu, "PS": ps},
    )
    assert problem.fast_build
    np.testing.assert_array_equal(problem.upper[:2], [2, 2])
    for x, m, code, Q in [([0.3, 1.7, 0.15], 4, "PS", ps), ([1.99, 0.0, 0.17], 6, "PU", pu)]:
        got = evaluate_design(problem, x)
        assert got.error == ""
        np.testing.assert_array_equal(got.x[:2], [m == 6, code == "PS"])
        assert problem.design(got.x) == {"m": m, "passive": code, "rb": x[2]}
        robot = up.load("4ups_ps", m=m, passive=code, rb=x[2])
        assert robot.m == m and robot.n == Q.shape[1]
        ix = workspace_indices(robot, Q)
        np.testing.assert_allclose(got.objectives, [ix.worst, ix.gci], rtol=1e-9)


def test_a_categorical_search_value_decodes_to_one_choice() -> None:
    p = Parameter("m", choices=(3, 4, 5))
    assert [p.decode(v) for v in (0.0, 0.99, 1.0, 2.5, 3.0, -0.1)] == [3, 3, 4, 5, 5, 3]
    assert p.bounds == (0.0, 3.0)
