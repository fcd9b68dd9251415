"""Designs swept together (:mod:`upspu_pin.batch.attached`) against each design's own sweep, bit for bit.

:func:`~upspu_pin.design.evaluate.evaluate_designs` sweeps the designs of a
fast-route problem together. Each design's sweep, and each evaluation, error
text included, must be what the design alone gives: the tests compare every
key and every figure by their bytes, on every variant, over poses and designs
spread wide enough that some poses fail each part of the validity rule, part
3 (the U angles) included, and that some designs fail altogether.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch import attached, poses
from upspu_pin.batch.pipeline import Pipeline
from upspu_pin.batch.request import SweepRequest
from upspu_pin.design import evaluate
from upspu_pin.design.builder import design_attachments, design_robot
from upspu_pin.design.evaluate import DesignEvaluation, evaluate_design, evaluate_designs
from upspu_pin.design.problem import Constraint, DesignProblem, Objective, Parameter

VARIANTS = tuple(up.VARIANTS)
#: Attachment parameters and the ranges the designs are drawn from [m, deg].
RANGES = {"rb": (0.05, 0.35), "rp": (0.03, 0.2), "base_angle": (0.0, 60.0), "platform_angle": (30.0, 120.0),
          "base_stagger": (-15.0, 15.0), "platform_stagger": (-15.0, 15.0)}


def _spread(variant: str, robot: up.Robot, rng: np.random.Generator, count: int) -> np.ndarray:
    home = np.array(up.VARIANTS[variant].home)
    scale = np.array([{"passive_pz": 0.5, "passive_px": 0.25, "passive_py": 0.25}.get(j, 0.7)
                      for j in robot.passive_joints])
    return home + rng.uniform(-1, 1, (count, robot.n)) * scale


def _designs(rng: np.random.Generator, count: int) -> list[dict[str, float]]:
    return [{name: float(rng.uniform(*bounds)) for name, bounds in RANGES.items()} for _ in range(count)]


def _assert_same(a: up.SweepResult, b: up.SweepResult, what: str) -> None:
    arrays_a, arrays_b = a.as_arrays(), b.as_arrays()
    assert arrays_a.keys() == arrays_b.keys(), what
    for key in arrays_a:
        x, y = np.asarray(arrays_a[key]), np.asarray(arrays_b[key])
        assert x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes(), f"{what}: {key}"


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize("count", [1, 2, 27])
def test_designs_swept_together_are_each_swept_alone(variant: str, count: int) -> None:
    """Every key of every design's sweep, by its bytes; part 3 of the rule is exercised."""
    rng = np.random.default_rng(count)
    params = [{**d, "u_limit": 30.0} for d in _designs(rng, 12)]  # narrow U limits: part 3 decides poses
    template = design_attachments(variant, params[0])[0]
    q = _spread(variant, template, rng, count)
    request = SweepRequest(k=1000.0, c=0.001, limits=True)
    together = attached.sweep_attached(template, q, [design_attachments(variant, p)[1] for p in params],
                                       request)
    u_limited = 0
    for i, (p, got) in enumerate(zip(params, together)):
        assert got is not None
        alone = up.sweep(design_robot(variant, p, fast=True), q, request)
        _assert_same(got, alone, f"design {i}")
        u_limited += int(np.asarray(alone.outside_u_limits).sum())
    if count == 27:
        assert u_limited > 0  # some pose's U angles were solved, and failed


@pytest.mark.slow
def test_full_matrices_and_chunks_of_designs_are_the_same_bits(monkeypatch: pytest.MonkeyPatch) -> None:
    """With the full matrices, and with the designs split over several chunks (a small chunk size)."""
    rng = np.random.default_rng(7)
    variant = "6ups_ppps"
    params = _designs(rng, 9)
    template = design_attachments(variant, params[0])[0]
    q = _spread(variant, template, rng, 5)
    monkeypatch.setattr(attached, "NUMPY_CHUNK", 12)  # two designs a chunk, five chunks
    request = SweepRequest(k=(900.0, 1000.0, 1100.0, 1000.0, 950.0, 1050.0), c=0.001, full=True)
    together = attached.sweep_attached(template, q, [design_attachments(variant, p)[1] for p in params],
                                       request)
    for i, (p, got) in enumerate(zip(params, together)):
        assert got is not None and got.full is not None
        _assert_same(got, up.sweep(design_robot(variant, p, fast=True), q, request), f"design {i}")


def test_designs_the_route_cannot_match_are_left_to_their_own_sweep(monkeypatch: pytest.MonkeyPatch) -> None:
    """None for every design where the kernel would not be numpy, or a model is computed per pose."""
    rng = np.random.default_rng(3)
    params = _designs(rng, 3)
    template, _ = design_attachments("3ups_pu", params[0])
    q = _spread("3ups_pu", template, rng, 4)
    every = [design_attachments("3ups_pu", p)[1] for p in params]
    assert attached.sweep_attached(template, q, every, SweepRequest(models=("ksm",))) == [None] * 3
    def numba_chosen(robot: up.Robot, count: int, request: SweepRequest) -> tuple[Pipeline, int]:
        pipe, step = poses.prepare(robot, count, request)
        return dataclasses.replace(pipe, kernel="numba"), step  # as from a million poses on

    monkeypatch.setattr(attached, "prepare", numba_chosen)
    assert attached.sweep_attached(template, q, every, SweepRequest()) == [None] * 3


