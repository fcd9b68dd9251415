"""One design's figures over the task workspace: objectives and constraints of a :class:`DesignProblem`.

A design is built from the family xacro (:func:`upspu_pin.load` with the
variant's parameters and the design's), or fast by moving a template's
attachment points when the problem allows it
(:func:`upspu_pin.design.builder.design_robot`), swept once over the task workspace
(:func:`upspu_pin.sweep`, the batch kernels), and reduced to the figures the
problem asks for: the compliance indices and the GCI from that sweep
(:mod:`upspu_pin.design.indices`), the clearances and the installation radius
at its valid poses (:mod:`upspu_pin.design.clearance`), the lowest natural
frequency there (:func:`upspu_pin.dynamics.frequency_map`, pose by pose, the
costly one). A design that cannot be built, or whose workspace has no valid
pose, is *failed*: it carries the error's text and counts as infeasible.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from upspu_pin.batch import sweep
from upspu_pin.design.builder import design_robot
from upspu_pin.design.clearance import clearances
from upspu_pin.design.indices import indices_from_sweep
from upspu_pin.design.problem import CONSTRAINTS, DesignProblem
from upspu_pin.dynamics.maps import frequency_map
from upspu_pin.errors import UpspuError

#: Objective value given to a failed design (minimisation form): worse than any real one.
FAILED = 1e30


@dataclass(frozen=True)
class DesignEvaluation:
    """The figures of one design.

    Attributes:
        x: (d,) the parameter values, in the problem's ``parameters`` order (a
            categorical parameter's choice index).
        objectives: (k,) objective values in their own sense and unit (NaN if failed).
        constraints: (c,) constraint values in their own unit (NaN if failed).
        F: (k,) objectives in minimisation form (negated for ``"max"``; FAILED if failed).
        G: (1 + c,) constraint violations, feasible when all <= 0; G[0] is 1 for a failed design.
        error: Why the design failed, or ``""``.
    """

    x: np.ndarray
    objectives: np.ndarray
    constraints: np.ndarray
    F: np.ndarray
    G: np.ndarray
    error: str = ""

    @property
    def feasible(self) -> bool:
        """The design was built and meets every constraint."""
        return bool((self.G <= 0).all())


def evaluate_design(problem: DesignProblem, x: Sequence[float] | np.ndarray) -> DesignEvaluation:
    """Evaluate the design ``x`` of ``problem`` (see the module).

    Args:
        problem: The problem.
        x: (d,) search values, in ``problem.parameters`` order (see
            :meth:`~upspu_pin.design.problem.Parameter.decode` for categorical ones).
    """
    x = problem.canonical(np.array(x, dtype=float))
    try:
        values, limits = _figures(problem, x)
    except UpspuError as exc:
        k, c = len(problem.objectives), len(problem.constraints)
        return DesignEvaluation(
            x=x, objectives=np.full(k, np.nan), constraints=np.full(c, np.nan),
            F=np.full(k, FAILED), G=np.concatenate([[1.0], np.full(c, FAILED)]), error=str(exc),
        )
    F = np.array([-v if o.sense == "max" else v for o, v in zip(problem.objectives, values)])
    G = np.array([0.0] + [
        (con.bound - v) if CONSTRAINTS[con.name][0] == "min" else (v - con.bound)
        for con, v in zip(problem.constraints, limits)
    ])
    return DesignEvaluation(x=x, objectives=np.array(values), constraints=np.array(limits), F=F, G=G)


def evaluate_designs(problem: DesignProblem, X: np.ndarray, *, client: Any = None) -> list[DesignEvaluation]:
    """Evaluate many designs: in-process, or on a Dask ``distributed.Client``.

    Args:
        problem: The problem.
        X: (P, d) designs.
        client: A Dask client, or None to evaluate here, one after another.
    """
    rows = [np.array(row, dtype=float) for row in np.asarray(X, dtype=float)]
    if client is None:
        return [evaluate_design(problem, row) for row in rows]
    scattered = client.scatter(problem, broadcast=True, hash=False)  # a fresh key per batch
    futures = client.map(evaluate_design, [scattered] * len(rows), rows, pure=False)
    return list(client.gather(futures))


def _figures(problem: DesignProblem, x: np.ndarray) -> tuple[list[float], list[float]]:
    design = problem.design(x)
    robot = design_robot(problem.variant, design, fast=problem.fast_build)
    leg_radius = problem.base.replace(**design).leg_radius
    # The default kernel: "auto" picks by the workspace's size alone (batch/kernels.py), so a
    # seeded run's figures never depend on what happens to be compiled or loaded.
    result = sweep(robot, problem.workspace_of(design), k=problem.k, c=problem.c, limits=True)
    cache: dict[str, Any] = {}

    def valid_poses() -> np.ndarray:
        if "valid" not in cache:
            indices_from_sweep(result)  # raises if no pose is valid
            cache["valid"] = np.asarray(result.q)[np.asarray(result.valid)]
        out: np.ndarray = cache["valid"]
        return out

    def geometry() -> Any:
        if "clearance" not in cache:
            cache["clearance"] = clearances(robot, valid_poses(), leg_radius=leg_radius)
        return cache["clearance"]

    values = []
    for o in problem.objectives:
        if o.name in ("worst_compliance", "mean_compliance", "percentile_compliance", "gci",
                      "valid_fraction"):
            ix = indices_from_sweep(result, model=o.model, measure=o.measure, percentile=o.percentile)
            key = {"worst_compliance": "worst", "mean_compliance": "mean",
                   "percentile_compliance": "percentile"}.get(o.name, o.name)
            values.append(float(getattr(ix, key)))
        elif o.name == "installation_radius":
            values.append(geometry().max_installation_radius)
        else:  # lowest_frequency
            values.append(frequency_map(robot, valid_poses(), k=problem.k).lowest_over_workspace)
    limits = []
    for con in problem.constraints:
        if con.name == "valid_fraction":
            limits.append(float(np.mean(result.valid)))
        elif con.name == "leg_clearance":
            limits.append(geometry().min_leg_leg)
        elif con.name == "column_clearance":
            limits.append(geometry().min_leg_column)
        else:  # installation_radius
            limits.append(geometry().max_installation_radius)
    return values, limits
