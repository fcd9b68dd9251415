r"""Where to measure: pick n measurements (pose and load) from a candidate set, by an exchange algorithm.

Each candidate i contributes the information :math:`F_i = A_i^T A_i` of its
weighted sensitivities :math:`A_i` (one row per measured component, over its
sigma; columns per relative change of each parameter, at the start values).
A plan S has the information :math:`M = \sum_{i\in S} F_i` and the expected
covariance :math:`M^{-1}` (relative).

**Criteria.** ``"D"``: the largest :math:`\log\det M` (the smallest volume
of the confidence ellipsoid). ``"G"``: the lowest worst-case prediction
variance of the compliance over the task workspace, here the candidate set:
:math:`\max_j \mathrm{tr}(A_j M^{-1} A_j^T)`, the variance of the predicted
displacement under candidate j's load, in units of the measurement sigma.

**Algorithm.** Greedy construction (each step adds the candidate that most
improves the criterion, with a small ridge while M is singular), then
Fedorov-style exchange: a chosen candidate is swapped for another while that
improves the criterion. A candidate is used at most once.

**Against random plans.** :data:`RANDOM_PLANS` random plans of the same size
(seed 0) give the median standard errors beside the plan's own; the ratio
plan / random is below 1 when the plan is better.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from upspu_pin.accuracy.calibration import component_sigma, identifiability
from upspu_pin.accuracy.identification import ParameterSet, identification_model, predict
from upspu_pin.accuracy.measurements import Machine, Measurements, measurement_table
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness

#: The criteria of :func:`plan_measurements`.
CRITERIA = ("D", "G")
#: How many random plans the plan is compared with.
RANDOM_PLANS = 50
_MAX_PASSES = 30


@dataclass(frozen=True)
class MeasurementPlan:
    """The chosen measurements and what they are expected to give.

    Attributes:
        index: (n,) the chosen rows of the candidate table.
        table: Those rows (poses and loads; nothing measured yet).
        criterion: ``"D"`` or ``"G"``.
        parameters: The parameters to identify, as the fit has them (``names``, ``units``, ``start``).
        expected_std: (p,) the plan's expected standard errors at the start values [their units].
        random_std: (p,) the median over random plans of the same size [their units]; NaN
            when none of them identifies the parameters (``random_unidentifiable == random_plans``).
        ratio: (p,) expected_std / random_std (NaN likewise).
        random_unidentifiable: How many of the random plans could not identify the parameters.
        random_plans: How many random plans were drawn.
        log_det: log det of the plan's information (relative units).
        worst_variance: Its worst-case prediction variance over the candidates [sigma^2].
    """

    index: np.ndarray
    table: Measurements
    criterion: str
    parameters: ParameterSet
    expected_std: np.ndarray
    random_std: np.ndarray
    ratio: np.ndarray
    random_unidentifiable: int
    random_plans: int
    log_det: float
    worst_variance: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready data (the poses and loads of the plan, and the standard errors)."""
        return {
            "criterion": self.criterion,
            "rows": self.index.tolist(),
            "coordinates": list(self.table.coordinates),
            "pose": self.table.pose.tolist(),
            "wrench": self.table.wrench.tolist(),
            "wrench_axes": ["fx", "fy", "fz", "mx", "my", "mz"],
            "parameters": list(self.parameters.names),
            "units": list(self.parameters.units),
            "expected_std": self.expected_std.tolist(),
            "random_median_std": _finite(self.random_std),
            "ratio_to_random": _finite(self.ratio),
            "random_plans": self.random_plans,
            "random_unidentifiable": self.random_unidentifiable,
            "log_det": self.log_det,
            "worst_prediction_variance": self.worst_variance,
        }


def _finite(values: np.ndarray) -> list[float | None]:
    """JSON: None for a value that is not finite (no random plan identified)."""
    return [float(v) if np.isfinite(v) else None for v in values]


def candidate_table(
    machine: Machine,
    poses: Sequence[Sequence[float]] | np.ndarray,
    loads: Sequence[Sequence[float]] | np.ndarray,
    *,
    sigma: tuple[float, float] | None = None,
) -> Measurements:
    """Every pose under every load: a candidate set for :func:`plan_measurements`.

    Args:
        machine: The robot or hybrid machine.
        poses: (P, n) unloaded poses [m, rad].
        loads: (L, 6) wrenches [F; M] [N, N·m], world axes.
        sigma: (sigma_m, sigma_rad) of the measurements to come [m, rad].
    """
    q = np.asarray(poses, dtype=float)
    w = np.asarray(loads, dtype=float)
    if q.ndim != 2 or w.ndim != 2:
        raise ParameterError("poses, loads", (q.shape, w.shape), "(P, n) poses and (L, 6) loads")
    pose = np.repeat(q, w.shape[0], axis=0)
    wrench = np.tile(w, (q.shape[0], 1))
    s = None if sigma is None else np.tile(np.asarray(sigma, dtype=float), (pose.shape[0], 1))
    return measurement_table(machine, pose=pose, wrench=wrench, sigma=s, source="candidates")


