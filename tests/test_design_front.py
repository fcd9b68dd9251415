"""The optimiser's Pareto front against a brute-force grid's, at ten times fewer evaluations (issue 13).

Also the single-objective route against the grid's best design.
"""

from __future__ import annotations

import numpy as np
import pytest

from upspu_pin.design.evaluate import evaluate_designs
from upspu_pin.design.optimize import optimize, pareto_front
from upspu_pin.design.problem import DesignProblem, Objective, Parameter

#: A brute-force grid and full optimiser runs: a minute and more.
pytestmark = pytest.mark.slow

pytest.importorskip("pymoo")

#: Grid points per parameter: 100 x 100 = 10 000 brute-force designs.
GRID = 100


def _problem(*objectives: Objective) -> DesignProblem:
    objectives = objectives or (Objective("worst_compliance"),)
    z = np.linspace(0.6, 1.0, 3)
    a = np.radians(np.linspace(-20, 20, 3))
    workspace = np.array(np.meshgrid(z, a, a, indexing="ij")).reshape(3, -1).T  # 27 task poses
    return DesignProblem("3ups_pu", parameters=(Parameter("rb", 0.1, 0.3), Parameter("rp", 0.04, 0.15)),
                         objectives=objectives, workspace=workspace)


@pytest.fixture(scope="module")
def grid() -> tuple[DesignProblem, np.ndarray, np.ndarray]:
    """The brute force: every design of a GRID x GRID grid over (rb, rp) (swept together, as one by one)."""
    problem = _problem(Objective("worst_compliance"), Objective("installation_radius"))
    rb = np.linspace(0.1, 0.3, GRID)
    rp = np.linspace(0.04, 0.15, GRID)
    X = np.array(np.meshgrid(rb, rp, indexing="ij")).reshape(2, -1).T
    evaluations = evaluate_designs(problem, X)
    assert all(e.feasible for e in evaluations)
    return problem, X, np.array([e.objectives for e in evaluations])


def test_the_front_matches_a_brute_force_grid_at_ten_times_fewer_evaluations(
        grid: tuple[DesignProblem, np.ndarray, np.ndarray]) -> None:
    """Every grid-front point is within 1 % of a found point, in normalised objective space.

    Problem: the 3UPS-PU, rb in [0.1, 0.3] m and rp in [0.04, 0.15] m,
    minimise the worst-case TSM compliance trace over 27 task poses and the
    installation-space radius. Reference: the non-dominated designs of a
    100 x 100 grid (10 000 evaluations; 46 front points). Optimiser:
    NSGA-II, population 16, 1000 evaluations (10x fewer), seed 0; its front is
    the non-dominated set of every design it evaluated.

    "Within 1 %": each objective is divided by its range over the grid's front
    (max - min, both objectives minimised), and the Euclidean distance from a
    grid-front point to the nearest point of the found front is at most 0.01.
    This is a plain distance: a found point better than the grid's by more than
    1 % would fail it too. Measured on seeds 0-11: the largest distance is
    0.0048-0.0080; with the bound repair and the polish (issue 23), 0.0021-0.0042.
    """
    problem, _, objectives = grid
    reference = objectives[pareto_front(objectives)]
    assert len(reference) >= 30  # a front, not a corner
    run = optimize(problem, evaluations=1000, population=16, seed=0)
    assert len(run.X) <= len(objectives) // 10
    found = run.front_objectives
    scale = reference.max(axis=0) - reference.min(axis=0)
    distance = np.sqrt((((found[None, :, :] - reference[:, None, :]) / scale) ** 2).sum(axis=2)).min(axis=1)
    assert distance.max() <= 0.01, f"grid-front points off by up to {distance.max():.4f}"


def test_the_single_objective_route_finds_the_grid_optimum() -> None:
    """DE on the worst-case compliance alone beats a 50 x 50 grid at 10x fewer evaluations.

    Parameters rp in [0.04, 0.15] m and platform_angle in [0, 120] deg (the
    optimum has an interior angle, near 29 deg). DE's best design, after 250
    evaluations, is at least as good as the grid's best (2500 evaluations) to
    1e-3 relative.
    """
    problem = DesignProblem("3ups_pu", parameters=(Parameter("rp", 0.04, 0.15),
                                                   Parameter("platform_angle", 0.0, 120.0)),
                            objectives=(Objective("worst_compliance"),), workspace=_problem().workspace)
    rp, angle = np.linspace(0.04, 0.15, 50), np.linspace(0.0, 120.0, 50)
    X = np.array(np.meshgrid(rp, angle, indexing="ij")).reshape(2, -1).T
    values = np.array([e.objectives[0] for e in evaluate_designs(problem, X)])
    run = optimize(problem, evaluations=250, population=20, seed=3)
    assert run.algorithm == "de" and len(run.X) <= len(X) // 10
    best = run.objectives[run.best, 0]
    assert best <= values.min() * (1 + 1e-3), (best, values.min(), X[values.argmin()], run.X[run.best])
    assert 5.0 < run.X[run.best, 1] < 115.0  # an interior angle, not a corner of the box
    assert best == run.objectives[run.feasible, 0].min()
