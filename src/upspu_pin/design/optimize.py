"""Multi-objective design optimisation with pymoo's NSGA-II: seeded, checkpointed, resumable.

:func:`optimize` runs NSGA-II (Deb et al., IEEE Trans. Evol. Comput. 6(2),
182–197, 2002, as implemented by pymoo) over a :class:`DesignProblem`, one
generation at a time (pymoo's ask and tell). Each generation's designs are
evaluated by :func:`~upspu_pin.design.evaluate.evaluate_designs`, in-process
or on a Dask client. After every generation the whole state (the algorithm
with its random generator, every evaluated design, the history) is pickled
atomically to ``checkpoint``; a later call with ``resume=True`` continues
from there, and gives the same result as an uninterrupted run with the same
seed. pymoo is an optional dependency (``pip install 'upspu-pin[design]'``).
"""

from __future__ import annotations

import hashlib
import os
import pickle
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from upspu_pin.design.evaluate import DesignEvaluation
from upspu_pin.design.problem import DesignProblem
from upspu_pin.errors import MissingDependencyError, ModelFileError, ParameterError
from upspu_pin.io.atomic import atomic_write_bytes

_FORMAT = "upspu-pin design checkpoint 1"


@dataclass(frozen=True, eq=False)
class OptimizationResult:
    """Every evaluated design, the Pareto front and the history of a run.

    Attributes:
        problem: The problem.
        X: (E, d) every evaluated design, in evaluation order, columns ``parameter_names``.
        objectives: (E, k) their objective values, each in its own sense (NaN if failed).
        constraints: (E, c) their constraint values (NaN if failed).
        feasible: (E,) built and within every constraint.
        errors: (E,) why a design failed, or ``""``.
        front: Indices (into X) of the feasible non-dominated designs, sorted by the first objective.
        history: Per generation: evaluations so far, the front's size and each
            objective's best feasible value.
        seed: The seed.
        parameter_names: Names of the columns of X.
        objective_names: Names of the columns of ``objectives``.
    """

    problem: DesignProblem
    X: np.ndarray
    objectives: np.ndarray
    constraints: np.ndarray
    feasible: np.ndarray
    errors: tuple[str, ...]
    front: np.ndarray
    history: tuple[dict[str, object], ...]
    seed: int
    parameter_names: tuple[str, ...]
    objective_names: tuple[str, ...]

    @property
    def front_X(self) -> np.ndarray:
        """(P, d) the Pareto-optimal designs."""
        out: np.ndarray = self.X[self.front]
        return out

    @property
    def front_objectives(self) -> np.ndarray:
        """(P, k) their objective values."""
        out: np.ndarray = self.objectives[self.front]
        return out


