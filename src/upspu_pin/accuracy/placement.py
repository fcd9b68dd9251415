r"""Where to put the work: the shift of a path that deflects least under its load.

:func:`place_path` moves a whole path by one constant offset :math:`s` of the
machine's coordinates, :math:`x_i + s` (a rigid translation along a
prismatic coordinate; a turn about a revolute joint's axis), within bounds,
and picks the offset that minimises the worst (``"max"``) or the RMS
(``"rms"``) uncompensated position deflection :math:`\lVert T_i - T_{t,i}\rVert`
[m] along it, by the package's nonlinear statics (the same solve as
``uncompensated`` in :func:`~upspu_pin.accuracy.compensation.compensate`).
Every point of a candidate placement must stay valid and carry its load; a
placement where one does not scores :data:`PENALTY` plus the share of the
path from its first such point on, so it is never chosen over a valid one.

**The optimiser.** The design optimiser of this package
(:func:`upspu_pin.optimize`, NSGA-II over a :class:`~upspu_pin.DesignProblem`)
searches robot *designs*: its variables are generator parameters, each
candidate is a new robot, its objectives are indices over a task workspace.
A path's offset is none of these: it is a few bounded real variables of one
robot with one objective that is not smooth (a maximum over the points) and
not defined everywhere (invalid placements). That is what
``scipy.optimize.differential_evolution`` is for: bounded, derivative-free,
seeded (so the answer is reproducible), with the unshifted path in its first
population (so the answer is never worse than the path as given, when that
is valid).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from upspu_pin.accuracy.compensation import Progress, path_targets, path_wrenches, uncompensated_error
from upspu_pin.accuracy.paths import coordinate_names, resolve_name
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UpspuError
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg

#: The score of a placement in which a point is invalid or cannot carry its load [m].
PENALTY = 1e3
OBJECTIVES = ("max", "rms")


@dataclass(frozen=True)
class PlacementSearch:
    """How :func:`place_path` searches.

    Attributes:
        seed: Seed of the optimiser (the same seed gives the same answer).
        max_evaluations: About how many placements to evaluate, in [10, 1000000]
            (each solves the statics at every point).
        popsize: Population per free coordinate of the differential evolution.
    """

    seed: int = 0
    max_evaluations: int = 300
    popsize: int = 8

    def __post_init__(self) -> None:
        for name, low in (("seed", 0), ("max_evaluations", 10), ("popsize", 4)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= 1_000_000:
                raise ParameterError(name, value, f"a whole number in [{low}, 1000000]")


@dataclass(frozen=True)
class Placement:
    """The best placement of a path.

    Attributes:
        coordinates: The coordinates' names.
        offset: (n,) the shift added to every target [m, rad] (0 for unshifted coordinates).
        shifted: The names of the coordinates that were free to move.
        bounds: (len(shifted), 2) their bounds [m, rad].
        path: (N, n) the placed path [m, rad].
        deflection: (N,) uncompensated position deflection along the placed path [m].
        objective: ``"max"`` or ``"rms"``.
        value: The objective at the placed path [m].
        start_value: The objective at the unshifted path [m], or None when that is invalid.
        evaluations: Placements evaluated.
        method: The optimiser used.
    """

    coordinates: tuple[str, ...]
    offset: np.ndarray
    shifted: tuple[str, ...]
    bounds: np.ndarray
    path: np.ndarray
    deflection: np.ndarray
    objective: str
    value: float
    start_value: float | None
    evaluations: int
    method: str = "scipy.optimize.differential_evolution"

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data [m, rad]."""
        return {
            "coordinates": list(self.coordinates), "offset": self.offset.tolist(),
            "shifted": list(self.shifted), "bounds": self.bounds.tolist(), "path": self.path.tolist(),
            "deflection": self.deflection.tolist(), "objective": self.objective, "value": self.value,
            "start_value": self.start_value, "evaluations": self.evaluations, "method": self.method,
        }


