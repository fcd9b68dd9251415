"""One design's figures over the task workspace: objectives and constraints of a :class:`DesignProblem`.

A design is built from the family xacro (:func:`upspu_pin.load` with the
variant's parameters and the design's), or fast by moving a template's
attachment points when the problem allows it
(:func:`upspu_pin.design.builder.design_robot`), swept once over the task workspace
(:func:`upspu_pin.sweep`; its default kernel picks by the workspace's size alone, so a seeded
run's figures never depend on what happens to be compiled), and reduced to the figures the
problem asks for: the compliance indices and the GCI from that sweep
(:mod:`upspu_pin.design.indices`), the clearances and the installation radius
at its valid poses (:mod:`upspu_pin.design.clearance`), the lowest natural
frequency there (:func:`upspu_pin.dynamics.frequency_map`, pose by pose, the
costly one). A design that cannot be built, or whose workspace has no valid
pose, is *failed*: it carries the error's text and counts as infeasible.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from upspu_pin.batch import SweepRequest, SweepResult, sweep
from upspu_pin.design.builder import design_robot
from upspu_pin.design.clearance import clearances, installation_radius
from upspu_pin.design.indices import indices_from_sweep, require_valid_poses
from upspu_pin.design.problem import COMPLIANCE_OBJECTIVES, CONSTRAINTS, DesignProblem
from upspu_pin.dynamics.maps import frequency_map
from upspu_pin.errors import UnknownNameError, UpspuError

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

    Raises:
        UnknownNameError: An objective or constraint that no figure computes
            (a problem built around its checks); a design that fails is not an error.
    """
    x = problem.canonical(np.array(x, dtype=float))
    for o in problem.objectives:
        if o.name not in _OBJECTIVE_FIGURES:
            raise UnknownNameError("objective", str(o.name), tuple(_OBJECTIVE_FIGURES))
    for con in problem.constraints:
        if con.name not in _CONSTRAINT_FIGURES:
            raise UnknownNameError("constraint", str(con.name), tuple(_CONSTRAINT_FIGURES))
    try:
        values, limits = _figures(problem, x)
    except UpspuError as exc:
        k, c = len(problem.objectives), len(problem.constraints)
        return evaluation_of(problem, x, np.full(k, np.nan), np.full(c, np.nan), error=str(exc))
    return evaluation_of(problem, x, np.array(values), np.array(limits))


def evaluation_of(problem: DesignProblem, x: np.ndarray, objectives: np.ndarray, constraints: np.ndarray,
                  *, error: str = "") -> DesignEvaluation:
    """The evaluation of design ``x`` with these figures (its F and G derived), or a failed one.

    The one rule for F and G: :func:`evaluate_design` and a resumed run
    (:mod:`upspu_pin.design.optimize`) both build evaluations here.

    Args:
        problem: The problem.
        x: (d,) the design (categorical values as choice indices).
        objectives: (k,) objective values in their own sense (NaN if failed).
        constraints: (c,) constraint values (NaN if failed).
        error: Why the design failed, or ``""``.
    """
    if error:
        k, c = len(problem.objectives), len(problem.constraints)
        return DesignEvaluation(x=x, objectives=objectives, constraints=constraints, F=np.full(k, FAILED),
                                G=np.concatenate([[1.0], np.full(c, FAILED)]), error=error)
    F = np.array([-v if o.sense == "max" else v for o, v in zip(problem.objectives, objectives)])
    G = np.array([0.0] + [
        (con.bound - v) if CONSTRAINTS[con.name][0] == "min" else (v - con.bound)
        for con, v in zip(problem.constraints, constraints)
    ])
    return DesignEvaluation(x=x, objectives=objectives, constraints=constraints, F=F, G=G)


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


class _Figures:
    """What one design's figures are computed from, each computed once when first asked for."""

    def __init__(self, problem: DesignProblem, x: np.ndarray) -> None:
        design = problem.design(x)
        self.problem = problem
        self.robot = design_robot(problem.variant, design, fast=problem.fast_build)
        # design_robot has parsed and checked the design's parameters: parse them again only to read
        # a leg radius that the design varies.
        self.leg_radius = (problem.base.replace(**design).leg_radius if "leg_radius" in design
                           else problem.base.leg_radius)
        models = tuple(o.model for o in problem.objectives if o.name in COMPLIANCE_OBJECTIVES)
        request = _request(float(problem.k), float(problem.c), models)
        self.result: SweepResult = sweep(self.robot, problem.workspace_of(design), request)
        self._valid: np.ndarray | None = None
        self._clearance: Any = None
        self._radius: float | None = None

    def valid_poses(self) -> np.ndarray:
        """The valid poses (an error if there is none)."""
        if self._valid is None:
            self._valid = np.asarray(self.result.q)[require_valid_poses(self.result)]  # or raises
        return self._valid

    def geometry(self) -> Any:
        """The clearances at the valid poses."""
        if self._clearance is None:
            self._clearance = clearances(self.robot, self.valid_poses(), leg_radius=self.leg_radius)
        return self._clearance

    def radius(self) -> float:
        """The installation-space radius over the valid poses [m] (without the clearances, unless known)."""
        if self._clearance is not None:
            return float(self._clearance.max_installation_radius)
        if self._radius is None:
            self._radius = float(installation_radius(self.robot, self.valid_poses(),
                                                     leg_radius=self.leg_radius).max())
        return self._radius


@functools.lru_cache(maxsize=64)
def _request(k: float, c: float, models: tuple[str, ...]) -> SweepRequest:
    """The sweep request of a problem's designs (frozen: built once, shared by every design and thread)."""
    return SweepRequest(k=k, c=c, limits=True, models=models)


def _index(key: str) -> Callable[[_Figures, Any], float]:
    def figure(f: _Figures, o: Any) -> float:
        measure = o.measure if o.name in COMPLIANCE_OBJECTIVES else "trace"  # the others read no measure
        ix = indices_from_sweep(f.result, model=o.model, measure=measure, percentile=o.percentile)
        return float(getattr(ix, key))
    return figure


#: How each objective of :data:`~upspu_pin.design.problem.OBJECTIVES` is computed.
_OBJECTIVE_FIGURES: dict[str, Callable[[_Figures, Any], float]] = {
    "worst_compliance": _index("worst"),
    "mean_compliance": _index("mean"),
    "percentile_compliance": _index("percentile"),
    "gci": _index("gci"),
    "valid_fraction": _index("valid_fraction"),
    "installation_radius": lambda f, o: f.radius(),
    "lowest_frequency": lambda f, o: float(
        frequency_map(f.robot, f.valid_poses(), k=f.problem.k).lowest_over_workspace),
}
#: How each constraint of :data:`~upspu_pin.design.problem.CONSTRAINTS` is computed.
_CONSTRAINT_FIGURES: dict[str, Callable[[_Figures], float]] = {
    "valid_fraction": lambda f: float(np.mean(f.result.valid)),
    "leg_clearance": lambda f: float(f.geometry().min_leg_leg),
    "column_clearance": lambda f: float(f.geometry().min_leg_column),
    "installation_radius": lambda f: f.radius(),
}


def _figures(problem: DesignProblem, x: np.ndarray) -> tuple[list[float], list[float]]:
    figures = _Figures(problem, x)
    values = [_OBJECTIVE_FIGURES[o.name](figures, o) for o in problem.objectives]
    limits = [_CONSTRAINT_FIGURES[c.name](figures) for c in problem.constraints]
    return values, limits
