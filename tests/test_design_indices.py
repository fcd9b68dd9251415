"""Global workspace indices against an independent per-pose computation (stiffness_models)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.design import indices_from_sweep, workspace_indices


def _workspace(robot: up.Robot, seed: int, count: int = 240) -> np.ndarray:
    """Random poses that reach beyond the joint limits and strokes, so some are invalid."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.passive.lower, robot.passive.upper
    centre, half = (lo + hi) / 2, (hi - lo) / 2
    return centre + rng.uniform(-1.15, 1.15, (count, robot.n)) * half


def _percentile(values: np.ndarray, level: float) -> float:
    """Type-7 percentile by sorting and interpolating by hand."""
    s = np.sort(values)
    pos = (len(s) - 1) * level / 100
    lo = math.floor(pos)
    hi = min(lo + 1, len(s) - 1)
    return float(s[lo] + (pos - lo) * (s[hi] - s[lo]))


def _reference(robot: up.Robot, q: np.ndarray, model: str, measure: str, k: float, c: float,
               level: float) -> dict[str, float]:
    values, inverse = [], []
    for pose in q:
        try:
            sm = up.stiffness_models(robot, pose, k=k, c=c)
        except up.UpspuError:
            continue
        C = getattr(sm, model).C
        if measure == "trace":
            values.append(float(np.trace(C)))
        else:
            axes = up.TWIST_AXES if model == "kcm" else robot.passive_joints
            values.append(float(C[axes.index(measure), axes.index(measure)]))
        inverse.append(1.0 / sm.condition)
    v = np.array(values)
    return {"worst": float(v.max()), "mean": float(v.mean()), "percentile": _percentile(v, level),
            "gci": float(np.mean(inverse)), "valid_fraction": len(v) / len(q)}


@pytest.mark.parametrize(("name", "model", "measure"), [
    ("3ups_pu", "tsm", "trace"),
    ("3ups_pu", "kcm", "theta_y"),
    ("4ups_pu", "dsm", "passive_pz"),
    ("5ups_pppu", "kcm", "trace"),
    ("4ups_ps", "tsm", "passive_rz"),
])
def test_indices_match_per_pose_models(name: str, model: str, measure: str) -> None:
    robot = up.load(name)
    q = _workspace(robot, 51)
    k, c, level = 2e3, 4e-4, 90.0
    got = workspace_indices(robot, q, model=model, measure=measure, percentile=level, k=k, c=c)
    ref = _reference(robot, q, model, measure, k, c, level)
    assert 0.2 < got.valid_fraction < 0.95  # the sample has both kinds of pose
    assert got.valid_fraction == ref["valid_fraction"]
    assert got.valid_count == round(ref["valid_fraction"] * len(q))
    for key in ("worst", "mean", "percentile", "gci"):
        assert getattr(got, key) == pytest.approx(ref[key], rel=1e-9), key
    assert 0 < got.gci <= 1
    worst = up.stiffness_models(robot, got.worst_pose, k=k, c=c)
    C = getattr(worst, model).C
    axes = up.TWIST_AXES if model == "kcm" else robot.passive_joints
    j = axes.index(measure) if measure != "trace" else -1
    at_worst = float(np.trace(C)) if measure == "trace" else float(C[j, j])
    assert got.worst == pytest.approx(at_worst, rel=1e-9)


def test_indices_from_one_sweep_agree_with_the_wrapper() -> None:
    robot = up.load("3ups_pu")
    q = _workspace(robot, 52)
    result = up.sweep(robot, q, kernel="numpy")
    a = indices_from_sweep(result, model="kcm", measure="z", percentile=50)
    b = workspace_indices(robot, q, model="kcm", measure="z", percentile=50, kernel="numpy")
    assert a.as_dict() == b.as_dict()
    assert a.unit == "m/N"
    assert indices_from_sweep(result, model="tsm", measure="passive_rx").unit == "rad/(N·m)"


def test_bad_requests_are_errors_before_the_sweep() -> None:
    robot = up.load("3ups_pu")
    q = _workspace(robot, 53, count=10)
    with pytest.raises(up.UnknownNameError, match="tsm, kcm, dsm, ksm, cct, vjm"):
        workspace_indices(robot, q, model="nosuch")
    with pytest.raises(up.UnknownNameError, match="theta_z"):
        workspace_indices(robot, q, model="kcm", measure="passive_pz")
    with pytest.raises(up.ParameterError, match="percentile"):
        workspace_indices(robot, q, percentile=101)


def test_an_empty_workspace_is_an_error() -> None:
    robot = up.load("3ups_pu")
    outside = np.tile([5.0, 0.0, 0.0], (4, 1))  # far above the stroke
    with pytest.raises(up.ParameterError, match="at least one reachable"):
        workspace_indices(robot, outside)
