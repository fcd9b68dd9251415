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
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from upspu_pin.batch import SweepRequest, SweepResult, sweep
from upspu_pin.batch.attached import sweep_attached
from upspu_pin.batch.geometry import Attachments
from upspu_pin.description.robot import Robot
from upspu_pin.design.builder import design_attachments, design_robot
from upspu_pin.design.clearance import clearance_of, platform_poses, radii, radius_of, socket_centres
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
    _check_figures(problem)
    return _evaluated(problem, x, lambda: _Figures.of(problem, x))


def _check_figures(problem: DesignProblem) -> None:
    for o in problem.objectives:
        if o.name not in _OBJECTIVE_FIGURES:
            raise UnknownNameError("objective", str(o.name), tuple(_OBJECTIVE_FIGURES))
    for con in problem.constraints:
        if con.name not in _CONSTRAINT_FIGURES:
            raise UnknownNameError("constraint", str(con.name), tuple(_CONSTRAINT_FIGURES))


def _evaluated(problem: DesignProblem, x: np.ndarray, figures: Callable[[], _Figures]) -> DesignEvaluation:
    """The evaluation of design ``x`` from what ``figures`` builds; failed if an UpspuError stops it."""
    try:
        values, limits = _figures(problem, figures())
    except UpspuError as exc:
        return _failed(problem, x, exc)
    return evaluation_of(problem, x, np.array(values), np.array(limits))


def _failed(problem: DesignProblem, x: np.ndarray, exc: UpspuError) -> DesignEvaluation:
    k, c = len(problem.objectives), len(problem.constraints)
    return evaluation_of(problem, x, np.full(k, np.nan), np.full(c, np.nan), error=str(exc))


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

    In-process, the designs of a fast-route problem
    (:attr:`~upspu_pin.design.problem.DesignProblem.fast_build`) are swept
    together, a few kernel calls for the lot
    (:func:`upspu_pin.batch.attached.sweep_attached`): each evaluation is
    :func:`evaluate_design`'s, bit for bit, error text included, in some
    tenth of the time (``tests/test_design_batch.py``, ``benchmarks/bench_design.py``).

    Args:
        problem: The problem.
        X: (P, d) designs.
        client: A Dask client, or None to evaluate here. On a client a fast-route
            problem's designs go in chunks (:data:`TASKS_PER_WORKER` a worker), each
            swept together; other designs one a task.

    Raises:
        UnknownNameError: As :func:`evaluate_design`.
    """
    rows = [np.array(row, dtype=float) for row in np.asarray(X, dtype=float)]
    if client is None:
        return _evaluate_here(problem, rows)
    scattered = client.scatter(problem, broadcast=True, hash=False)  # a fresh key per batch
    if not problem.fast_build:  # a design at a time: seconds each, spread over the workers
        futures = client.map(evaluate_design, [scattered] * len(rows), rows, pure=False)
        return list(client.gather(futures))
    # Fast-route designs (about 0.3 ms each) go in chunks, swept together on the workers: a
    # few tasks a worker, each design's evaluation the same bits as here.
    step = max(1, math.ceil(len(rows) / (TASKS_PER_WORKER * _workers(client))))
    chunks = [rows[i:i + step] for i in range(0, len(rows), step)]
    futures = client.map(_evaluate_here, [scattered] * len(chunks), chunks, pure=False)
    return [e for part in client.gather(futures) for e in part]


#: Tasks per worker of a Dask client when fast-route designs go in chunks.
TASKS_PER_WORKER = 4


def _workers(client: Any) -> int:
    """The client's workers (``Client.scheduler_info``), at least 1."""
    return max(1, len(client.scheduler_info().get("workers", {})))


def _evaluate_here(problem: DesignProblem, rows: list[np.ndarray]) -> list[DesignEvaluation]:
    """:func:`evaluate_designs` in this process."""
    if not rows or not problem.fast_build:
        return [evaluate_design(problem, row) for row in rows]
    problem.canonical(rows[0])  # what evaluate_design raises first, in its order
    _check_figures(problem)
    return _evaluate_together(problem, rows)


def _evaluate_together(problem: DesignProblem, rows: list[np.ndarray]) -> list[DesignEvaluation]:
    """:func:`evaluate_design` of each fast-route design, the designs of a template swept at once."""
    xs = [problem.canonical(row) for row in rows]
    done: dict[int, DesignEvaluation] = {}
    # Per template and workspace: the template, the poses, and its designs (index, attachments,
    # leg radius, generator parameters).
    groups: dict[tuple[int, int], tuple[Robot, np.ndarray, list[tuple[int, Attachments, float,
                                                                     dict[str, object]]]]] = {}
    for i, x in enumerate(xs):
        try:  # what _Figures.of does before its sweep, in its order
            design = problem.design(x)
            template, attachments = design_attachments(problem.variant, design)
            leg_radius = _leg_radius(problem, design)
        except UpspuError as exc:
            done[i] = _failed(problem, x, exc)
            continue
        q = problem.workspace_of(design)  # the problem's own array, one per passive code
        members = groups.setdefault((id(template), id(q)), (template, q, []))[2]
        members.append((i, attachments, leg_radius, design))
    for template, q, members in groups.values():
        try:
            results = sweep_attached(template, q, [m[1] for m in members], _design_request(problem))
        except UpspuError as exc:  # what each design's own sweep would raise
            done.update((i, _failed(problem, xs[i], exc)) for i, *_ in members)
            continue
        platform = _Platform(template, q)
        for (i, attachments, leg_radius, design), result in zip(members, results):
            if result is None:  # this route could differ from the design's own sweep: take that
                done[i] = evaluate_design(problem, rows[i])
                continue
            robot = functools.partial(design_robot, problem.variant, design, fast=True)  # if a figure asks
            done[i] = _evaluated(problem, xs[i], functools.partial(
                _Figures, problem, result, robot=robot, leg_radius=leg_radius, default_radius=None,
                attachments=attachments, platform=platform.at))
    return [done[i] for i in range(len(xs))]