def plan_measurements(
    robot: Machine,
    candidates: Measurements,
    n: int,
    *,
    fit: Sequence[str] = ("k",),
    k: float | Sequence[float] = DEFAULT_K,
    passive: PassiveLegStiffness | None = None,
    criterion: str = "D",
    sigma: tuple[float | None, float | None] | None = None,
) -> MeasurementPlan:
    """Choose ``n`` measurements from ``candidates`` that identify the parameters best.

    Args:
        robot: The robot or hybrid machine.
        candidates: The candidate set (:func:`candidate_table`): poses, loads, and which
            components will be measured.
        n: How many measurements to choose (at most the number of candidates).
        fit: The parameters to identify.
        k: Actuator stiffness [N/m]: the best guess of a fitted ``k``, else its value.
        passive: The passive leg's springs (None: rigid).
        criterion: ``"D"`` (D-optimal) or ``"G"`` (lowest worst-case prediction variance).
        sigma: (sigma_m, sigma_rad) [m, rad] for candidates without their own.

    Raises:
        UnknownNameError: An unknown criterion.
        ParameterError: ``n`` not a whole number in [1, number of candidates].
        UnidentifiableError: Even the best plan cannot identify the parameters.
        MeasurementError: A candidate the statics cannot hold.
    """
    if criterion not in CRITERIA:
        raise UnknownNameError("plan criterion", str(criterion), CRITERIA)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or not 1 <= n <= candidates.size:
        raise ParameterError("n", n, f"a whole number from 1 to {candidates.size} (the number of candidates)")
    model = identification_model(robot, fit=fit, k=k, passive=passive)
    sd = component_sigma(candidates, sigma)
    weights = np.where(candidates.measured, 1 / np.where(candidates.measured, sd, 1.0), 0.0)
    pred = predict(model, candidates, model.parameters.start)
    assert pred is not None
    A = pred.sensitivity * (weights[..., None] * model.parameters.start)  # (N, 6, p)
    F = np.einsum("nci,ncj->nij", A, A)
    chosen = _exchange(F, int(n), criterion)
    info = F[chosen].sum(axis=0)
    rows = A[chosen].reshape(-1, A.shape[2])
    report = identifiability(rows, model.parameters.names)
    if not report.identifiable:
        raise report.error()
    start = model.parameters.start
    std = np.sqrt(np.diag(np.linalg.inv(info))) * start
    random_std, bad = _random_plans(A, F, int(n), model.parameters.names, start)
    return MeasurementPlan(
        index=np.array(chosen),
        table=candidates.rows(chosen),
        criterion=criterion,
        parameters=model.parameters,
        expected_std=std,
        random_std=random_std,
        ratio=std / random_std,
        random_unidentifiable=bad,
        random_plans=RANDOM_PLANS,
        log_det=float(np.linalg.slogdet(info)[1]),
        worst_variance=_worst(info, F),
    )


def _score(M: np.ndarray, F: np.ndarray, criterion: str) -> np.ndarray:
    """The criterion of each information matrix in ``M`` (..., p, p): larger is better.

    G: minus the worst tr(M^-1 F_j) = tr(A_j M^-1 A_j^T) over the candidates j.
    """
    sign, logdet = np.linalg.slogdet(M)
    if criterion == "D":
        return np.where(sign > 0, logdet, -np.inf)
    out = np.full(sign.shape, -np.inf)
    ok = sign > 0
    if ok.any():
        inv = np.linalg.inv(M[ok])
        p = F.shape[1]
        out[ok] = -(inv.reshape(-1, p * p) @ F.reshape(-1, p * p).T).max(axis=-1).reshape(inv.shape[:-2])
    return out


def _worst(M: np.ndarray, F: np.ndarray) -> float:
    return float(-_score(M, F, "G"))


def _exchange(F: np.ndarray, n: int, criterion: str) -> list[int]:
    """Greedy D-optimal construction, D exchange, then (for G) G exchange from the D plan."""
    N, p = F.shape[0], F.shape[1]
    ridge = 1e-9 * float(np.trace(F.sum(axis=0))) / (N * p) * np.eye(p)
    chosen: list[int] = []
    M = np.zeros((p, p))
    for _ in range(n):  # greedy, with a ridge while M is singular
        free = np.setdiff1d(np.arange(N), chosen)
        best = int(free[int(np.argmax(_score(M + F[free] + ridge, F, "D")))])
        chosen.append(best)
        M = M + F[best]
    chosen = _swaps(F, chosen, M, ridge, "D")
    return sorted(chosen if criterion == "D" else _swaps(F, chosen, F[chosen].sum(axis=0), ridge, criterion))


def _swaps(F: np.ndarray, chosen: list[int], M: np.ndarray, ridge: np.ndarray, criterion: str) -> list[int]:
    """Swap a chosen candidate for a free one while that improves the criterion."""
    N, n = F.shape[0], len(chosen)
    chosen = list(chosen)
    current = float(_score(M + ridge, F, criterion))
    for _ in range(_MAX_PASSES):
        improved = False
        for slot in range(n):
            free = np.setdiff1d(np.arange(N), chosen)
            if not free.size:
                break
            trial = M - F[chosen[slot]] + F[free] + ridge
            scores = _score(trial, F, criterion)
            j = int(np.argmax(scores))
            if scores[j] > current + 1e-10 * max(1.0, abs(current)):
                M = M - F[chosen[slot]] + F[free[j]]
                chosen[slot] = int(free[j])
                current = float(scores[j])
                improved = True
        if not improved:
            break
    return chosen


def _random_plans(
    A: np.ndarray, F: np.ndarray, n: int, names: tuple[str, ...], start: np.ndarray
) -> tuple[np.ndarray, int]:
    """Median standard errors of random plans of size n (seed 0), and how many could not identify."""
    rng = np.random.default_rng(0)
    stds = []
    bad = 0
    for _ in range(RANDOM_PLANS):
        pick = rng.choice(F.shape[0], size=n, replace=False)
        if not identifiability(A[pick].reshape(-1, A.shape[2]), names).identifiable:
            bad += 1
            continue
        stds.append(np.sqrt(np.diag(np.linalg.inv(F[pick].sum(axis=0)))) * start)
    if not stds:  # reported as such: random_unidentifiable == random_plans
        return np.full(start.size, np.nan), bad
    return np.median(np.array(stds), axis=0), bad
