"""Design optimisation: time per design evaluation, and 5 parameters x 2000 evaluations on Dask.

Run: ``python benchmarks/bench_design.py [--evaluations 2000] [--workers 2] [--population 40]``.

1. CPU time per design evaluation on the 3UPS-PU, one by one
   (:func:`upspu_pin.design.evaluate.evaluate_design`) and many at once
   (:func:`~upspu_pin.design.evaluate.evaluate_designs`, which sweeps a
   fast-route problem's designs together), for a 2-, 27- and 75-pose task workspace:

   * the fast build (attachment parameters only, compliance and installation
     radius, with and without the leg clearance: a template's points moved,
     :mod:`upspu_pin.design.builder`);
   * the xacro build (a stroke parameter, so every design runs xacro);
   * the lowest natural frequency as well (xacro build, frequencies pose by pose).

2. An optimisation of 5 parameters (rb, rp, base_angle, platform_angle,
   platform_stagger), worst-case compliance against installation radius,
   NSGA-II, ``--evaluations`` designs, on a ``dask.distributed.LocalCluster``
   of ``--workers`` worker processes (one thread each), then in-process for
   comparison (``--no-in-process`` skips it).

Figures are printed, not asserted: the machine may be shared and noisy.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import upspu_pin as up
from upspu_pin.design.evaluate import evaluate_design, evaluate_designs


def _workspace(tilts: int) -> np.ndarray:
    z = np.linspace(0.6, 1.0, 3)
    a = np.radians(np.linspace(-20, 20, tilts))
    return np.array(np.meshgrid(z, a, a, indexing="ij")).reshape(3, -1).T


def _per_design(problem: up.DesignProblem, rng: np.random.Generator, count: int) -> tuple[float, float]:
    """Seconds per design, one by one (:func:`evaluate_design`) and together (:func:`evaluate_designs`).

    CPU time of this process, the best of three runs of each, alternating.
    """
    X = problem.lower + rng.uniform(size=(count, len(problem.parameters))) * (problem.upper - problem.lower)
    evaluate_design(problem, X[0])  # the template, the kernels' compilation
    alone, together = [], []
    for _ in range(3):
        start = time.process_time()
        for x in X:
            evaluate_design(problem, x)
        alone.append((time.process_time() - start) / count)
        start = time.process_time()
        evaluate_designs(problem, X)
        together.append((time.process_time() - start) / count)
    return min(alone), min(together)


def per_design_times(count: int) -> None:
    """Print the time per design evaluation of each build and workspace."""
    rng = np.random.default_rng(0)
    attach = (up.Parameter("rb", 0.1, 0.3), up.Parameter("rp", 0.04, 0.15))
    stroke = (up.Parameter("rb", 0.1, 0.3), up.Parameter("leg_max", 1.3, 1.5))
    cheap = (up.Objective("worst_compliance"), up.Objective("installation_radius"))
    dynamic = (up.Objective("worst_compliance"), up.Objective("lowest_frequency"))
    clearance = (up.Constraint("leg_clearance", 0.01),)
    print("CPU time per design evaluation (3ups_pu), one by one / evaluate_designs (best of 3):")
    for tilts in (0, 3, 5):
        Q = _workspace(tilts) if tilts else np.array([[0.6, 0.35, 0.0], [1.0, 0.0, -0.35]])
        for label, params, objectives, constraints in (
                ("fast build, compliance + radius", attach, cheap, ()),
                ("fast build, compliance + radius, leg clearance", attach, cheap, clearance),
                ("xacro build, compliance + radius", stroke, cheap, ()),
                ("xacro build, compliance + lowest frequency", attach, dynamic, ())):
            if not tilts and not label.startswith("fast"):
                continue
            problem = up.DesignProblem("3ups_pu", parameters=params, objectives=objectives,
                                       constraints=constraints, workspace=Q)
            alone, together = _per_design(problem, rng, 400 if problem.fast_build else 15)
            print(f"  {len(Q):3d} poses, {label:48s} {alone * 1e3:7.2f} / {together * 1e3:7.2f} ms")


def optimisation(evaluations: int, workers: int, population: int, in_process: bool) -> None:
    """Print the wall time of the 5-parameter optimisation on a LocalCluster (and in-process)."""
    from dask.distributed import Client, LocalCluster

    problem = up.DesignProblem(
        "3ups_pu",
        parameters=(up.Parameter("rb", 0.1, 0.3), up.Parameter("rp", 0.04, 0.15),
                    up.Parameter("base_angle", 0.0, 120.0), up.Parameter("platform_angle", 0.0, 120.0),
                    up.Parameter("platform_stagger", -30.0, 30.0)),
        objectives=(up.Objective("worst_compliance"), up.Objective("installation_radius")),
        workspace=_workspace(3),
    )
    print(f"optimisation: 5 parameters, {evaluations} evaluations, NSGA-II population {population}, "
          f"{len(problem.workspace)} poses")  # type: ignore[arg-type]
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        start = time.perf_counter()
        there = up.optimize(problem, evaluations=evaluations, population=population, seed=1, client=client)
        seconds = time.perf_counter() - start
    print(f"  LocalCluster, {workers} workers: {seconds:7.1f} s ({seconds / len(there.X) * 1e3:.2f} ms per "
          f"design), {len(there.front)} designs on the front")
    if in_process:
        start = time.perf_counter()
        here = up.optimize(problem, evaluations=evaluations, population=population, seed=1)
        seconds = time.perf_counter() - start
        same = np.array_equal(here.X, there.X) and np.array_equal(here.objectives, there.objectives)
        print(f"  in-process:           {seconds:7.1f} s ({seconds / len(here.X) * 1e3:.2f} ms per design); "
              f"same run as on the cluster: {same}")


def main() -> None:
    """Parse the options and run both parts."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--evaluations", type=int, default=2000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--population", type=int, default=40)
    parser.add_argument("--no-in-process", action="store_true")
    args = parser.parse_args()
    per_design_times(40)
    optimisation(args.evaluations, args.workers, args.population, not args.no_in_process)


if __name__ == "__main__":
    main()