class _Platform:
    """The platform poses at a group's task poses, computed once when first asked for.

    A fast-route design's platform pose is its template's: it depends on the
    passive chain only (:func:`~upspu_pin.design.clearance.platform_poses`).
    """

    def __init__(self, template: Robot, q: np.ndarray) -> None:
        self._template, self._q = template, q
        self._poses: tuple[np.ndarray, np.ndarray] | None = None

    def at(self, valid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(P, Q)`` at the poses ``valid`` (a mask or indices) of the group's task poses."""
        if self._poses is None:
            self._poses = platform_poses(self._template, np.asarray(self._q, dtype=float))
        P, Q = self._poses
        return P[valid], Q[valid]


class _Figures:
    """What one design's figures are computed from, each computed once when first asked for.

    Args:
        problem: The problem.
        result: The design's sweep over its task workspace.
        robot: Builds the design's robot, when a figure first asks for it
            (:attr:`robot`; designs swept together are not built otherwise).
        leg_radius: The legs' radius the problem gives the design [m].
        default_radius: The design robot's own leg radius, the default of
            :func:`~upspu_pin.design.clearance.radii` (None: it has none).
        attachments: The design's legs' base and socket points.
        platform: ``(P, Q)`` at the given valid poses of ``result``.
    """

    def __init__(self, problem: DesignProblem, result: SweepResult, *, robot: Callable[[], Robot],
                 leg_radius: float, default_radius: float | None, attachments: Attachments,
                 platform: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]) -> None:
        self.problem = problem
        self.result = result
        self._build = robot
        self._robot: Robot | None = None
        self.leg_radius = leg_radius
        self._default_radius = default_radius
        self._attachments = attachments
        self._platform = platform
        self._mask: np.ndarray | None = None
        self._clearance: Any = None
        self._radius: float | None = None

    @property
    def robot(self) -> Robot:
        """The design's robot (built on first use)."""
        if self._robot is None:
            self._robot = self._build()
        return self._robot

    @classmethod
    def of(cls, problem: DesignProblem, x: np.ndarray) -> _Figures:
        """Build design ``x``'s robot and sweep it (raises what makes the design fail)."""
        design = problem.design(x)
        robot = design_robot(problem.variant, design, fast=problem.fast_build)
        leg_radius = _leg_radius(problem, design)
        result = sweep(robot, problem.workspace_of(design), _design_request(problem))
        geometry = robot.geometry
        return cls(problem, result, robot=lambda: robot, leg_radius=leg_radius,
                   default_radius=robot.params.leg_radius if robot.params else None,
                   attachments=Attachments(geometry.base_points, geometry.socket_points, geometry.u_frames),
                   platform=lambda valid: platform_poses(robot, np.asarray(result.q)[valid]))

    def valid_mask(self) -> np.ndarray:
        """Which poses are valid (an error if none is)."""
        if self._mask is None:
            self._mask = require_valid_poses(self.result)  # or raises
        return self._mask

    def valid_poses(self) -> np.ndarray:
        """The valid poses (an error if there is none)."""
        poses: np.ndarray = np.asarray(self.result.q)[self.valid_mask()]
        return poses

    def _segments(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float]:
        """The valid poses, the legs' S centres and the platform centres there, and the radii [m]."""
        valid = self.valid_mask()
        r_leg, r_col = radii(self.leg_radius, None, default=self._default_radius)
        P, Q = self._platform(valid)
        return np.asarray(self.result.q)[valid], socket_centres(self._attachments.socket_points, P, Q), P, \
            r_leg, r_col

    def geometry(self) -> Any:
        """The clearances at the valid poses."""
        if self._clearance is None:
            q, S, P, r_leg, r_col = self._segments()
            self._clearance = clearance_of(q, self._attachments.base_points, S, P, leg_radius=r_leg,
                                           column_radius=r_col)
        return self._clearance

    def radius(self) -> float:
        """The installation-space radius over the valid poses [m] (without the clearances, unless known)."""
        if self._clearance is not None:
            return float(self._clearance.max_installation_radius)
        if self._radius is None:
            _, S, P, r_leg, r_col = self._segments()
            self._radius = float(radius_of(self._attachments.base_points, S, P, leg_radius=r_leg,
                                           column_radius=r_col).max())
        return self._radius


def _leg_radius(problem: DesignProblem, design: dict[str, object]) -> float:
    """The legs' radius of a design [m]: parsed again only when the design varies it."""
    radius = problem.base.replace(**design).leg_radius if "leg_radius" in design else problem.base.leg_radius
    return float(radius)


def _design_request(problem: DesignProblem) -> SweepRequest:
    models = tuple(o.model for o in problem.objectives if o.name in COMPLIANCE_OBJECTIVES)
    return _request(float(problem.k), float(problem.c), models)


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


def _figures(problem: DesignProblem, figures: _Figures) -> tuple[list[float], list[float]]:
    values = [_OBJECTIVE_FIGURES[o.name](figures, o) for o in problem.objectives]
    limits = [_CONSTRAINT_FIGURES[c.name](figures) for c in problem.constraints]
    return values, limits
