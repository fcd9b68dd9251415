"""The design problem, one design's evaluation, the Pareto filter, and seeded, resumable NSGA-II runs."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from design_problems import assert_a_client_gives_the_same_run, assert_resumes_to
from upspu_pin.design import clearances, workspace_indices
from upspu_pin.design.evaluate import evaluate_design
from upspu_pin.design.optimize import optimize, pareto_front
from upspu_pin.design.problem import Constraint, DesignProblem, Objective, Parameter

pytest.importorskip("pymoo")


def _workspace() -> np.ndarray:
    z = np.linspace(0.6, 1.0, 3)
    a = np.radians(np.linspace(-20, 20, 3))
    return np.array(np.meshgrid(z, a, a, indexing="ij")).reshape(3, -1).T


def _problem(**changes: object) -> DesignProblem:
    fields: dict[str, object] = {
        "variant": "3ups_pu",
        "parameters": (Parameter("rb", 0.1, 0.3), Parameter("rp", 0.04, 0.15)),
        "objectives": (Objective("worst_compliance"), Objective("installation_radius")),
        "workspace": _workspace(),
    }
    return DesignProblem(**(fields | changes))  # type: ignore[arg-type]


@pytest.mark.parametrize(("changes", "error", "match"), [
    ({"variant": "7ups"}, up.UnknownNameError, "variant"),
    ({"parameters": (Parameter("rbb", 0.1, 0.2),)}, up.UnknownNameError, "design parameter"),
    ({"parameters": (Parameter("m", 3, 6),)}, up.ParameterError, "choices"),
    ({"parameters": (Parameter("m", choices=(3, 2)),)}, up.ParameterError, "m"),
    ({"parameters": (Parameter("passive", choices=("PU", "PQ")),)}, up.UnknownNameError, "passive code"),
    ({"parameters": (Parameter("m", choices=(3, 3)),)}, up.ParameterError, "distinct"),
    ({"parameters": (Parameter("rb", 0.1, 0.2, choices=(0.1,)),)}, up.ParameterError, "not both"),
    ({"parameters": (Parameter("passive", choices=("PU", "PS")),)}, up.ParameterError, "m"),  # 3 legs, PS
    ({"variant": "4ups_ps", "parameters": (Parameter("passive", choices=("PU", "PS")),)},
     up.ConfigurationError, "mapping"),
    ({"variant": "4ups_ps", "parameters": (Parameter("passive", choices=("PU", "PS")),),
      "workspace": {"PU": np.zeros((2, 3))}}, up.ConfigurationError, "missing PS"),
    ({"parameters": (Parameter("rb", 0.3, 0.1),)}, up.ParameterError, "lower < upper"),
    ({"parameters": (Parameter("rb", -0.1, 0.1),)}, up.ParameterError, "rb"),
    ({"parameters": (Parameter("rb", 0.1, 0.2), Parameter("rb", 0.1, 0.2))}, up.ParameterError, "once"),
    ({"parameters": ()}, up.ParameterError, "at least one"),
    ({"objectives": (Objective("stiffest"),)}, up.UnknownNameError, "objective"),
    ({"objectives": (Objective("gci", model="nosuch"),)}, up.UnknownNameError, "compliance model"),
    ({"constraints": (Constraint("clearance", 0.0),)}, up.UnknownNameError, "constraint"),
    ({"constraints": (Constraint("leg_clearance", float("nan")),)}, up.ParameterError, "finite"),
    ({"workspace": np.zeros((4, 2))}, up.ConfigurationError, "task poses"),
    ({"k": -1.0}, up.ParameterError, "1e-100"),
    # Issue 23: checked when built, not after a whole run of failed designs.
    ({"k": 1e300}, up.ParameterError, "1e-100"),
    ({"c": True}, up.ParameterError, "1e-100"),
    ({"objectives": (Objective("worst_compliance", measure="bogus"),)}, up.UnknownNameError,
     "passive_pz"),
    ({"objectives": (Objective("worst_compliance", measure=3),)}, up.UnknownNameError,  # type: ignore[arg-type]
     "measure"),
    ({"objectives": (Objective("mean_compliance", measure="theta_x"),)}, up.UnknownNameError,
     "passive_rx"),
    ({"objectives": (Objective("worst_compliance", model="kcm", measure="passive_pz"),)},
     up.UnknownNameError, "theta_z"),
    ({"objectives": (Objective(["gci"]),)}, up.UnknownNameError, "objective"),  # type: ignore[arg-type]
    ({"objectives": (Objective("gci", model={"a": 1}),)}, up.UnknownNameError, "model"),  # type: ignore[arg-type]
    ({"constraints": (Constraint(["leg_clearance"], 0.0),)}, up.UnknownNameError, "constraint"),  # type: ignore[arg-type]
    ({"workspace": [[0.8, True, 0.0]]}, up.ConfigurationError, "no booleans"),
    ({"workspace": [[0.8, 0.1j, 0.0]]}, up.ConfigurationError, "complex"),
    ({"workspace": np.array([[0.8, 0.0, 0.0]], dtype=complex)}, up.ConfigurationError, "complex"),
    ({"workspace": np.array([[True, False, False]])}, up.ConfigurationError, "booleans"),
    ({"workspace": "0.8 0 0"}, up.ConfigurationError, "task poses"),
    ({"workspace": []}, up.ConfigurationError, "task poses"),
])
def test_a_bad_problem_fails_when_built(changes: dict[str, object], error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        _problem(**changes)


def test_good_measures_and_workspaces_are_kept() -> None:
    for measure in ("passive_pz", "passive_rx", "trace"):
        assert _problem(objectives=(Objective("worst_compliance", measure=measure),)).objectives[0].measure \
            == measure
    problem = _problem(objectives=(Objective("gci", measure="anything"),
                                   Objective("valid_fraction", measure=3)))  # type: ignore[arg-type]
    got = evaluate_design(problem, [0.18, 0.09])  # neither reads a measure
    assert got.error == "" and 0 < got.objectives[0] <= 1 and got.objectives[1] > 0
    rows = [[0.8, 0.0, 0.0], [0.7, 0.1, -0.1]]
    np.testing.assert_array_equal(_problem(workspace=rows).workspace, rows)
    np.testing.assert_array_equal(_problem(workspace=np.array(rows, dtype=np.float32)).workspace,
                                  np.array(rows, dtype=np.float32))


def test_bad_run_options_fail_before_any_work(tmp_path: Path) -> None:
    problem = _problem()
    with pytest.raises(up.ParameterError, match="evaluations"):
        optimize(problem, evaluations=0)
    with pytest.raises(up.ParameterError, match="population"):
        optimize(problem, population=1)
    with pytest.raises(up.ParameterError, match="checkpoint"):
        optimize(problem, resume=True)


def test_one_design_matches_a_direct_computation() -> None:
    problem = _problem(
        objectives=(Objective("worst_compliance", model="kcm", measure="theta_x"), Objective("gci"),
                    Objective("installation_radius")),
        constraints=(Constraint("leg_clearance", 0.05), Constraint("installation_radius", 0.15)),
    )
    x = np.array([0.18, 0.09])
    got = evaluate_design(problem, x)
    robot = up.load("3ups_pu", rb=0.18, rp=0.09)
    ix = workspace_indices(robot, problem.workspace, model="kcm", measure="theta_x")
    valid = up.sweep(robot, problem.workspace).valid
    cl = clearances(robot, problem.workspace[valid])
    np.testing.assert_allclose(got.objectives, [ix.worst, ix.gci, cl.max_installation_radius], rtol=1e-12)
    np.testing.assert_allclose(got.F, [ix.worst, -ix.gci, cl.max_installation_radius], rtol=1e-12)
    np.testing.assert_allclose(got.G, [0.0, 0.05 - cl.min_leg_leg, cl.max_installation_radius - 0.15])
    assert got.feasible == (cl.min_leg_leg >= 0.05 and cl.max_installation_radius <= 0.15)


def test_a_design_that_cannot_be_built_is_infeasible() -> None:
    problem = _problem(parameters=(Parameter("leg_min", 0.15, 1.4),))
    got = evaluate_design(problem, [1.4])  # legs of at least 1.4 m: no task pose is reachable
    assert not got.feasible and got.error
    assert got.G[0] == 1.0 and np.isnan(got.objectives).all()
    assert "at least one reachable" in got.error


def _front_by_definition(F: np.ndarray) -> set[int]:
    """The rows no other row dominates, each kept once (the first of equal rows)."""
    return {i for i in range(len(F))
            if not any((F[j] <= F[i]).all() and (F[j] < F[i]).any() for j in range(len(F)))
            and not any((F[j] == F[i]).all() for j in range(i))}


@pytest.mark.parametrize("columns", [1, 2, 3])
@pytest.mark.parametrize("seed", range(4))
def test_pareto_front_against_brute_force(seed: int, columns: int) -> None:
    rng = np.random.default_rng(71 + seed)
    F = rng.integers(0, 6, size=(300, columns)).astype(float)  # coarse: ties and duplicates on the front
    if seed:  # NaN (kept: it neither dominates nor is dominated), infinities and signed zeros
        F[rng.integers(0, 300, 6), rng.integers(0, columns, 6)] = np.nan
        F[rng.integers(0, 300, 6), 0] = np.inf
        F[rng.integers(0, 300, 3), -1] = -np.inf if seed > 1 else 0.0
        F[rng.integers(0, 300, 2)] = np.inf  # rows of infinities: kept only as the first of the front
        F[F == 0] = np.where(rng.uniform(size=int((F == 0).sum())) < 0.5, -0.0, 0.0)
    got = pareto_front(F)
    assert got.dtype == np.int64 and (np.diff(got) > 0).all()
    assert set(got.tolist()) == _front_by_definition(F)


def test_pareto_front_of_nothing_and_of_a_bad_shape() -> None:
    assert pareto_front(np.zeros((0, 2))).tolist() == pareto_front(np.array([])).tolist() == []
    for bad in (np.zeros(3), np.zeros((3, 0)), np.zeros((2, 2, 2))):
        with pytest.raises(up.ParameterError, match="rows of objective values"):
            pareto_front(bad)


def test_a_seeded_run_repeats_and_resumes_after_an_interruption(tmp_path: Path) -> None:
    problem = _problem()
    options = {"evaluations": 36, "population": 12, "seed": 5}
    whole = optimize(problem, **options)  # type: ignore[arg-type]
    assert len(whole.X) == 36 and len(whole.history) == 3
    again = optimize(problem, **options)  # type: ignore[arg-type]
    np.testing.assert_array_equal(again.X, whole.X)

    assert_resumes_to(whole, problem, tmp_path, stop_at=24, **options)
    F = whole.objectives[whole.feasible]
    for f in whole.front_objectives:  # nothing evaluated dominates the front
        assert not ((f >= F).all(axis=1) & (f > F).any(axis=1)).any()
    with pytest.raises(up.ParameterError, match="another run"):
        optimize(problem, checkpoint=tmp_path / "run.json", resume=True, evaluations=36, population=12,
                 seed=6)


def test_a_dask_client_gives_the_same_run() -> None:
    assert_a_client_gives_the_same_run(_problem(), evaluations=24, population=12, seed=9)
