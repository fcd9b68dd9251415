r"""A local polish of the optimiser's front: designs on the bounds, at the ends and in the gaps.

An evolutionary search samples the interior of the search box: its operators
(pymoo's SBX and polynomial mutation) never put a parameter exactly on a
bound, and its front thins out where the front is long. A front that lies
along a bound (for example the smallest base radius ``rb``, the usual trade-off
of compliance against installation radius) is then found a little inside the
box, and its ends and gaps are sampled unevenly (issue 23: up to 1.06 % off a
brute-force grid's front at 1000 evaluations, ten seeds). Two measures fix it:

* the search snaps a parameter within :data:`SNAP` of its range to the bound
  (:class:`~upspu_pin.design.pymoo_repair.BoundRepair`, a pymoo repair), so that
  the population can live on a bound;
* after the search, :func:`polish_front` spends the last :func:`polish_budget`
  evaluations on the front, in rounds of :data:`BATCH` designs:

  1. **bounds**: each front design with a continuous parameter within
     :data:`REACH` of its range of a bound, with that parameter on the bound;
  2. **ends**: around the best design of each objective, a step of
     :data:`STEPS` (fractions of each continuous parameter's range) up and down
     each parameter, clipped to the box, the first step size not yet tried there;
  3. **gaps**: the midpoints (in parameter space) of the pairs of front
     neighbours farthest apart in objective space, each objective divided by
     its range over the front: consecutive designs for two objectives, each
     design and its nearest neighbour for more.

The polish reads only the evaluated designs, in evaluation order, and draws no
random number: it is a pure function of the search's archive, so that a run
resumed from a checkpoint polishes the same front into the same bits. A
candidate already evaluated is not evaluated again. Categorical parameters
are not moved (gaps between designs of different choices are left).
Measured in ``tests/test_design_front_accuracy.py``.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np

from upspu_pin.design.evaluate import DesignEvaluation, evaluate_designs
from upspu_pin.design.problem import DesignProblem

#: The search's snap distance to a bound, as a fraction of the parameter's range.
SNAP = 1e-3
#: The polish's reach to a bound, as a fraction of the parameter's range.
REACH = 0.05
#: Step sizes around the front's ends, as fractions of the parameter's range.
STEPS = (0.02, 0.01, 0.005, 0.0025)
#: Designs evaluated per polish round.
BATCH = 8
#: The share of the evaluations kept for the polish.
SHARE = 0.2
#: Generations of the population the search keeps at least (else no polish).
MIN_GENERATIONS = 10


def polish_budget(evaluations: int, *, population: int, objectives: int) -> int:
    """The evaluations kept for :func:`polish_front` out of ``evaluations``.

    :data:`SHARE` of them for a problem with two objectives or more, when the
    search still gets :data:`MIN_GENERATIONS` generations of ``population``
    designs; else 0 (a single objective, or a budget too small to share).
    """
    reserve = int(evaluations * SHARE)
    if objectives < 2 or evaluations - reserve < MIN_GENERATIONS * population:
        return 0
    return reserve


def front_indices(archive: Sequence[DesignEvaluation]) -> np.ndarray:
    """Indices into ``archive`` of its feasible non-dominated designs (minimisation form ``F``)."""
    return _front_of(archive, [e.feasible for e in archive])


def _front_of(archive: Sequence[DesignEvaluation], flags: Sequence[bool]) -> np.ndarray:
    """:func:`front_indices` with each design's feasibility known (``flags``)."""
    from upspu_pin.design.optimize import pareto_front

    feasible = np.flatnonzero(flags)
    if not len(feasible):
        return feasible
    F = np.array([archive[int(i)].F for i in feasible])
    out: np.ndarray = feasible[pareto_front(F)]
    return out