def place_path(
    robot: Robot | HybridRobot,
    path: Sequence[Sequence[float]] | np.ndarray,
    *,
    wrench: Sequence[float] | np.ndarray,
    bounds: Mapping[str, tuple[float, float]],
    k: float | Sequence[float] = DEFAULT_K,
    objective: Literal["max", "rms"] = "max",
    search: PlacementSearch | None = None,
    progress: Progress | None = None,
) -> Placement:
    """The shift of ``path`` within ``bounds`` that minimises its uncompensated deflection.

    Args:
        robot: A parallel robot or a hybrid machine (as :func:`~upspu_pin.accuracy.compensate`).
        path: (N, n) targets [m, rad], the robot's coordinate order.
        wrench: [fx, fy, fz, mx, my, mz] [N, N·m], world axes: one, or one per point.
        bounds: ``{coordinate: (low, high)}``: the offset's range [m, rad] for each
            coordinate free to move (passive joint names, their aliases, arm joints);
            the others stay. A range need not hold 0.
        k: Actuator stiffness [N/m], one value or one per leg.
        objective: ``"max"`` (worst point) or ``"rms"`` of the position deflection.
        search: The optimiser's seed and budget (None: :class:`PlacementSearch` defaults).
        progress: Called as ``progress(done, total)`` with placements evaluated.

    Raises:
        ParameterError: A bad path, wrench, bound, objective or budget; or no
            placement within the bounds keeps every point valid under its load.
        UnknownNameError: A bound names no coordinate.
    """
    hybrid = robot if isinstance(robot, HybridRobot) else None
    parallel = robot.parallel if isinstance(robot, HybridRobot) else robot
    names = coordinate_names(robot)
    targets = path_targets(names, path)
    wrenches = path_wrenches(wrench, len(targets))
    kk = per_leg("k", k, parallel.m)
    if objective not in OBJECTIVES:
        raise ParameterError("objective", objective, "one of max, rms")
    search = PlacementSearch() if search is None else search
    if not isinstance(search, PlacementSearch):
        raise ParameterError("search", search, "a PlacementSearch, or None")
    index, box = _bounds(robot, names, bounds)
    count = [0]
    total = search.max_evaluations

    def score(offset: np.ndarray) -> float:
        count[0] += 1
        shifted = targets.copy()
        shifted[:, index] += offset
        value = _objective(_deflections(parallel, hybrid, shifted, wrenches, kk), objective)
        if progress is not None:
            progress(min(count[0], total), total)
        return value

    from scipy.optimize import differential_evolution  # here: scipy.optimize costs 0.3 s at import

    zero = np.clip(np.zeros(len(index)), box[:, 0], box[:, 1])
    popsize = search.popsize
    maxiter = max(1, search.max_evaluations // (popsize * len(index)) - 1)
    found = differential_evolution(score, [tuple(b) for b in box], x0=zero, seed=search.seed, popsize=popsize,
                                   maxiter=maxiter, polish=False, tol=1e-6, updating="immediate")
    best = np.asarray(found.x, dtype=float)
    offset = np.zeros(len(names))
    offset[index] = best
    placed = targets + offset
    deflection = _deflections(parallel, hybrid, placed, wrenches, kk)
    if not np.isfinite(deflection).all():
        raise ParameterError("bounds", dict(bounds), "offsets within which every point of the path "
                             "stays valid and carries its load (none of the placements tried does)")
    start = _objective(_deflections(parallel, hybrid, targets + _full(names, index, zero),
                                    wrenches, kk), objective)
    return Placement(
        coordinates=tuple(names), offset=offset, shifted=tuple(names[i] for i in index), bounds=box,
        path=placed, deflection=deflection, objective=objective, value=_objective(deflection, objective),
        start_value=None if start >= PENALTY else start, evaluations=count[0],
    )


def _full(names: Sequence[str], index: list[int], values: np.ndarray) -> np.ndarray:
    out = np.zeros(len(names))
    out[index] = values
    return out


def _bounds(
    robot: Robot | HybridRobot, names: Sequence[str], bounds: Mapping[str, tuple[float, float]]
) -> tuple[list[int], np.ndarray]:
    expected = "{coordinate: (low, high)} with low <= high, finite [m, rad], at least one coordinate"
    if not isinstance(bounds, Mapping) or not bounds:
        raise ParameterError("bounds", bounds, expected)
    index: list[int] = []
    box = []
    for key, pair in bounds.items():
        name = resolve_name(robot, str(key))
        if names.index(name) in index:
            raise ParameterError("bounds", key, f"each coordinate once ({name} is named twice)")
        try:
            low, high = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ParameterError(f"bounds[{key!r}]", pair, "(low, high) [m, rad]") from None
        if not (np.isfinite(low) and np.isfinite(high) and low <= high):
            raise ParameterError(f"bounds[{key!r}]", pair, "(low, high), finite, low <= high [m, rad]")
        index.append(names.index(name))
        box.append((low, high))
    return index, np.array(box)


def _deflections(
    parallel: Robot, hybrid: HybridRobot | None, targets: np.ndarray, wrenches: np.ndarray, k: np.ndarray
) -> np.ndarray:
    """(N,) uncompensated position deflection [m]; inf at a point that is invalid or cannot carry its load."""
    out = np.full(len(targets), np.inf)
    for i, (target, w) in enumerate(zip(targets, wrenches)):
        try:
            out[i] = float(np.linalg.norm(uncompensated_error(parallel, hybrid, target, w, k)[:3]))
        except UpspuError:
            break  # one invalid point makes the placement invalid
    return out


def _objective(deflection: np.ndarray, objective: str) -> float:
    bad = ~np.isfinite(deflection)
    if bad.any():
        return PENALTY + float(bad.mean())
    if objective == "max":
        return float(deflection.max())
    return float(np.sqrt(np.mean(deflection**2)))
