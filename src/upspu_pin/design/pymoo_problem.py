"""pymoo's view of a :class:`DesignProblem` (imported only by the optimiser, pymoo needed).

A module-level class, so that a checkpoint (a pickled pymoo algorithm holding
it) can be read back.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pymoo.core.problem import Problem  # type: ignore[import-untyped]

from upspu_pin.design.evaluate import DesignEvaluation, evaluate_designs
from upspu_pin.design.problem import DesignProblem


class PymooProblem(Problem):  # type: ignore[misc]
    """Evaluates pymoo's designs with :func:`evaluate_designs`; keeps the last batch's evaluations.

    Attributes:
        design_problem: The problem.
        client: A Dask client or None (not pickled).
        evaluated: The evaluations of the last batch (not pickled).
    """

    def __init__(self, problem: DesignProblem) -> None:
        super().__init__(n_var=len(problem.parameters), n_obj=len(problem.objectives),
                         n_ieq_constr=1 + len(problem.constraints), xl=problem.lower, xu=problem.upper)
        self.design_problem = problem
        self.client: Any = None
        self.evaluated: list[DesignEvaluation] = []

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        self.evaluated = evaluate_designs(self.design_problem, X, client=self.client)
        out["F"] = np.array([e.F for e in self.evaluated])
        out["G"] = np.array([e.G for e in self.evaluated])

    def __getstate__(self) -> dict[str, Any]:
        state = self.__dict__.copy()
        state["client"], state["evaluated"] = None, []
        return state
