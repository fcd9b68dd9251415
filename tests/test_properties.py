"""Property-based tests: every geometry and pose gives finite, consistent results or a documented error.

For random geometries (m, passive code, rb, rp, angles, staggers) and random
poses (near the home pose, and over the whole joint range and a little
beyond), each function either returns finite results that satisfy the
identities of the core, or raises one of the errors listed in docs/errors.md.
A NaN or an infinity must never come out silently.

The run is small by default (25 examples per test, for CI). For a longer run::

    UPSPU_HYPOTHESIS_PROFILE=long pytest tests/test_properties.py        # 2000 examples
    UPSPU_HYPOTHESIS_EXAMPLES=500 pytest tests/test_properties.py        # any number

Geometries are drawn from a grid (rb, rp in steps of 0.01 m, angles in steps of
5 deg) and each generated robot is cached, because a xacro run costs 0.1-0.3 s.
"""

from __future__ import annotations

import collections
import contextlib
import functools
import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, note, settings
from hypothesis import strategies as st

import upspu_pin as up

_PROFILES = {"ci": 25, "long": 2000}
_EXAMPLES = int(
    os.environ.get("UPSPU_HYPOTHESIS_EXAMPLES")
    or _PROFILES.get(os.environ.get("UPSPU_HYPOTHESIS_PROFILE", "ci"), 25)
)
#: Applied to each test (not loaded as a global profile, so other test files are unaffected).
PROFILE = settings(
    max_examples=_EXAMPLES,
    deadline=None,
    derandomize=_EXAMPLES <= 25,  # CI: the same examples on every run
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much],
    print_blob=True,
)

#: Outcomes per property in this run: (test name, "valid" | "error") -> count.
#: ``test_every_property_saw_valid_examples`` (last in the file) checks that no
#: property passed only because every example raised a documented error.
OUTCOMES: collections.Counter[tuple[str, str]] = collections.Counter()

#: What a pose may raise instead of returning (docs/errors.md).
POSE_ERRORS = (
    up.ConfigurationError,  # includes JointLimitError
    up.UnreachablePoseError,
    up.SingularConfigurationError,
)

# ---------------------------------------------------------------- strategies


def _grid(lo: float, hi: float, step: float) -> st.SearchStrategy[float]:
    n = round((hi - lo) / step)
    return st.integers(0, n).map(lambda i: round(lo + i * step, 10))


@st.composite
def geometries(draw: st.DrawFn) -> tuple[tuple[str, object], ...]:
    """Generator parameters, as a hashable tuple of (name, value)."""
    passive = draw(st.sampled_from(sorted(up.PASSIVE_CODES)))
    n = len(up.PASSIVE_CODES[passive])
    m = draw(st.integers(max(3, n), 6))
    params: dict[str, object] = {
        "m": m,
        "passive": passive,
        "rb": draw(_grid(0.08, 0.30, 0.01)),
        "rp": draw(_grid(0.03, 0.15, 0.01)),
        "base_angle": draw(_grid(0.0, 120.0, 5.0)),
        "platform_angle": draw(_grid(0.0, 120.0, 5.0)),
    }
    if draw(st.booleans()):
        params["base_stagger"] = draw(_grid(-45.0, 45.0, 5.0))
        params["platform_stagger"] = draw(_grid(-45.0, 45.0, 5.0))
    return tuple(sorted(params.items()))


@functools.cache
def robot_for(geometry: tuple[tuple[str, object], ...]) -> up.Robot:
    """The robot of a geometry, generated once."""
    return up.load("3ups_pu", **dict(geometry))  # the defaults, then the geometry


_SPREAD = {"passive_pz": 0.25, "passive_px": 0.06, "passive_py": 0.06}
#: Half-widths [m, rad] of the poses near the middle of the limits (the default FK guess).
_NEAR_MIDDLE = {"passive_pz": 0.15, "passive_px": 0.03, "passive_py": 0.03}


