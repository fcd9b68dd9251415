"""Design optimisation with pymoo: NSGA-II for Pareto fronts, DE or a GA for one objective.

:func:`optimize` runs one of pymoo's algorithms over a :class:`DesignProblem`,
one generation at a time (pymoo's ask and tell):

* ``"nsga2"``, NSGA-II (Deb et al., IEEE Trans. Evol. Comput. 6(2),
  182–197, 2002), the reference for Pareto fronts, the default for two
  objectives or more;
* ``"smsemoa"``, SMS-EMOA (Beume et al., Eur. J. Oper. Res. 181(3),
  1653–1669, 2007), steady-state and hypervolume-driven;
* ``"de"``, differential evolution (Storn & Price, J. Global Optim. 11,
  341–359, 1997; DE/rand/1/bin), the default for one objective;
* ``"ga"``, pymoo's single-objective genetic algorithm.

Whatever the algorithm, the result's front is the non-dominated set of
*every* design evaluated (an archive), not only the last population's. With two objectives or
more and a budget of at least 12.5 generations, the search snaps parameters near a bound onto it
and the last fifth of the evaluations polish the front (:mod:`~upspu_pin.design.polish`, a pure
function of the search's archive, so a resumed run polishes the same). Each generation's designs are
evaluated by :func:`~upspu_pin.design.evaluate.evaluate_designs`, in-process
or on a Dask client.

**Checkpoints are data.** After every generation the designs pymoo asked
for and their figures are written atomically to ``checkpoint``, as JSON text
(:func:`write_checkpoint`): a first line with the format and the SHA-256 of
the rest, then the run's fingerprint (problem, seed, population, evaluations,
algorithm) and the arrays. Nothing in it is code, and nothing in it is run:
it is read with :func:`json.loads`, bounded in size, its checksum and every
field's type and shape checked (:func:`read_checkpoint`). A later call with
``resume=True`` rebuilds the algorithm from the seed and *replays* the run:
pymoo asks again, generation by generation, and is handed the stored
figures instead of new evaluations, each asked design checked against the
stored one bit for bit; then the run goes on. Since pymoo's steps are
deterministic given the seed, a resumed run gives the same bits as an
uninterrupted one, whether the first was stopped by an exception, Ctrl-C,
SIGTERM or SIGKILL (the file is whole either way, at most the generation in
flight is lost).

**Limits.** A run's designs (``evaluations``, and the ``population`` and
``offspring`` pymoo allocates at once) count against the design limit of
:mod:`upspu_pin.batch.budget` (``max_designs``, ``UPSPU_MAX_DESIGNS``),
checked with the other options before any work. pymoo is an optional
dependency (``pip install 'upspu-pin[design]'``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from upspu_pin.batch.budget import check_designs
from upspu_pin.design.evaluate import DesignEvaluation, evaluation_of
from upspu_pin.design.files import read_regular_file
from upspu_pin.design.polish import polish_budget, polish_front
from upspu_pin.design.problem import DesignProblem
from upspu_pin.design.problem_file import RunOptions
from upspu_pin.errors import (
    ConfigurationError,
    MissingDependencyError,
    ModelFileError,
    ParameterError,
    UnknownNameError,
)
from upspu_pin.io.atomic import atomic_write_bytes

#: The first field of a checkpoint's first line.
CHECKPOINT_FORMAT = "upspu-pin design checkpoint 3"
#: The fields of a checkpoint's body.
_FIELDS = ("key", "asked", "objectives", "constraints", "errors")
#: Algorithms: name -> (objectives it takes: "multi", "single" or "any", what it is).
ALGORITHMS: dict[str, tuple[str, str]] = {
    "nsga2": ("any", "NSGA-II (Deb et al. 2002)"),
    "smsemoa": ("multi", "SMS-EMOA (Beume et al. 2007)"),
    "de": ("single", "differential evolution, DE/rand/1/bin (Storn & Price 1997)"),
    "ga": ("single", "pymoo's genetic algorithm"),
}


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
        history: Per generation (and one for the polish, when it ran): evaluations so
            far, the front's size and each objective's best feasible value.
        seed: The seed.
        parameter_names: Names of the columns of X.
        objective_names: Names of the columns of ``objectives``.
        algorithm: The algorithm that ran (a name of :data:`ALGORITHMS`).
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
    algorithm: str = "nsga2"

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

    @property
    def best(self) -> int:
        """Index (into X) of the best feasible design by the first objective.

        Raises:
            ConfigurationError: No design is feasible.
        """
        if not len(self.front):
            raise ConfigurationError(self.objective_names, "at least one feasible design (none was)")
        return int(self.front[0] if self.problem.objectives[0].sense == "min" else self.front[-1])

    def design(self, index: int) -> dict[str, object]:
        """The generator parameters of design ``index`` (into X), categorical values decoded."""
        return self.problem.design(self.X[index])

    def to_dataframe(self, *, front: bool = False) -> Any:
        """Every evaluated design (or, with ``front``, the front's) as a ``pandas.DataFrame``.

        The rows and values of ``evaluations.csv`` (``front.csv``), indexed by
        evaluation number, columns by bare name, units in ``attrs["units"]``
        (:func:`upspu_pin.design.tables.evaluations_frame`).

        Raises:
            MissingDependencyError: pandas is not installed (the ``xarray`` extra).
        """
        from upspu_pin.design.tables import evaluations_frame

        return evaluations_frame(self, front=front)


def pareto_front(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``F`` (all objectives minimised), in row order.

    A row is dominated when another is no worse in every objective and better
    in one. Duplicated rows are kept once (the first). A row holding a NaN
    neither dominates nor is dominated (its comparisons are false), so it is kept.

    The rows are taken in lexicographic order (a stable sort: equal rows in row
    order), where a row's dominators all come before it, and each is compared
    with the front found so far only: one that any of those is no worse than in
    every objective is dominated by it or repeats it. That is the definition's
    answer (a dominated row's dominators include a front row, dominance being
    transitive) at a cost of rows x front size, not rows squared. With one or
    two objectives, that comparison is with the running minimum of the last
    objective: one pass of numpy.
    """
    F = np.asarray(F, dtype=float)
    if F.ndim == 1 and not len(F):  # no rows at all
        return np.array([], dtype=int)
    if F.ndim != 2 or not F.shape[1]:
        raise ParameterError("F", f"an array of shape {F.shape}",
                             "rows of objective values, (rows, objectives) with one objective or more")
    finite = ~np.isnan(F).any(axis=1)
    keep = ~finite
    order = np.flatnonzero(finite)[np.lexsort(F[finite].T[::-1])]
    if F.shape[1] <= 2 and len(order):
        # Every earlier row is no worse in the first objective: a row is kept when it is
        # better in the last than every row before it (the first row always).
        last = F[order, -1]
        keep[order[np.concatenate([[True], last[1:] < np.minimum.accumulate(last)[:-1]])]] = True
        return np.flatnonzero(keep).astype(int)
    kept = np.empty_like(F)
    size = 0
    for i in order:
        if not (kept[:size] <= F[i]).all(axis=1).any():
            kept[size] = F[i]
            size += 1
            keep[i] = True
    return np.flatnonzero(keep).astype(int)


def _pymoo(name: str, population: int, offspring: int | None) -> tuple[Any, Any]:
    """The algorithm and our pymoo problem class, imported lazily (pymoo is optional)."""
    try:
        from upspu_pin.design.pymoo_problem import PymooProblem
        from upspu_pin.design.pymoo_repair import BoundRepair

        if name == "nsga2":
            from pymoo.algorithms.moo.nsga2 import NSGA2  # type: ignore[import-untyped]

            return NSGA2(pop_size=population, n_offsprings=offspring, repair=BoundRepair()), PymooProblem
        if name == "smsemoa":
            from pymoo.algorithms.moo.sms import SMSEMOA  # type: ignore[import-untyped]

            return SMSEMOA(pop_size=population, n_offsprings=offspring, repair=BoundRepair()), PymooProblem
        if name == "de":
            from pymoo.algorithms.soo.nonconvex.de import DE  # type: ignore[import-untyped]

            return DE(pop_size=population, n_offsprings=offspring, repair=BoundRepair()), PymooProblem
        from pymoo.algorithms.soo.nonconvex.ga import GA  # type: ignore[import-untyped]

        return GA(pop_size=population, n_offsprings=offspring, repair=BoundRepair()), PymooProblem
    except ImportError as exc:
        raise MissingDependencyError("pymoo", "design", "the design optimiser") from exc


def _fingerprint(problem: DesignProblem, seed: int, population: int, evaluations: int, *extra: object) -> str:
    spaces = problem.workspaces
    text = repr((problem.variant, problem.parameters, problem.objectives, problem.constraints,
                 problem.k, problem.c, sorted((c, w.tobytes()) for c, w in spaces.items()), seed,
                 population, evaluations, extra))
    return hashlib.sha256(text.encode()).hexdigest()


def optimize(
    problem: DesignProblem,
    run: RunOptions | None = None,
    /,
    *,
    checkpoint: str | os.PathLike[str] | None = None,
    resume: bool = False,
    client: Any = None,
    progress: Callable[[int, int], None] | None = None,
    max_designs: int | None = None,
    **run_options: Any,
) -> OptimizationResult:
    """Optimise ``problem`` (see the module).

    The run's options are one :class:`~upspu_pin.design.problem_file.RunOptions`
    (a problem file's ``[run]`` table), or its fields as keywords:

    * ``evaluations``: design evaluations in all (the last generation is cut to fit), the
      polish's included (:func:`~upspu_pin.design.polish.polish_budget`); default 400;
    * ``population``: the population size. 16 is a good size for 2 parameters
      and budgets of some 1000 evaluations (``tests/test_design_front.py``);
    * ``offspring``: designs per generation (default: pymoo's, the population
      size; SMS-EMOA's is 1, a steady state);
    * ``algorithm``: one of :data:`ALGORITHMS`, or ``"auto"``: ``"nsga2"`` for two
      objectives or more, ``"de"`` for one;
    * ``seed``: the random seed; the same seed gives the same run.

    Args:
        problem: The problem.
        run: The run's options (None: the defaults).
        **run_options: Fields of ``run`` to set or replace, by name.
        checkpoint: A file for the state after each generation, or None. It
            must not exist yet unless ``resume`` (an earlier run's file is
            never replaced).
        resume: Continue from ``checkpoint`` if it exists (it must be of this
            problem, seed, population and evaluations).
        client: A Dask ``distributed.Client`` to evaluate each generation on, or None.
        progress: Called as ``progress(evaluations_done, evaluations)`` after each generation.
        max_designs: The design limit (None: ``UPSPU_MAX_DESIGNS`` or 10,000;
            see :mod:`upspu_pin.batch.budget`).

    Raises:
        MissingDependencyError: pymoo is not installed.
        UnknownNameError: An unknown ``algorithm``.
        ParameterError: Bad ``evaluations``, ``population``, ``offspring`` or
            ``seed``, an algorithm for another number of objectives, or
            ``resume`` without ``checkpoint``, a checkpoint that exists without
            ``resume``, or a checkpoint of another run.
        SizeLimitError: More designs than the limit.
        ModelFileError: The checkpoint cannot be read, is not one, is damaged,
            or does not replay.
    """
    options = run_options_of(run, run_options)
    evaluations, population, offspring = options.evaluations, options.population, options.offspring
    seed, algorithm = options.seed, options.algorithm
    if resume and checkpoint is None:
        raise ParameterError("resume", resume, "a checkpoint file to resume from")
    name = check_options(problem, evaluations=evaluations, population=population, offspring=offspring,
                         seed=seed, algorithm=algorithm, max_designs=max_designs)
    reserve = polish_budget(evaluations, population=population, objectives=len(problem.objectives))
    key = _fingerprint(problem, seed, population, evaluations, offspring, name, "bound repair", reserve)
    path = Path(checkpoint) if checkpoint is not None else None
    if path is not None and not resume and os.path.lexists(path):
        raise ParameterError("checkpoint", str(path), "a file that does not exist yet, or resume=True to "
                             "continue the run it holds (an earlier run's checkpoint is never replaced)")
    stored = read_checkpoint(path, problem, key=key, evaluations=evaluations) \
        if resume and path is not None and os.path.lexists(path) else []
    solver, PymooProblem = _pymoo(name, population, offspring)
    from upspu_pin.design.pymoo_problem import ReplayMismatchError

    solver.setup(PymooProblem(problem), termination=("n_evals", evaluations - reserve), seed=seed)
    adapter = solver.problem
    adapter.client = client
    adapter.replay = stored
    archive: list[DesignEvaluation] = []
    asked: list[np.ndarray] = []
    history: list[dict[str, object]] = []
    while solver.has_next():
        pop = solver.ask()
        pop = pop[: max(evaluations - reserve - len(archive), 0)]  # never more than ``evaluations``
        replaying = adapter.replayed < len(stored)
        adapter.asked, adapter.evaluated = adapter.asked[:0], []  # pymoo may skip evaluated designs
        try:
            solver.evaluator.eval(adapter, pop)
        except ReplayMismatchError as exc:
            raise ModelFileError(str(path), f"the checkpoint does not replay: design {exc.index} differs "
                                 "from the one asked for again (another pymoo version, or an edited "
                                 "file?); start a new run in another place") from None
        solver.tell(infills=pop)
        archive.extend(adapter.evaluated)
        asked.extend(adapter.asked)
        history.append(_summary(problem, archive))
        if path is not None and not (replaying and adapter.replayed < len(stored)):
            write_checkpoint(path, key=key, asked=asked, archive=archive)
        if progress is not None:
            progress(len(archive), evaluations)
    if adapter.replayed < len(stored):
        raise ModelFileError(str(path), f"the checkpoint holds {len(stored)} evaluations, more than the "
                             f"run replayed ({adapter.replayed})")
    if reserve:  # a pure function of the search's archive: the same after a resume
        archive = [*archive, *polish_front(problem, archive, evaluations=reserve, client=client)]
        history.append(_summary(problem, archive))
        if progress is not None:
            progress(len(archive), evaluations)
    return _result(problem, archive, history, seed, name)


def run_options_of(run: RunOptions | None, options: dict[str, Any]) -> RunOptions:
    """``run`` (default: the defaults) with ``options`` replaced.

    Raises:
        UnknownNameError: An option is not a field of :class:`RunOptions`.
        ParameterError: ``run`` is not a :class:`RunOptions`.
    """
    if run is not None and not isinstance(run, RunOptions):
        raise ParameterError("run", run, "a upspu_pin.design.RunOptions or None")
    names = tuple(f.name for f in dataclasses.fields(RunOptions))
    for name in options:
        if name not in names:
            raise UnknownNameError("optimize option", name, names)
    return dataclasses.replace(run if run is not None else RunOptions(), **options)


def check_options(problem: DesignProblem, *, evaluations: object, population: object, offspring: object,
                  seed: object, algorithm: object, max_designs: int | None = None) -> str:
    """Check :func:`optimize`'s options before any work; return the algorithm's name.

    Raises:
        ParameterError: A bad count or seed, or an algorithm for another number of objectives.
        UnknownNameError: An unknown algorithm.
        SizeLimitError: ``evaluations``, ``population`` or ``offspring`` over the design limit.
    """
    for name, value, least in (("evaluations", evaluations, 1), ("population", population, 2),
                               ("seed", seed, 0)):
        if not (isinstance(value, int) and not isinstance(value, bool) and value >= least):
            raise ParameterError(name, value, f"an integer >= {least}")
    if offspring is not None and not (isinstance(offspring, int) and not isinstance(offspring, bool)
                                      and offspring >= 1):
        raise ParameterError("offspring", offspring, "an integer >= 1, or None")
    poses = max(len(w) for w in problem.workspaces.values())
    for what, count in (("evaluations", evaluations), ("population", population), ("offspring", offspring)):
        if isinstance(count, int):
            try:
                check_designs(count, poses=count * poses, max_designs=max_designs)
            except ParameterError as exc:
                exc.add_note(f"{what} = {count:,}")
                raise
    return check_algorithm(algorithm, len(problem.objectives))


def check_algorithm(algorithm: object, objectives: int) -> str:
    """The algorithm's name (``"auto"`` resolved) for a problem with ``objectives`` objectives.

    Raises:
        UnknownNameError: Not one of :data:`ALGORITHMS` or ``"auto"``.
        ParameterError: An algorithm for another number of objectives.
    """
    if algorithm == "auto":
        return "nsga2" if objectives > 1 else "de"
    if not isinstance(algorithm, str) or algorithm not in ALGORITHMS:
        raise UnknownNameError("algorithm", str(algorithm), ("auto", *ALGORITHMS))
    kind = ALGORITHMS[algorithm][0]
    if (kind == "single" and objectives > 1) or (kind == "multi" and objectives == 1):
        fits = "nsga2, smsemoa" if objectives > 1 else "de, ga, nsga2"
        plural = "s" if objectives > 1 else ""
        raise ParameterError("algorithm", algorithm,
                             f"an algorithm for {objectives} objective{plural} ({fits})")
    return algorithm


def checkpoint_limit(evaluations: int) -> int:
    """The largest checkpoint of a run of ``evaluations`` designs read [bytes]."""
    return (1 << 20) + 16384 * evaluations


def write_checkpoint(path: Path, *, key: str, asked: list[np.ndarray],
                     archive: list[DesignEvaluation]) -> None:
    """Write a checkpoint (see the module) atomically.

    Args:
        path: The file.
        key: The run's fingerprint.
        asked: The designs pymoo asked for, in evaluation order (search values).
        archive: Their evaluations.

    Raises:
        OutputError: It cannot be written.
    """
    body = json.dumps({
        "key": key,
        "asked": [[float(v) for v in row] for row in asked],
        "objectives": [[float(v) for v in e.objectives] for e in archive],
        "constraints": [[float(v) for v in e.constraints] for e in archive],
        "errors": [e.error for e in archive],
    }, separators=(",", ":")).encode("utf-8")
    head = json.dumps({"format": CHECKPOINT_FORMAT, "sha256": hashlib.sha256(body).hexdigest()})
    atomic_write_bytes(path, head.encode("ascii") + b"\n" + body)


def read_checkpoint(path: str | os.PathLike[str], problem: DesignProblem, *, key: str,
                    evaluations: int) -> list[tuple[np.ndarray, DesignEvaluation]]:
    """The designs and evaluations a checkpoint of this run holds (see the module).

    Args:
        path: The checkpoint.
        problem: The run's problem.
        key: The run's fingerprint.
        evaluations: The run's evaluations (bounds the file's size and content).

    Raises:
        ModelFileError: Not a regular file, too large, not a checkpoint (a
            pickle of an older version is refused unread), damaged (its
            checksum does not match), or a field of the wrong type or shape.
        ParameterError: A checkpoint of another run.
    """
    shown = os.fspath(path)
    data = read_regular_file(path, limit=checkpoint_limit(evaluations), what="a design checkpoint")
    line, _, body = data.partition(b"\n")

    def bad(reason: str) -> ModelFileError:
        return ModelFileError(shown, f"not a usable upspu-pin design checkpoint: {reason}")

    try:
        head = json.loads(line.decode("ascii"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise bad("its first line is not the JSON header of one (a checkpoint.pkl of an older version is "
                  "a pickle, which upspu-pin never reads: it could run code)") from None
    if not isinstance(head, dict) or head.get("format") != CHECKPOINT_FORMAT or set(head) != {"format",
                                                                                          "sha256"}:
        raise bad(f"its header is not {{\"format\": \"{CHECKPOINT_FORMAT}\", \"sha256\": ...}}")
    if hashlib.sha256(body).hexdigest() != head["sha256"]:
        raise bad("it is damaged (the SHA-256 of its content does not match its header)")
    try:
        state = json.loads(body.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        raise bad(f"its content is not JSON ({exc})") from None
    if not isinstance(state, dict) or set(state) != set(_FIELDS):
        raise bad(f"its content is not an object with the fields {', '.join(_FIELDS)}")
    if state["key"] != key:
        raise ParameterError("checkpoint", shown, "a checkpoint of this problem, seed, population "
                             "and evaluations (it is of another run)")
    errors = state["errors"]
    if not (isinstance(errors, list) and len(errors) <= evaluations
            and all(isinstance(e, str) for e in errors)):
        raise bad(f"errors is not a list of at most {evaluations} strings")
    count = len(errors)
    asked = _rows(state["asked"], count, len(problem.parameters), finite=True, bad=bad, name="asked")
    objectives = _rows(state["objectives"], count, len(problem.objectives), finite=False, bad=bad,
                       name="objectives")
    constraints = _rows(state["constraints"], count, len(problem.constraints), finite=False, bad=bad,
                        name="constraints")
    out = []
    for row, obj, con, error in zip(asked, objectives, constraints, errors):
        if error and not (np.isnan(obj).all() and np.isnan(con).all()):
            raise bad("a failed design has figures (a failed design's figures are NaN)")
        x = problem.canonical(row)
        out.append((row, evaluation_of(problem, x, obj, con, error=error)))
    return out


def _rows(value: object, count: int, width: int, *, finite: bool, bad: Callable[[str], ModelFileError],
          name: str) -> list[np.ndarray]:
    """``value`` as ``count`` rows of ``width`` floats (JSON numbers), or a clear error."""
    shape = f"{name} is not {count} rows of {width} {'finite ' if finite else ''}numbers"
    if not (isinstance(value, list) and len(value) == count):
        raise bad(shape)
    out = []
    for row in value:
        if not (isinstance(row, list) and len(row) == width
                and all(isinstance(v, float) and (math.isfinite(v) or not finite) for v in row)):
            raise bad(shape)
        out.append(np.array(row, dtype=float))
    return out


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
            seed: int, algorithm: str) -> OptimizationResult:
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
        objective_names=tuple(o.name for o in problem.objectives), algorithm=algorithm,
    )