def polish_front(
    problem: DesignProblem,
    archive: Sequence[DesignEvaluation],
    *,
    evaluations: int,
    client: Any = None,
) -> list[DesignEvaluation]:
    """Evaluate up to ``evaluations`` designs around the front of ``archive`` (see the module).

    Args:
        problem: The problem.
        archive: Every design evaluated so far, in evaluation order (not changed).
        evaluations: The most designs to evaluate.
        client: A Dask client to evaluate on, or None (see
            :func:`~upspu_pin.design.evaluate.evaluate_designs`).

    Returns:
        The new evaluations, in evaluation order.
    """
    everything = list(archive)
    flags = [e.feasible for e in everything]  # kept beside it, each design's computed once
    seen = {e.x.tobytes() for e in everything}
    continuous = np.array([not p.categorical for p in problem.parameters])
    lower, upper = problem.lower, problem.upper
    while len(everything) - len(archive) < evaluations:
        front = _front_of(everything, flags)
        if not len(front):
            break
        X = np.array([everything[i].x for i in front])
        F = np.array([everything[i].F for i in front])
        room = min(BATCH, evaluations - (len(everything) - len(archive)))
        batch: list[np.ndarray] = []
        # The candidates in order, made only until the batch is full: the ends' moves, then
        # each gap's midpoint, snapped to the bounds within reach, and as it is.
        for x in itertools.chain(_around_ends(X, F, lower, upper, continuous, seen),
                                 _gap_candidates(X, F, lower, upper, continuous)):
            if len(batch) >= room:
                break
            x = problem.canonical(x)
            key = x.tobytes()
            if key not in seen:
                seen.add(key)
                batch.append(x)
        if not batch:
            break
        new = evaluate_designs(problem, np.array(batch), client=client)
        everything.extend(new)
        flags.extend(e.feasible for e in new)
    return everything[len(archive):]


def _gap_candidates(X: np.ndarray, F: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                    continuous: np.ndarray) -> Iterator[np.ndarray]:
    """Each gap's midpoint (widest gap first), snapped to the bounds within reach, then as it is."""
    for x in _in_gaps(X, F, continuous):
        yield _on_bounds(x, lower, upper, continuous)
        yield x


def _on_bounds(x: np.ndarray, lower: np.ndarray, upper: np.ndarray, continuous: np.ndarray) -> np.ndarray:
    """``x`` with each continuous parameter within :data:`REACH` of its range of a bound on it."""
    reach = REACH * (upper - lower)
    to_lower = (x - lower <= reach) & (x - lower <= upper - x) & continuous
    to_upper = (upper - x <= reach) & ~to_lower & continuous
    out: np.ndarray = np.where(to_lower, lower, np.where(to_upper, upper, x))
    return out


def _around_ends(X: np.ndarray, F: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                 continuous: np.ndarray, seen: set[bytes]) -> list[np.ndarray]:
    span = upper - lower
    out = []
    for j in range(F.shape[1]):
        x = X[int(np.argmin(F[:, j]))]
        for step in STEPS:
            moves = []
            for i in np.flatnonzero(continuous):
                for sign in (-1.0, 1.0):
                    y = x.copy()
                    y[i] = min(max(x[i] + sign * step * span[i], lower[i]), upper[i])
                    moves.append(y)
            fresh = [y for y in moves if y.tobytes() not in seen]
            if fresh:
                out.extend(fresh)
                break
    return out


def _in_gaps(X: np.ndarray, F: np.ndarray, continuous: np.ndarray) -> Iterator[np.ndarray]:
    if len(X) < 2:
        return
    scale = F.max(axis=0) - F.min(axis=0)
    Fn = F / np.where(scale > 0, scale, 1.0)
    if F.shape[1] == 2:
        order = np.argsort(F[:, 0], kind="stable")
        pairs = np.stack([order[:-1], order[1:]], axis=1)
    else:
        d = np.sqrt(((Fn[:, None, :] - Fn[None, :, :]) ** 2).sum(axis=2))
        np.fill_diagonal(d, np.inf)
        pairs = np.stack([np.arange(len(X)), np.argmin(d, axis=1)], axis=1)
    gaps = np.sqrt(((Fn[pairs[:, 0]] - Fn[pairs[:, 1]]) ** 2).sum(axis=1))
    for k in np.argsort(-gaps, kind="stable"):
        a, b = X[pairs[k, 0]], X[pairs[k, 1]]
        if (a[~continuous] == b[~continuous]).all():
            yield np.where(continuous, 0.5 * (a + b), a)