@st.composite
def poses(draw: st.DrawFn, robot: up.Robot) -> np.ndarray:
    """Passive coordinates: mostly near a working pose, sometimes anywhere in (and just past) the limits."""
    lower, upper = robot.passive.lower, robot.passive.upper
    margin = 0.05 * (upper - lower)
    kind = draw(st.integers(0, 3))
    if kind == 0:  # hypothesis' floats: boundaries and simple values
        return np.array([
            draw(st.floats(float(lo - d), float(hi + d), allow_nan=False))
            for lo, hi, d in zip(lower, upper, margin)
        ])
    if kind == 1:  # uniform over the range and a little beyond
        seed = draw(st.integers(0, 2**32 - 1))
        return np.random.default_rng(seed).uniform(lower - margin, upper + margin)
    q = []
    for joint in robot.passive_joints:
        centre = 0.66 if joint == "passive_pz" else 0.0
        spread = _SPREAD.get(joint, math.radians(25))
        q.append(draw(st.floats(centre - spread, centre + spread, allow_nan=False)))
    return np.array(q)


def _variant_robot(name: str) -> up.Robot:
    return _variant_cache(name)


@functools.cache
def _variant_cache(name: str) -> up.Robot:
    return up.load(name)


robots = st.one_of(
    st.sampled_from(sorted(up.VARIANTS)).map(_variant_robot),
    geometries().map(robot_for),
)

# ---------------------------------------------------------------- checks


def _finite(*arrays: object) -> None:
    for a in arrays:
        assert np.isfinite(np.asarray(a, dtype=float)).all(), f"non-finite result {a!r}"


def _symmetric_psd(M: np.ndarray, *, rank: int | None = None) -> None:
    scale = np.abs(M).max()
    assert scale > 0
    assert np.abs(M - M.T).max() <= 1e-12 * scale
    eig = np.linalg.eigvalsh(M)
    assert eig.min() >= -1e-12 * scale, f"not positive semi-definite: {eig}"
    if rank is not None:  # numerical rank (numpy's eps-based tolerance)
        assert np.linalg.matrix_rank(M) == rank


def _inverse_pair(C: np.ndarray, K: np.ndarray) -> None:
    """C·K = I, to the accuracy cond(K) allows."""
    cond = np.linalg.cond(K)
    error = np.abs(C @ K - np.eye(len(K))).max()
    assert error <= max(1e-9, 1e-14 * cond), f"|C K - I| = {error:.3e} with cond(K) = {cond:.3e}"


def _check_error(exc: Exception) -> None:
    """A documented error carries finite, consistent data."""
    assert str(exc)
    if isinstance(exc, up.SingularConfigurationError):
        assert exc.sigma_min <= exc.threshold or not math.isfinite(exc.sigma_min)
    if isinstance(exc, up.JointLimitError):
        assert not exc.lower <= exc.value <= exc.upper
    if isinstance(exc, up.UnreachablePoseError):
        assert not exc.lower <= exc.value <= exc.upper
    if isinstance(exc, up.ConvergenceError):
        assert exc.residual > 0 and exc.iterations >= 0


# ---------------------------------------------------------------- properties


@pytest.mark.slow
@PROFILE
@given(data=st.data(), robot=robots, k=st.floats(1.0, 1e7), c=st.floats(1e-7, 1.0))
def test_stiffness_models_are_finite_and_consistent(
    data: st.DataObject, robot: up.Robot, k: float, c: float
) -> None:
    q = data.draw(poses(robot), label="q")
    note(f"robot {robot!r} params {robot.params}")
    try:
        models = up.stiffness_models(robot, q, k=k, c=c)
    except POSE_ERRORS as exc:
        _check_error(exc)
        OUTCOMES["stiffness_models", "error"] += 1
        return
    OUTCOMES["stiffness_models", "valid"] += 1
    tsm, kcm, dsm = models.tsm, models.kcm, models.dsm
    _finite(models.J, models.sigma, models.leg_lengths, tsm.K, tsm.C, kcm.C, dsm.K, dsm.C)
    assert models.sigma_min > 0 and math.isfinite(models.condition)
    for joint_model in (tsm, dsm):
        _symmetric_psd(joint_model.K, rank=robot.n)
        _symmetric_psd(joint_model.C, rank=robot.n)
        _inverse_pair(joint_model.C, joint_model.K)
    _symmetric_psd(kcm.C, rank=robot.n)
    # KCM = Js C Js^T with C the TSM compliance for k = 1/c.
    Js = up.platform_jacobian(robot, q).Js
    C_tsm = up.stiffness_models(robot, q, k=1.0 / c, c=c).tsm.C
    expected = Js @ C_tsm @ Js.T
    assert np.abs(kcm.C - expected).max() <= 1e-9 * np.abs(expected).max()
    total = float(models.sigma @ models.sigma)
    assert np.abs(dsm.K * total - tsm.K).max() <= 1e-12 * np.abs(tsm.K).max()


