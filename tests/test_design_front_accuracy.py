"""The optimiser's front against brute-force grids, on two problems and ten seeds each (issue 23).

The problems are cheap (two task poses, some 2.5 ms a design) so that a
100 x 100 grid (10 000 designs) is the reference and the optimiser gets a
tenth of it. Both minimise the worst-case TSM compliance trace and the
installation-space radius of the 3UPS-PU over (rb, rp):

* ``bound``: rb in [0.1, 0.3] m, rp in [0.04, 0.15] m; every grid-front design
  has rb = 0.1 m, the lower bound;
* ``interior``: rb in [0.03, 0.3] m; the front leaves the bound at rp of about
  0.075 m and runs inside the box (rb up to 0.065 m).

The distance is that of ``tests/test_design_front.py``: each objective divided
by its range over the grid's front, the largest distance from a grid-front
point to the nearest found point. Measured (seeds 0-9): before the bound
repair and the polish (:mod:`upspu_pin.design.polish`), max 0.0106 and
median 0.0075 (``bound``), max 0.0103 and median 0.0074 (``interior``);
after, max 0.0032 and median 0.0024 (``bound``), max 0.0028 and median
0.0026 (``interior``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from design_problems import assert_a_client_gives_the_same_run, assert_resumes_to
from upspu_pin.design.evaluate import evaluate_design, evaluate_designs
from upspu_pin.design.optimize import optimize, pareto_front
from upspu_pin.design.polish import SNAP, polish_budget, polish_front
from upspu_pin.design.problem import DesignProblem, Objective, Parameter

pytest.importorskip("pymoo")

GRID = 100
SEEDS = range(10)
#: Two task poses [m, rad]: z, rx, ry.
WORKSPACE = np.array([[0.6, 0.35, 0.0], [1.0, 0.0, -0.35]])
#: The problems: name -> rb bounds [m].
PROBLEMS = {"bound": (0.1, 0.3), "interior": (0.03, 0.3)}


def _problem(rb: tuple[float, float], *extra: Parameter) -> DesignProblem:
    return DesignProblem("3ups_pu", parameters=(Parameter("rb", *rb), Parameter("rp", 0.04, 0.15), *extra),
                         objectives=(Objective("worst_compliance"), Objective("installation_radius")),
                         workspace=WORKSPACE)


def _distance(reference: np.ndarray, found: np.ndarray) -> float:
    """The largest distance from a reference point to the nearest found point, per objective range."""
    scale = reference.max(axis=0) - reference.min(axis=0)
    d = np.sqrt((((found[None, :, :] - reference[:, None, :]) / scale) ** 2).sum(axis=2)).min(axis=1)
    return float(d.max())


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_the_front_matches_the_grid_on_every_seed(name: str) -> None:
    """Within 0.5 % of the grid's front on each of ten seeds, at a tenth of its evaluations.

    NSGA-II, population 16, 1000 evaluations (800 searching, 200 polishing).
    """
    rb = PROBLEMS[name]
    problem = _problem(rb)
    X = np.array(np.meshgrid(np.linspace(*rb, GRID), np.linspace(0.04, 0.15, GRID),
                             indexing="ij")).reshape(2, -1).T
    evaluations = evaluate_designs(problem, X)
    assert all(e.feasible for e in evaluations)
    objectives = np.array([e.objectives for e in evaluations])
    front = pareto_front(objectives)
    on_bound = X[front, 0] == rb[0]
    assert on_bound.all() if name == "bound" else 0.2 < on_bound.mean() < 0.8  # the problem's kind
    reference = objectives[front]
    distances = []
    for seed in SEEDS:
        run = optimize(problem, evaluations=1000, population=16, seed=seed)
        assert len(run.X) == 1000
        distances.append(_distance(reference, run.front_objectives))
    assert max(distances) <= 0.005, np.round(distances, 4).tolist()


def test_a_polished_run_repeats_and_resumes_to_the_same_bits(tmp_path: Path) -> None:
    """The polish is a pure function of the search's archive: rerun and resume give the same bits.

    60 evaluations of a population of 4: 48 searching (12 generations), 12
    polishing. The run is interrupted after the search's last generation (its
    checkpoint holds the whole search), then resumed: only the polish runs.
    """
    problem = _problem(PROBLEMS["bound"])
    options = {"evaluations": 60, "population": 4, "seed": 3}
    assert polish_budget(60, population=4, objectives=2) == 12
    whole = optimize(problem, **options)  # type: ignore[arg-type]
    assert len(whole.X) == 60 and whole.history[-1]["evaluations"] == 60
    assert whole.history[-2]["evaluations"] == 48
    again = optimize(problem, **options)  # type: ignore[arg-type]
    np.testing.assert_array_equal(again.X, whole.X)
    np.testing.assert_array_equal(again.objectives, whole.objectives)

    assert_resumes_to(whole, problem, tmp_path, stop_at=48, **options)


def test_the_bound_repair_snaps_near_bound_values_and_nothing_else() -> None:
    """BoundRepair: a continuous value within SNAP of its range of a bound goes onto it; others stay.

    Without it pymoo's operators never reach a bound exactly (its bounded
    polynomial mutation and SBX stay inside), and a front on a bound is found
    a little inside the box.
    """
    from upspu_pin.design.pymoo_problem import PymooProblem
    from upspu_pin.design.pymoo_repair import BoundRepair

    problem = _problem(PROBLEMS["bound"], Parameter("base_angle", choices=(0.0, 60.0)))
    near = 0.5 * SNAP
    X = np.array([
        [0.1 + near * 0.2, 0.15 - near * 0.11, 0.0 + near * 2],  # both near a bound; categorical near 0
        [0.1 + 3 * near * 0.2, 0.04 + 3 * near * 0.11, 2.0 - near * 2],  # just beyond the snap distance
        [0.2, 0.1, 1.5],
    ])
    got = BoundRepair()._do(PymooProblem(problem), X)
    np.testing.assert_array_equal(got[0], [0.1, 0.15, X[0, 2]])
    np.testing.assert_array_equal(got[1:], X[1:])


def test_the_polish_is_pure_within_its_budget_and_never_repeats_a_design() -> None:
    """polish_front: the same archive gives the same bits; at most ``evaluations`` new, distinct designs."""
    problem = _problem(PROBLEMS["bound"])
    rng = np.random.default_rng(23)
    X = np.column_stack([rng.uniform(0.1, 0.3, 12), rng.uniform(0.04, 0.15, 12)])
    archive = [evaluate_design(problem, x) for x in X]
    one = polish_front(problem, archive, evaluations=10)
    two = polish_front(problem, archive, evaluations=10)
    assert len(one) == 10 and len(archive) == 12
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.objectives, b.objectives)
    keys = [e.x.tobytes() for e in [*archive, *one]]
    assert len(set(keys)) == len(keys)
    for e in one:
        assert (problem.lower <= e.x).all() and (e.x <= problem.upper).all()
    assert polish_front(problem, archive, evaluations=0) == []


def test_the_polish_leaves_categorical_parameters_alone() -> None:
    """A categorical parameter (here ``base_angle`` from two choices) keeps its front designs' choices."""
    problem = _problem(PROBLEMS["bound"], Parameter("base_angle", choices=(0.0, 60.0)))
    rng = np.random.default_rng(5)
    X = np.column_stack([rng.uniform(0.1, 0.3, 10), rng.uniform(0.04, 0.15, 10), rng.integers(0, 2, 10)])
    archive = [evaluate_design(problem, x) for x in X]
    chosen = {float(e.x[2]) for e in archive}
    new = polish_front(problem, archive, evaluations=8)
    assert new and {float(e.x[2]) for e in new} <= chosen
    assert all(float(e.x[2]).is_integer() for e in new)


@pytest.mark.slow
def test_a_dask_client_gives_the_same_polished_run() -> None:
    """The polish evaluates on the client too, with the same designs and figures as in-process."""
    assert_a_client_gives_the_same_run(_problem(PROBLEMS["bound"]), evaluations=60, population=4, seed=7)