def pareto_front(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``F`` (all objectives minimised).

    A row is dominated when another is no worse in every objective and better
    in one. Duplicated rows are kept once (the first).
    """
    F = np.asarray(F, dtype=float)
    keep = []
    for i in range(len(F)):
        no_worse = (F[i] >= F).all(axis=1)
        better = (F[i] > F).any(axis=1)
        dominated = (no_worse & better).any()
        duplicate = bool(((F[:i] == F[i]).all(axis=1)).any())
        if not dominated and not duplicate:
            keep.append(i)
    return np.array(keep, dtype=int)


def _pymoo() -> tuple[Any, Any]:
    """NSGA-II and our pymoo problem class, imported lazily (pymoo is optional)."""
    try:
        from pymoo.algorithms.moo.nsga2 import NSGA2  # type: ignore[import-untyped]

        from upspu_pin.design.pymoo_problem import PymooProblem
    except ImportError as exc:
        raise MissingDependencyError("pymoo", "design", "the design optimiser") from exc
    return NSGA2, PymooProblem


def _fingerprint(problem: DesignProblem, seed: int, population: int, evaluations: int) -> str:
    spaces = problem.workspace if isinstance(problem.workspace, dict) else {"": problem.workspace}
    text = repr((problem.variant, problem.parameters, problem.objectives, problem.constraints,
                 problem.k, problem.c, sorted((c, w.tobytes()) for c, w in spaces.items()), seed,
                 population, evaluations))
    return hashlib.sha256(text.encode()).hexdigest()


def optimize(
    problem: DesignProblem,
    *,
    evaluations: int = 1000,
    population: int = 40,
    seed: int = 0,
    checkpoint: str | os.PathLike[str] | None = None,
    resume: bool = False,
    client: Any = None,
    progress: Callable[[int, int], None] | None = None,
) -> OptimizationResult:
    """Run NSGA-II on ``problem`` (see the module).

    Args:
        problem: The problem.
        evaluations: Design evaluations in all (the last generation may pass it by less than a population).
        population: NSGA-II's population size.
        seed: The random seed; the same seed gives the same run.
        checkpoint: A file for the state after each generation, or None.
        resume: Continue from ``checkpoint`` if it exists (it must be of this
            problem, seed, population and evaluations).
        client: A Dask ``distributed.Client`` to evaluate each generation on, or None.
        progress: Called as ``progress(evaluations_done, evaluations)`` after each generation.

    Raises:
        MissingDependencyError: pymoo is not installed.
        ParameterError: Bad ``evaluations``, ``population`` or ``seed``, or
            ``resume`` without ``checkpoint``, or a checkpoint of another run.
        ModelFileError: The checkpoint cannot be read.
    """
    for name, value, least in (("evaluations", evaluations, 1), ("population", population, 2),
                               ("seed", seed, 0)):
        if not (isinstance(value, int) and not isinstance(value, bool) and value >= least):
            raise ParameterError(name, value, f"an integer >= {least}")
    if resume and checkpoint is None:
        raise ParameterError("resume", resume, "a checkpoint file to resume from")
    NSGA2, PymooProblem = _pymoo()
    key = _fingerprint(problem, seed, population, evaluations)
    path = Path(checkpoint) if checkpoint is not None else None
    if resume and path is not None and path.exists():
        algorithm, archive, history = _load(path, key)
    else:
        algorithm = NSGA2(pop_size=population)
        algorithm.setup(PymooProblem(problem), termination=("n_evals", evaluations), seed=seed)
        archive, history = [], []
    adapter = algorithm.problem
    adapter.client = client
    while algorithm.has_next():
        pop = algorithm.ask()
        algorithm.evaluator.eval(adapter, pop)
        algorithm.tell(infills=pop)
        archive.extend(adapter.evaluated)
        history.append(_summary(problem, archive))
        if path is not None:
            atomic_write_bytes(path, pickle.dumps({"format": _FORMAT, "key": key, "algorithm": algorithm,
                                                   "archive": archive, "history": history}))
        if progress is not None:
            progress(len(archive), evaluations)
    return _result(problem, archive, history, seed)


def _load(path: Path, key: str) -> tuple[Any, list[DesignEvaluation], list[dict[str, object]]]:
    try:
        state = pickle.loads(path.read_bytes())  # our own checkpoint file
    except (OSError, pickle.UnpicklingError, EOFError, AttributeError) as exc:
        raise ModelFileError(str(path), f"cannot read the checkpoint: {exc}") from exc
    if not isinstance(state, dict) or state.get("format") != _FORMAT:
        raise ModelFileError(str(path), "not a upspu-pin design checkpoint")
    if state["key"] != key:
        raise ParameterError("checkpoint", str(path), "a checkpoint of this problem, seed, population "
                             "and evaluations (it is of another run)")
    return state["algorithm"], state["archive"], state["history"]


def _minimised(problem: DesignProblem, objectives: np.ndarray) -> np.ndarray:
    signs = np.array([-1.0 if o.sense == "max" else 1.0 for o in problem.objectives])
    out: np.ndarray = objectives * signs
    return out


def _summary(problem: DesignProblem, archive: list[DesignEvaluation]) -> dict[str, object]:
    feasible = [e for e in archive if e.feasible]
    best: dict[str, float | None] = {}
    for j, o in enumerate(problem.objectives):
        column = [float(e.objectives[j]) for e in feasible]
        best[o.name] = (max(column) if o.sense == "max" else min(column)) if column else None
    front = pareto_front(np.array([e.F for e in feasible])) if feasible else np.array([], dtype=int)
    return {"evaluations": len(archive), "front_size": len(front), "best": best}


def _result(problem: DesignProblem, archive: list[DesignEvaluation], history: list[dict[str, object]],
            seed: int) -> OptimizationResult:
    X = np.array([e.x for e in archive])
    objectives = np.array([e.objectives for e in archive])
    feasible = np.array([e.feasible for e in archive], dtype=bool)
    candidates = np.flatnonzero(feasible)
    front = candidates[pareto_front(_minimised(problem, objectives[candidates]))] if len(candidates) \
        else np.array([], dtype=int)
    front = front[np.argsort(objectives[front, 0], kind="stable")]
    return OptimizationResult(
        problem=problem, X=X, objectives=objectives,
        constraints=np.array([e.constraints for e in archive]).reshape(len(archive), -1),
        feasible=feasible, errors=tuple(e.error for e in archive), front=front,
        history=tuple(history), seed=seed,
        parameter_names=tuple(p.name for p in problem.parameters),
        objective_names=tuple(o.name for o in problem.objectives),
    )