def _same_evaluations(a: list[DesignEvaluation], b: list[DesignEvaluation]) -> None:
    assert len(a) == len(b)
    for i, (e, f) in enumerate(zip(a, b)):
        for key in ("x", "objectives", "constraints", "F", "G"):
            x, y = getattr(e, key), getattr(f, key)
            same = x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()
            assert same, f"design {i}: {key}"
        assert e.error == f.error, f"design {i}"


#: Objectives of every kind a fast-route problem can ask for.
OBJECTIVES = (
    (Objective("worst_compliance"), Objective("installation_radius")),
    (Objective("mean_compliance", model="kcm", measure="z"), Objective("gci"), Objective("valid_fraction")),
    (Objective("percentile_compliance", model="dsm", percentile=90.0),),
)
CONSTRAINTS = (Constraint("leg_clearance", 0.01), Constraint("column_clearance", 0.0),
               Constraint("installation_radius", 0.3), Constraint("valid_fraction", 0.5))


@pytest.mark.slow
@pytest.mark.parametrize("variant", VARIANTS)
def test_evaluate_designs_is_evaluate_design_of_each(variant: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Objectives, constraints, F, G and error text of every design, by their bytes, in input order.

    Some designs have no valid task pose, and some parameters are out of
    range: both fail, with their text. A categorical leg radius and U limit
    split the designs over four templates, interleaved.
    """
    rng = np.random.default_rng(len(variant))
    template = design_robot(variant, {}, fast=True)
    workspace = _spread(variant, template, rng, 6)
    parameters = (Parameter("rb", 0.05, 0.35), Parameter("rp", 0.03, 0.2), Parameter("base_angle", 0.0, 60.0),
                  Parameter("platform_stagger", -15.0, 15.0), Parameter("leg_radius", choices=(0.012, 0.03)),
                  Parameter("u_limit", choices=(30.0, 45.0)))
    for i, objectives in enumerate(OBJECTIVES):
        problem = DesignProblem(variant, parameters=parameters, objectives=objectives,
                                constraints=CONSTRAINTS[: 2 + i], workspace=workspace)
        assert problem.fast_build
        X = np.column_stack([rng.uniform(lo, hi, 40) for lo, hi in (p.bounds for p in parameters)])
        X[3, 0] = -0.1  # a negative base radius: ParameterError
        X[5, 0] = 2.0  # a base far wider than the legs reach: no valid pose
        alone: list[np.ndarray] = []
        monkeypatch.setattr(evaluate, "evaluate_design",
                            lambda p, x: alone.append(x) or evaluate_design(p, x))
        got = evaluate_designs(problem, X)
        monkeypatch.undo()
        assert not alone  # every design went through the shared sweep
        expected = [evaluate_design(problem, x) for x in X]
        _same_evaluations(got, expected)
        assert "rb=-0.1" in expected[3].error and "task workspace" in expected[5].error
        assert sum(not e.error for e in expected) == 38


def test_a_design_whose_sweep_fails_fails_alike_together() -> None:
    """A size limit that every design's own sweep hits fails each design with that text."""
    workspace = np.tile(np.array(up.VARIANTS["3ups_pu"].home), (3, 1))
    problem = DesignProblem("3ups_pu", parameters=(Parameter("rb", 0.1, 0.3),),
                            objectives=(Objective("worst_compliance"),), workspace=workspace)
    X = np.array([[0.1], [0.2], [0.3]])
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("UPSPU_MAX_POSES", "2")
        got, expected = evaluate_designs(problem, X), [evaluate_design(problem, x) for x in X]
    _same_evaluations(got, expected)
    assert all("poses" in e.error for e in got), got[0].error


@pytest.mark.slow
def test_a_dask_client_gives_the_same_evaluations_in_chunks() -> None:
    """On a client the designs go in chunks, swept together there: the same list, in order."""
    distributed = pytest.importorskip("distributed")
    workspace = _spread("4ups_ps", design_robot("4ups_ps", {}, fast=True), np.random.default_rng(1), 5)
    problem = DesignProblem("4ups_ps", parameters=(Parameter("rb", 0.05, 0.35), Parameter("rp", 0.03, 0.2)),
                            objectives=(Objective("worst_compliance"), Objective("installation_radius")),
                            constraints=(Constraint("leg_clearance", 0.01),), workspace=workspace)
    X = np.column_stack([np.linspace(0.05, 0.35, 37), np.linspace(0.2, 0.03, 37)])
    X[4, 0] = -0.1  # fails where it is evaluated, with the same text
    with distributed.Client(processes=False, n_workers=2, threads_per_worker=1,
                            dashboard_address=None) as client:
        there = evaluate_designs(problem, X, client=client)
    _same_evaluations(there, evaluate_designs(problem, X))
    assert there[4].error and not there[5].error


@pytest.mark.slow
def test_a_figure_that_reads_the_design_robot_gets_it_in_both_routes(monkeypatch: pytest.MonkeyPatch) -> None:
    """An objective computed from the design's robot: built on demand when the designs go together."""
    def mean_base_radius(f: evaluate._Figures, o: Objective) -> float:
        return float(np.hypot(*f.robot.geometry.base_points[:, :2].T).mean())

    monkeypatch.setitem(evaluate._OBJECTIVE_FIGURES, "gci", mean_base_radius)  # a stand-in figure
    workspace = np.array([up.VARIANTS["3ups_pu"].home])
    problem = DesignProblem("3ups_pu", parameters=(Parameter("rb", 0.1, 0.3),),
                            objectives=(Objective("gci"),), workspace=workspace)
    got = evaluate_designs(problem, np.array([[0.12], [0.25]]))
    _same_evaluations(got, [evaluate_design(problem, x) for x in ([0.12], [0.25])])
    assert got[1].objectives[0] == pytest.approx(0.25, rel=1e-12)