@pytest.mark.slow
@PROFILE
@given(data=st.data(), robot=robots, k=st.floats(1.0, 1e7))
def test_single_models_agree_with_the_fast_path(data: st.DataObject, robot: up.Robot, k: float) -> None:
    q = data.draw(poses(robot), label="q")
    outcomes: dict[str, object] = {}
    for name, function in (
        ("fast", lambda: up.stiffness_models(robot, q, k=k, c=1.0 / k)),
        ("tsm", lambda: up.traditional_stiffness(robot, q, k=k)),
        ("kcm", lambda: up.kinetostatic_compliance(robot, q, c=1.0 / k)),
        ("dsm", lambda: up.dexterous_stiffness(robot, q, k=k)),
    ):
        try:
            outcomes[name] = function()
        except POSE_ERRORS as exc:
            _check_error(exc)
            outcomes[name] = type(exc)
    fast = outcomes["fast"]
    if not isinstance(fast, up.StiffnessModels):
        # stiffness_models also checks the leg strokes; the single-model
        # functions must not return a number where it raises.
        assert all(not isinstance(v, (up.JointStiffness, up.CartesianCompliance))
                   for v in outcomes.values()), outcomes
        OUTCOMES["single_models", "error"] += 1
        return
    OUTCOMES["single_models", "valid"] += 1
    tsm, kcm, dsm = outcomes["tsm"], outcomes["kcm"], outcomes["dsm"]
    assert isinstance(tsm, up.JointStiffness) and isinstance(dsm, up.JointStiffness)
    assert isinstance(kcm, up.CartesianCompliance)
    _finite(tsm.K, tsm.C, kcm.C, dsm.K, dsm.C)
    cond = fast.condition ** 2
    for a, b in ((fast.tsm.K, tsm.K), (fast.dsm.K, dsm.K)):
        assert np.abs(a - b).max() <= 1e-10 * np.abs(b).max()
    for a, b in ((fast.tsm.C, tsm.C), (fast.kcm.C, kcm.C), (fast.dsm.C, dsm.C)):
        assert np.abs(a - b).max() <= max(1e-10, 1e-14 * cond) * np.abs(b).max()


@pytest.mark.slow
@PROFILE
@given(data=st.data(), robot=robots)
def test_inverse_kinematics_closes_every_loop(data: st.DataObject, robot: up.Robot) -> None:
    q = data.draw(poses(robot), label="q")
    try:
        pose = up.inverse_kinematics(robot, q)
    except POSE_ERRORS as exc:
        _check_error(exc)
        OUTCOMES["inverse_kinematics", "error"] += 1
        return
    OUTCOMES["inverse_kinematics", "valid"] += 1
    _finite(pose.q, pose.leg_lengths)
    assert np.array_equal(pose.q_passive, q)
    assert up.closure_residual(robot, pose.q) <= 1e-9
    for leg, rho in zip(robot.legs, pose.leg_lengths):
        assert leg.length_limits[0] <= rho <= leg.length_limits[1]


@pytest.mark.slow
@PROFILE
@given(data=st.data(), robot=robots, seed=st.integers(0, 2**32 - 1))
def test_forward_kinematics_round_trip(data: st.DataObject, robot: up.Robot, seed: int) -> None:
    q = data.draw(poses(robot), label="q")
    try:
        pose = up.inverse_kinematics(robot, q)
        sigma = np.linalg.svd(up.parallel_jacobians(robot, q).J_rigid, compute_uv=False)
    except POSE_ERRORS as exc:
        _check_error(exc)
        OUTCOMES["forward_kinematics", "error"] += 1
        return
    OUTCOMES["forward_kinematics", "valid"] += 1
    assume(sigma[-1] > 1e-6 * sigma[0])  # a regular pose: the solution is locally unique
    guess = q + np.random.default_rng(seed).uniform(-1e-3, 1e-3, robot.n)
    try:
        solution = up.forward_kinematics(robot, pose.leg_lengths, guess=guess)
    except up.ConvergenceError as exc:  # documented, but a 1e-3 guess should converge
        _check_error(exc)
        pytest.fail(f"forward kinematics from a guess 1e-3 away did not converge: {exc}")
    _finite(solution.q, solution.residual)
    assert solution.residual <= 1e-12
    back = up.inverse_kinematics(robot, solution.q) if _within(robot, solution.q) else None
    if back is not None:
        assert np.abs(back.leg_lengths - pose.leg_lengths).max() <= 1e-11
    assert np.abs(solution.q - q).max() <= 1e-8 * max(1.0, sigma[0] / sigma[-1])


