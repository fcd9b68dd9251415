"""pymoo's view of a :class:`DesignProblem` (imported only by the optimiser, pymoo needed).

The adapter evaluates the designs pymoo asks for, and can *replay* a
checkpoint: given the designs and figures a run already evaluated, it hands
them back, in order, instead of evaluating them again, after checking that
pymoo asked for exactly those designs (bit for bit). This is how
:func:`upspu_pin.design.optimize` resumes a run from data alone.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pymoo.core.problem import Problem  # type: ignore[import-untyped]

from upspu_pin.design.evaluate import DesignEvaluation, evaluate_designs
from upspu_pin.design.problem import DesignProblem


class ReplayMismatchError(Exception):
    """pymoo asked for other designs than the checkpoint holds (raised to the optimiser).

    Attributes:
        index: The evaluation (into the checkpoint) that differs.
    """

    def __init__(self, index: int) -> None:
        self.index = index
        super().__init__(index)


class PymooProblem(Problem):  # type: ignore[misc]
    """Evaluates pymoo's designs with :func:`evaluate_designs`; keeps the last batch's evaluations.

    Attributes:
        design_problem: The problem.
        client: A Dask client or None.
        asked: The designs of the last batch, as pymoo gave them ((P, d) search values).
        evaluated: The evaluations of the last batch.
        replay: Designs and evaluations still to hand back instead of evaluating
            (``(asked row, evaluation)`` pairs, in evaluation order).
        replayed: How many have been handed back.
    """

    def __init__(self, problem: DesignProblem) -> None:
        super().__init__(n_var=len(problem.parameters), n_obj=len(problem.objectives),
                         n_ieq_constr=1 + len(problem.constraints), xl=problem.lower, xu=problem.upper)
        self.design_problem = problem
        self.client: Any = None
        self.asked = np.zeros((0, len(problem.parameters)))
        self.evaluated: list[DesignEvaluation] = []
        self.replay: list[tuple[np.ndarray, DesignEvaluation]] = []
        self.replayed = 0

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        X = np.array(X, dtype=float)
        take = min(len(X), len(self.replay) - self.replayed)
        old: list[DesignEvaluation] = []
        for row, (asked, evaluation) in zip(X[:take], self.replay[self.replayed:self.replayed + take]):
            if row.tobytes() != asked.tobytes():
                raise ReplayMismatchError(self.replayed + len(old))
            old.append(evaluation)
        self.replayed += take
        new = evaluate_designs(self.design_problem, X[take:], client=self.client) if take < len(X) else []
        self.asked, self.evaluated = X, old + new
        out["F"] = np.array([e.F for e in self.evaluated])
        out["G"] = np.array([e.G for e in self.evaluated])