@pytest.mark.slow
@PROFILE
@given(data=st.data(), robot=robots)
def test_forward_kinematics_never_returns_a_silent_failure(data: st.DataObject, robot: up.Robot) -> None:
    """Any leg lengths (inside and outside the strokes), from the default guess.

    Half the examples take the lengths of a pose near the default guess (the
    middle of the passive limits), so that converged solutions are checked
    too, not only the errors. With m = n they are moved by up to 1 mm per leg
    (with m > n moved lengths are, rightly, no pose at all).
    """
    lengths = None
    if data.draw(st.booleans(), label="lengths of a pose"):
        middle = (robot.passive.lower + robot.passive.upper) / 2
        spread = np.array([_NEAR_MIDDLE.get(j, math.radians(10)) for j in robot.passive_joints])
        q = middle + spread * np.array([data.draw(st.floats(-1.0, 1.0), label=j)
                                        for j in robot.passive_joints])
        with contextlib.suppress(*POSE_ERRORS):
            lengths = up.inverse_kinematics(robot, q).leg_lengths
            if robot.m == robot.n:
                lengths = lengths + np.array([
                    data.draw(st.floats(-1e-3, 1e-3), label="length change") for _ in robot.legs])
    if lengths is None:
        lengths = np.array([
            data.draw(st.floats(leg.length_limits[0] - 0.05, leg.length_limits[1] + 0.05))
            for leg in robot.legs
        ])
    try:
        solution = up.forward_kinematics(robot, lengths, max_iterations=30)
    except (up.UnreachablePoseError, up.ConvergenceError, up.ConfigurationError) as exc:
        _check_error(exc)
        OUTCOMES["forward_kinematics_never_silent", "error"] += 1
        return
    OUTCOMES["forward_kinematics_never_silent", "valid"] += 1
    _finite(solution.q, solution.residual)
    assert solution.residual <= 1e-12
    # a converged solution reproduces the lengths it was given
    rebuilt = up.parallel_jacobians(robot, solution.q).B
    assert np.abs(rebuilt - lengths).max() <= 1e-9


@PROFILE
@given(
    robot=st.sampled_from(sorted(up.VARIANTS)).map(_variant_robot),
    index=st.integers(0, 5),
    bad=st.sampled_from([math.nan, math.inf, -math.inf]),
)
def test_non_finite_coordinates_are_refused_everywhere(robot: up.Robot, index: int, bad: float) -> None:
    q = np.array(up.VARIANTS[robot.name].home)
    q[index % robot.n] = bad
    for function in (up.stiffness_models, up.traditional_stiffness, up.kinetostatic_compliance,
                     up.dexterous_stiffness, up.inverse_kinematics, up.platform_jacobian,
                     up.parallel_jacobians):
        with pytest.raises(up.ConfigurationError):
            function(robot, q)
    with pytest.raises(up.ConfigurationError):
        up.forward_kinematics(robot, np.full(robot.m, bad))


def _within(robot: up.Robot, q: np.ndarray) -> bool:
    return bool(((robot.passive.lower <= q) & (q <= robot.passive.upper)).all())


#: Properties whose point is the error path too: they must also see documented errors.
BOTH_OUTCOMES = ("forward_kinematics_never_silent",)


def test_every_property_saw_valid_examples() -> None:
    """Each property above that ran drew at least one pose that returned results.

    The properties of :data:`BOTH_OUTCOMES` must also have seen at least one
    documented error: a run that only ever converged (or only ever raised)
    proves half of what they claim.
    """
    ran = {name for name, _ in OUTCOMES}
    if not ran:
        pytest.skip("no property test ran in this session (deselected)")
    for name in sorted(ran):
        assert OUTCOMES[name, "valid"] > 0, (name, dict(OUTCOMES))
        if name in BOTH_OUTCOMES:
            assert OUTCOMES[name, "error"] > 0, (name, dict(OUTCOMES))

