"""The batch sweep and its kernels: against the definitions, against the per-pose route, per leg.

References are computed here from Pinocchio (``up.parallel_jacobians``, the
definition of J_rigid, or Pinocchio's own frame Jacobians and placements)
and from the per-pose route (``up.stiffness_models``), never from the
kernels' packed geometry.
"""

from __future__ import annotations

import dataclasses
import os
import tracemalloc
from collections import Counter
from types import ModuleType

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from conftest import VARIANT_NAMES, random_geometry, random_poses
from upspu_pin.batch import sweep
from upspu_pin.batch.geometry import kernel_geometry
from upspu_pin.batch.kernels import numba_available
from upspu_pin.batch.result import ARRAY_KEYS, FULL_KEYS, MASK_KEYS
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K

# CI installs the test extras, numba included: there a missing numba is a failure, not a skip.
_NO_NUMBA = not numba_available() and not os.environ.get("CI")
KERNELS = [
    "numpy",
    # slow: the first numba call of a structure compiles its kernel (seconds to a minute under load)
    pytest.param("numba", marks=[pytest.mark.skipif(_NO_NUMBA, reason="no numba"), pytest.mark.slow]),
]
RTOL = 1e-10
_MASKS = ("outside_joint_limits", "outside_strokes", "outside_u_limits", "singular")


def kernel_module(kernel: str) -> ModuleType:
    if kernel == "numba":
        from upspu_pin.batch import kernel_numba

        return kernel_numba
    from upspu_pin.batch import kernel_numpy

    return kernel_numpy


def assert_rel(ours: np.ndarray, ref: np.ndarray, err_msg: str = "") -> None:
    """Equal to RTOL relative to the reference's largest entry."""
    ref = np.asarray(ref, dtype=float)
    scale = float(np.max(np.abs(ref)))
    assert scale > 0
    np.testing.assert_allclose(ours, ref, rtol=0, atol=RTOL * scale, err_msg=err_msg)


#: The most legs the numba tests give a variant: the most of any registered variant with the same
#: passive leg (3ups_pu and 4ups_pu take 3 or 4, the others their own), so that the compiled
#: structures are the registered variants' ones, which the suite compiles once (the warmup in
#: conftest). Each other leg count is a cold compile of its own (10-30 s on two busy cores); the
#: numpy kernel takes every m, and test_codegen compiles structures the family lacks.
NUMBA_MAX_M = {code: max(v.params.m for v in up.VARIANTS.values() if v.params.passive == code)
               for code in {v.params.passive for v in up.VARIANTS.values()}}


def any_geometry(name: str, rng: np.random.Generator, *, kernel: str = "numpy") -> dict[str, float]:
    """Random generator parameters, m included (m >= n; for numba at most :data:`NUMBA_MAX_M`)."""
    n = len(up.VARIANTS[name].home)
    m = int(rng.integers(n, n + 3))
    if kernel == "numba":
        m = min(m, NUMBA_MAX_M[up.VARIANTS[name].params.passive])
    return random_geometry(rng) | {
        "m": m,
        "base_stagger": float(rng.uniform(-40, 40)),
        "platform_stagger": float(rng.uniform(-40, 40)),
    }


def models_from(J: np.ndarray, Js: np.ndarray, k: np.ndarray, c: np.ndarray) -> dict[str, np.ndarray]:
    """The models as the paper defines them, from J_rigid (m, n) and J_s (6, n)."""
    K = J.T @ np.diag(k) @ J
    C = np.linalg.inv(K)
    Cc = Js @ np.linalg.inv(J.T @ np.diag(1.0 / c) @ J) @ Js.T
    sigma = np.linalg.svd(J, compute_uv=False)
    total = float(sigma @ sigma)
    return {"tsm_K": K, "tsm_C": C, "kcm_C": Cc, "dsm_K": K / total, "dsm_C": C * total,
            "sigma_min": sigma[-1:], "condition": sigma[:1] / sigma[-1:],
            "sigma_sq_sum": np.array([total])}


def assert_sweep_equals(
    result: up.SweepResult, i: int, ref: dict[str, np.ndarray], lengths: np.ndarray
) -> None:
    assert result.full is not None
    assert_rel(result.leg_lengths[i], lengths, "leg_lengths")
    for key in FULL_KEYS:
        assert_rel(result.full[key][i], ref[key], key)
    for model in ("tsm", "dsm", "kcm"):
        C = ref[f"{model}_C"]
        assert_rel(getattr(result, f"{model}_C_diag")[i], np.diag(C), model)
        assert_rel(getattr(result, f"{model}_C_trace")[i], np.trace(C), model)
    assert_rel(result.sigma_min[i], ref["sigma_min"][0], "sigma_min")
    assert_rel(result.condition[i], ref["condition"][0], "condition")
    if "sigma_sq_sum" in ref:  # the DSM's scale, from the SVD of the definition's J
        assert_rel(result.sigma_sq_sum[i], ref["sigma_sq_sum"][0], "sigma_sq_sum")


def assert_matches_per_pose(robot: up.Robot, q: np.ndarray, kernel: str, **kc: object) -> None:
    result = sweep(robot, q, kernel=kernel, full=True, **kc)  # type: ignore[arg-type]
    assert result.kernel == kernel
    assert result.valid.all()
    for i, qi in enumerate(q):
        ref = up.stiffness_models(robot, qi, **kc)  # type: ignore[arg-type]
        sigma_max = ref.sigma_min * ref.condition
        matrices = {"tsm_K": ref.tsm.K, "tsm_C": ref.tsm.C, "kcm_C": ref.kcm.C, "dsm_K": ref.dsm.K,
                    "dsm_C": ref.dsm.C, "sigma_min": np.array([ref.sigma_min]),
                    "condition": np.array([sigma_max / ref.sigma_min])}
        assert_sweep_equals(result, i, matrices, ref.leg_lengths)


# ---------------------------------------------------------------- the definitions


@pytest.mark.slow
@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_kernel_jacobians_equal_the_definition_at_random_geometry(name: str, kernel: str) -> None:
    rng = np.random.default_rng(31 + VARIANT_NAMES.index(name))
    for _ in range(2):
        robot = up.load(name, **any_geometry(name, rng, kernel=kernel))
        geom = robot.geometry
        q = geom.lower + (geom.upper - geom.lower) * rng.uniform(0, 1, (40, robot.n))  # full range
        kin = kernel_module(kernel).jacobians(kernel_geometry(geom), q)
        for i, qi in enumerate(q):
            ref = up.parallel_jacobians(robot, qi)
            assert_rel(kin.J[i], ref.J_rigid, "J_rigid")
            assert_rel(kin.Js[i], ref.Js, "Js")
            assert_rel(kin.lengths[i], ref.B, "lengths")
            assert_rel(kin.leg_vectors[i], ref.A[:, :3], "leg vectors")


@pytest.mark.slow
@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_sweep_equals_the_definition_at_random_geometry(name: str, kernel: str) -> None:
    rng = np.random.default_rng(47 + VARIANT_NAMES.index(name))
    robot = up.load(name, **any_geometry(name, rng, kernel=kernel))
    q = random_poses(robot, up.VARIANTS[name].home, rng, 30)
    for k, c in ((np.full(robot.m, 2500.0), np.full(robot.m, 4e-4)),
                 (rng.uniform(500, 2000, robot.m), rng.uniform(5e-4, 2e-3, robot.m))):
        uniform = bool(np.all(k == k[0]))
        result = sweep(robot, q, kernel=kernel, full=True,
                       k=float(k[0]) if uniform else k, c=float(c[0]) if uniform else c)
        compared = 0
        for i in np.flatnonzero(result.valid):
            ref = up.parallel_jacobians(robot, q[i])
            # RTOL holds to a condition of J of 1e3: C's rounding grows as the condition squared.
            if np.linalg.cond(ref.J_rigid) <= 1e3:
                assert_sweep_equals(result, i, models_from(ref.J_rigid, ref.Js, k, c), ref.B)
                compared += 1
        assert compared >= 20, (compared, result.valid.sum())


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_sweep_equals_stiffness_models_near_home(
    robots: dict[str, up.Robot], name: str, kernel: str
) -> None:
    robot = robots[name]
    rng = np.random.default_rng(11)
    q = random_poses(robot, up.VARIANTS[name].home, rng, 25)
    assert_matches_per_pose(robot, q, kernel)
    k = rng.uniform(500, 2000, robot.m)
    c = rng.uniform(5e-4, 2e-3, robot.m)
    assert_matches_per_pose(robot, q[:8], kernel, k=k, c=c)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_sweep_equals_stiffness_models_at_random_geometry(name: str, kernel: str) -> None:
    rng = np.random.default_rng(23 + VARIANT_NAMES.index(name))
    robot = up.load(name, **random_geometry(rng))
    q = random_poses(robot, up.VARIANTS[name].home, rng, 10)
    assert_matches_per_pose(robot, q, kernel, k=2500.0, c=4e-4)


# ---------------------------------------------------------------- one validity rule


def per_pose_outcome(robot: up.Robot, q: np.ndarray) -> str:
    """What the per-pose route says of a pose: the first part of the rule that fails, or valid."""
    try:
        up.stiffness_models(robot, q)
    except up.JointLimitError:
        return "outside_joint_limits"
    except up.UnreachablePoseError as exc:
        if exc.quantity.startswith("length"):
            return "outside_strokes"
        assert "angle" in exc.quantity or "U reach" in exc.quantity, exc.quantity
        return "outside_u_limits"
    except up.SingularConfigurationError:
        return "singular"
    return "valid"


def sweep_outcome(result: up.SweepResult, i: int) -> str:
    """The first part of the rule that the sweep's masks flag at pose i, or valid."""
    for key in _MASKS:
        if getattr(result, key)[i]:
            return key
    return "valid"


def property_robots(kernel: str = "numpy") -> list[up.Robot]:
    """Every variant at two random geometries (one with narrow U limits), plus a singular design."""
    rng = np.random.default_rng(2026)
    out = []
    for name in VARIANT_NAMES:
        out.append(up.load(name, **any_geometry(name, rng, kernel=kernel)))
        narrow = any_geometry(name, rng, kernel=kernel)
        out.append(up.load(name, **narrow, u_limit=float(rng.uniform(15, 35))))
    # Evenly spaced points: every pose of the 6-6 platform is singular.
    out.append(up.load("6ups_ppps", base_stagger=0.0, platform_stagger=0.0))
    return out


def full_range_poses(robot: up.Robot, rng: np.random.Generator, count: int) -> np.ndarray:
    """Uniform over the passive ranges, a tenth of the poses a little beyond them."""
    lower, upper = robot.geometry.lower, robot.geometry.upper
    q = lower + (upper - lower) * rng.uniform(0, 1, (count, robot.n))
    beyond = rng.uniform(0, 1, count) < 0.1
    q[beyond] = lower + (upper - lower) * rng.uniform(-0.1, 1.1, (int(beyond.sum()), robot.n))
    return q


@pytest.mark.slow
@pytest.mark.parametrize("kernel", KERNELS)
def test_masks_agree_with_the_per_pose_route_in_the_full_ranges(kernel: str) -> None:
    rng = np.random.default_rng(7)
    seen: Counter[str] = Counter()
    for robot in property_robots(kernel):
        q = full_range_poses(robot, rng, 160)
        result = sweep(robot, q, kernel=kernel, chunk_size=100)  # chunks of 100 and 60 poses
        for i, qi in enumerate(q):
            expected = per_pose_outcome(robot, qi)
            assert sweep_outcome(result, i) == expected, (robot.name, qi.tolist())
            assert bool(result.valid[i]) == (expected == "valid"), (robot.name, qi.tolist())
            seen[expected] += 1
        finite = np.isfinite(result.tsm_C_trace)
        np.testing.assert_array_equal(finite, result.valid)
    # Every part of the rule decided some poses (else the test would prove nothing about it).
    for outcome in (*_MASKS, "valid"):
        assert seen[outcome] >= 10, seen


def _edited(robot: up.Robot, edit: object) -> up.Robot:
    model = robot.model
    edit(model)  # type: ignore[operator]
    return robot.with_model(model)


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("too", ["short", "long"])
def test_every_legs_stroke_is_checked(robots: dict[str, up.Robot], kernel: str, too: str) -> None:
    robot = robots["6ups_ppps"]
    home = np.array(up.VARIANTS["6ups_ppps"].home)
    lengths = up.stiffness_models(robot, home).leg_lengths
    for i, leg in enumerate(robot.legs):

        def narrow(model: pin.Model, leg: up.Leg = leg, i: int = i) -> None:
            j = leg.idx_q[2]
            value = lengths[i] - leg.length_offset  # the prismatic joint's value at home
            if too == "short":
                model.lowerPositionLimit[j] = value + 1e-3
            else:
                model.upperPositionLimit[j] = value - 1e-3

        edited = _edited(robot, narrow)
        result = sweep(edited, home[None, :], kernel=kernel)
        assert result.outside_strokes.tolist() == [True], (leg.name, too)
        assert not result.outside_u_limits[0] and not result.valid[0]
        assert np.isnan(result.kcm_C_trace[0])
        with pytest.raises(up.UnreachablePoseError) as info:
            up.stiffness_models(edited, home)
        assert info.value.leg == leg.name and info.value.quantity.startswith("length")
    assert sweep(robot, home[None, :], kernel=kernel).valid.all()


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("joint", [0, 1])
def test_every_legs_u_limits_are_checked(robots: dict[str, up.Robot], kernel: str, joint: int) -> None:
    robot = robots["5ups_pppu"]
    home = np.array(up.VARIANTS["5ups_pppu"].home)
    full = up.inverse_kinematics(robot, home).q
    for leg in robot.legs:
        angle = float(full[leg.idx_q[joint]])

        def narrow(model: pin.Model, leg: up.Leg = leg, angle: float = angle) -> None:
            j = leg.idx_q[joint]
            # The other U solution lies beyond +-90 degrees: excluded by +-80 degree limits.
            if angle > 0:
                model.upperPositionLimit[j] = angle - 1e-3
            else:
                model.lowerPositionLimit[j] = angle + 1e-3

        edited = _edited(robot, narrow)
        result = sweep(edited, home[None, :], kernel=kernel)
        assert result.outside_u_limits.tolist() == [True], leg.name
        assert not result.outside_strokes[0] and not result.valid[0]
        with pytest.raises(up.UnreachablePoseError) as info:
            up.stiffness_models(edited, home)
        assert info.value.leg == leg.name and info.value.quantity == f"{leg.joints[joint]} angle [rad]"
        unmasked = sweep(edited, home[None, :], kernel=kernel, limits=False)
        assert unmasked.outside_u_limits[0] and unmasked.valid[0]


@pytest.mark.parametrize("kernel", KERNELS)
def test_out_of_limits_poses_are_flagged_and_nan(robots: dict[str, up.Robot], kernel: str) -> None:
    robot = robots["3ups_pu"]
    home = np.array(up.VARIANTS["3ups_pu"].home)
    z_max = float(robot.passive.upper[0])
    q = np.array([home, home + np.array([0, 0, 2.0]), home, [z_max + 0.05, 0.17, 0.0], home])
    long = home.copy()
    long[0] = z_max - 0.01  # inside the z limits, legs longer than their stroke
    q = np.vstack([q, long])
    result = sweep(robot, q, kernel=kernel)
    assert result.outside_joint_limits.tolist() == [False, True, False, True, False, False]
    assert result.outside_strokes[-1], result.leg_lengths[-1]
    assert result.valid.tolist() == [True, False, True, False, True, False]
    arrays = result.as_arrays()
    for key in ARRAY_KEYS:
        values = arrays[key]
        finite = np.isfinite(values).reshape(len(q), -1).all(axis=1)
        if key.startswith(("tsm", "kcm", "dsm")):
            assert (finite == result.valid).all(), key
        else:
            assert finite.all(), key
    unmasked = sweep(robot, q, kernel=kernel, limits=False)
    assert unmasked.valid.all()
    for key in _MASKS:
        assert getattr(unmasked, key).tolist() == getattr(result, key).tolist(), key
    np.testing.assert_array_equal(unmasked.tsm_C_diag[result.valid], result.tsm_C_diag[result.valid])


@pytest.mark.parametrize("kernel", KERNELS)
def test_singular_poses_are_flagged_not_raised(kernel: str) -> None:
    # Evenly spaced points: every pose of the 6-6 platform is singular.
    robot = up.load("6ups_ppps", base_stagger=0.0, platform_stagger=0.0)
    q = random_poses(robot, up.VARIANTS["6ups_ppps"].home, np.random.default_rng(3), 6)
    result = sweep(robot, q, kernel=kernel, full=True)
    assert result.singular.all() and not result.valid.any()
    assert np.isnan(result.tsm_C_diag).all() and np.isnan(result.kcm_C_trace).all()
    assert result.full is not None and np.isnan(result.full["kcm_C"]).all()
    assert np.isfinite(result.sigma_min).all()
    assert (result.sigma_min <= 1e-9 * result.sigma_min * result.condition).all()
    for qi, smin in zip(q, result.sigma_min):
        with pytest.raises(up.SingularConfigurationError) as info:
            up.stiffness_models(robot, qi)
        assert info.value.sigma_min <= info.value.threshold
        assert abs(smin) <= 1e-9 * info.value.sigma_max


# ---------------------------------------------------------------- an edited model


def _move_placements(model: pin.Model, robot: up.Robot, rng: np.random.Generator) -> None:
    """Move the passive joint placements and the platform frame off identity, in ``model``."""
    for jid in robot.passive.joint_ids:
        rotation = pin.utils.rpyToMatrix(*rng.uniform(-0.15, 0.15, 3))
        model.jointPlacements[jid] = pin.SE3(rotation, rng.uniform(-0.02, 0.02, 3))
    rotation = pin.utils.rpyToMatrix(*rng.uniform(-0.2, 0.2, 3))
    model.frames[robot.passive.platform_frame].placement = pin.SE3(rotation, rng.uniform(-0.02, 0.02, 3))


def pinocchio_reference(
    model: pin.Model, robot: up.Robot, qi: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Pinocchio's own P, Q, J_s, leg vectors and J_rigid at qi, from ``model`` (A, B built here)."""
    data = model.createData()
    full = pin.neutral(model)
    full[list(robot.passive.idx_q)] = qi
    frame = robot.passive.platform_frame
    Js = pin.computeFrameJacobian(model, data, full, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
    Js = Js[:, list(robot.passive.idx_v)]
    pin.forwardKinematics(model, data, full)  # every joint, the legs' U joints too
    pin.updateFramePlacements(model, data)
    P, Q = data.oMf[frame].translation.copy(), data.oMf[frame].rotation.copy()
    sockets = np.array([data.oMf[model.getFrameId(f"closing_{leg.name}_2")].translation
                        for leg in robot.legs])
    bases = np.array([data.oMi[model.getJointId(leg.joints[0])].translation for leg in robot.legs])
    d = sockets - bases
    A = np.hstack([d, np.cross(sockets - P, d)])
    B = np.linalg.norm(d, axis=1)
    return P, Q, Js, d, (A / B[:, None]) @ Js


def _move_attachments(model: pin.Model, robot: up.Robot, rng: np.random.Generator) -> None:
    """Move each leg's base point and socket (its first joint and its closing_*_2 frame) up to 2 cm.

    Unlike :func:`_move_placements`, the kernel's structure stays: attachment points are data.
    """
    for leg in robot.legs:
        jid, fid = model.getJointId(leg.joints[0]), model.getFrameId(f"closing_{leg.name}_2")
        shift = rng.uniform(-0.02, 0.02, (2, 3))
        base = model.jointPlacements[jid]
        model.jointPlacements[jid] = pin.SE3(base.rotation, base.translation + shift[0])
        socket = model.frames[fid].placement
        model.frames[fid].placement = pin.SE3(socket.rotation, socket.translation + shift[1])


#: The edited structure the numba kernel is compiled for here (a cold compile, 15-30 s on two busy
#: cores): 6ups_ppps, whose passive chain has every joint kind (P and R about x, y and z), each
#: placement moved and turned; the numpy kernel runs on every variant.
_EDITED_NUMBA = ("6ups_ppps",)


@pytest.mark.parametrize(("name", "kernel"), [
    *[(name, "numpy") for name in VARIANT_NAMES],
    *[pytest.param(name, "numba", marks=KERNELS[1].marks) for name in _EDITED_NUMBA],
])
def test_sweep_follows_an_edited_model(name: str, kernel: str) -> None:
    rng = np.random.default_rng(5 + VARIANT_NAMES.index(name))
    robot = up.load(name)
    model = robot.model
    _move_placements(model, robot, rng)
    moved = robot.with_model(model)
    q = random_poses(robot, up.VARIANTS[name].home, rng, 12)
    kin = kernel_module(kernel).jacobians(kernel_geometry(moved.geometry), q)
    result = sweep(moved, q, kernel=kernel, full=True)
    assert result.valid.sum() >= 8
    k, c = np.full(robot.m, DEFAULT_K), np.full(robot.m, DEFAULT_C)
    for i, qi in enumerate(q):
        P, Q, Js, d, J = pinocchio_reference(model, robot, qi)
        np.testing.assert_allclose(kin.P[i], P, atol=1e-13)
        np.testing.assert_allclose(kin.Q[i], Q, atol=1e-13)
        np.testing.assert_allclose(kin.Js[i], Js, atol=1e-13)
        np.testing.assert_allclose(kin.leg_vectors[i], d, atol=1e-13)
        assert_rel(kin.J[i], J, "J_rigid")
        if result.valid[i]:
            assert_sweep_equals(result, i, models_from(J, Js, k, c), np.linalg.norm(d, axis=1))
    # The edit matters: the original robot gives other values.
    original = sweep(robot, q, kernel=kernel)
    assert np.nanmax(np.abs(original.tsm_C_trace / result.tsm_C_trace - 1)) > 1e-3


@pytest.mark.parametrize("kernel", KERNELS)
def test_editing_robot_model_changes_nothing(kernel: str) -> None:
    robot = up.load("4ups_ps")
    q = random_poses(robot, up.VARIANTS["4ups_ps"].home, np.random.default_rng(9), 20)
    before = sweep(robot, q, kernel=kernel, full=True).as_arrays()
    per_pose = [up.stiffness_models(robot, qi).kcm.C for qi in q[:5]]
    geometry = {f.name: np.array(getattr(robot.geometry, f.name))
                for f in dataclasses.fields(robot.geometry)}
    model = robot.model
    # The numba kernel gets an edit of data only (its structure is compiled once per suite, and
    # an edited structure once in test_sweep_follows_an_edited_model).
    (_move_placements if kernel == "numpy" else _move_attachments)(model, robot, np.random.default_rng(9))
    for j in robot.legs[-1].idx_q:
        model.upperPositionLimit[j] = model.lowerPositionLimit[j]
    after = sweep(robot, q, kernel=kernel, full=True).as_arrays()
    for key in before:
        np.testing.assert_array_equal(after[key], before[key], err_msg=key)
    for key, value in geometry.items():
        np.testing.assert_array_equal(getattr(robot.geometry, key), value, err_msg=key)
    for qi, C in zip(q, per_pose):  # the per-pose route, which runs Pinocchio on the robot's model
        np.testing.assert_array_equal(up.stiffness_models(robot, qi).kcm.C, C)
    edited = sweep(robot.with_model(model), q, kernel=kernel).as_arrays()
    assert not np.array_equal(edited["tsm_C_trace"], before["tsm_C_trace"], equal_nan=True)


# ---------------------------------------------------------------- the two kernels, chunks, memory


@pytest.mark.slow
def test_kernels_agree_on_many_poses(robots: dict[str, up.Robot]) -> None:
    if _NO_NUMBA:
        pytest.skip("no numba")
    for name in VARIANT_NAMES:
        robot = robots[name]
        q = random_poses(robot, up.VARIANTS[name].home, np.random.default_rng(1), 3000)
        a = sweep(robot, q, kernel="numpy", full=True, chunk_size=700).as_arrays()
        b = sweep(robot, q, kernel="numba", full=True).as_arrays()
        assert a.keys() == b.keys()
        for key in a:
            if a[key].dtype == bool:
                np.testing.assert_array_equal(a[key], b[key])
            else:
                scale = np.nanmax(np.abs(a[key]))
                np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-11 * scale, err_msg=key)


def test_result_shapes_keys_and_labels(robots: dict[str, up.Robot]) -> None:
    robot = robots["5ups_pppu"]
    q = random_poses(robot, up.VARIANTS["5ups_pppu"].home, np.random.default_rng(2), 7)
    result = sweep(robot, q, kernel="numpy")
    arrays = result.as_arrays()
    assert tuple(arrays) == ARRAY_KEYS + MASK_KEYS
    assert "outside_u_limits" in MASK_KEYS
    n, m = robot.n, robot.m
    shapes = {"q": (7, n), "leg_lengths": (7, m), "tsm_C_diag": (7, n), "kcm_C_diag": (7, 6),
              "dsm_C_diag": (7, n)}
    for key in ARRAY_KEYS:
        assert arrays[key].shape == shapes.get(key, (7,)), key
    for key in MASK_KEYS:
        assert arrays[key].shape == (7,) and arrays[key].dtype == bool, key
    assert result.kcm_axes == up.TWIST_AXES
    assert result.passive_joints == robot.passive_joints
    assert len(result) == 7
    full = sweep(robot, q, kernel="numpy", full=True).as_arrays()
    assert tuple(full) == ARRAY_KEYS + MASK_KEYS + FULL_KEYS
    assert full["kcm_C"].shape == (7, 6, 6) and full["tsm_K"].shape == (7, n, n)
    assert sweep(robot, np.empty((0, n)), kernel="numpy").q.shape == (0, n)


def test_bad_inputs_raise_with_the_data(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    with pytest.raises(up.ConfigurationError):
        sweep(robot, np.zeros((4, 2)))
    q = np.tile(up.VARIANTS["3ups_pu"].home, (5, 1))
    q[3, 1] = np.nan
    with pytest.raises(up.ConfigurationError, match="pose 3"):
        sweep(robot, q)
    with pytest.raises(up.UnknownNameError, match="numpy"):
        sweep(robot, q[:2], kernel="fortran")
    with pytest.raises(up.ParameterError):
        sweep(robot, q[:2], k=-1.0)
    with pytest.raises(up.ParameterError):
        sweep(robot, q[:2], chunk_size=0)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_bad_pose_is_named_by_its_index_in_the_sweep_whatever_its_chunk(
    robots: dict[str, up.Robot], workers: int
) -> None:
    # Each chunk checks its own poses: the error must still name the sweep's first bad
    # pose (chunk 3's of 64, not chunk 4's, though a second thread may meet that one first).
    robot = robots["3ups_pu"]
    q = np.tile(up.VARIANTS["3ups_pu"].home, (300, 1))
    q[250, 2] = np.inf
    q[170, 0] = np.nan
    with pytest.raises(up.ConfigurationError, match=r"pose 170\)"):
        sweep(robot, q, kernel="numpy", chunk_size=64, workers=workers)


@pytest.mark.slow
def test_the_result_keeps_its_own_copy_of_the_poses_in_any_layout(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    q = full_range_poses(robot, np.random.default_rng(8), 300)
    ref = sweep(robot, q.copy(), kernel="numpy", chunk_size=64)
    wide = np.zeros((300, 5))
    wide[:, 1:4] = q
    for given in (np.asfortranarray(q), wide[:, 1:4], np.repeat(q, 2, axis=0)[::2], q.tolist()):
        got = sweep(robot, given, kernel="numpy", chunk_size=64)
        assert got.q.flags.c_contiguous and not np.shares_memory(got.q, np.asarray(given))
        for key, value in ref.as_arrays().items():
            np.testing.assert_array_equal(got.as_arrays()[key], value, err_msg=key)
    mine = q.copy()
    result = sweep(robot, mine, kernel="numpy", chunk_size=64)
    mine[:] = 0.0  # the caller's array changes after the sweep: the result does not
    np.testing.assert_array_equal(result.q, q)


@pytest.mark.slow
@pytest.mark.parametrize("kernel", KERNELS)
def test_chunking_does_not_change_results(kernel: str) -> None:
    robot = up.load("5ups_pppu", u_limit=30.0)
    rng = np.random.default_rng(4)
    q = full_range_poses(robot, rng, 1000)
    one = sweep(robot, q, kernel=kernel, chunk_size=1000).as_arrays()
    assert one["outside_u_limits"].any() and one["valid"].any()
    for chunk in (97, 999):  # 999: a last chunk of one pose
        many = sweep(robot, q, kernel=kernel, chunk_size=chunk).as_arrays()
        for key in one:
            np.testing.assert_array_equal(one[key], many[key], err_msg=f"{key}, chunks of {chunk}")


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_a_lone_pose_gets_the_bits_it_gets_among_others(name: str) -> None:
    """A sweep of one pose (numpy drops a chunk's pose axis) equals that pose in a sweep of four."""
    robot = up.load(name)
    q = random_poses(robot, up.VARIANTS[name].home, np.random.default_rng(11), 4)
    for full in (False, True):
        both = sweep(robot, q, kernel="numpy", full=full).as_arrays()
        for i in range(4):
            alone = sweep(robot, q[i:i + 1], kernel="numpy", full=full).as_arrays()
            for key, value in both.items():
                np.testing.assert_array_equal(alone[key][0], value[i], err_msg=f"{key}, pose {i}, {full=}")


def test_even_chunks_cover_the_poses_in_as_many_chunks_of_nearly_one_size() -> None:
    from upspu_pin.batch.pipeline import chunk_bounds, even_bounds

    rng = np.random.default_rng(8)
    for count, step in [(0, 5), (1, 5), (5, 5), (6, 5), (20000, 16384)] + [
            (int(rng.integers(0, 10**6)), int(rng.integers(1, 40000))) for _ in range(200)]:
        bounds = even_bounds(count, step)
        assert len(bounds) == len(chunk_bounds(count, step)), (count, step)
        assert [start for start, _ in bounds] == [0, *(stop for _, stop in bounds[:-1])][:len(bounds)]
        assert (bounds[-1][1] if bounds else 0) == count
        sizes = [stop - start for start, stop in bounds]
        assert not sizes or (max(sizes) - min(sizes) <= 1 and min(sizes) > 0 and max(sizes) <= step)
    assert even_bounds(20000, 16384) == [(0, 10000), (10000, 20000)]


def test_progress_is_reported_per_chunk(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    q = np.tile(up.VARIANTS["3ups_pu"].home, (250, 1))
    calls: list[tuple[int, int]] = []
    sweep(robot, q, kernel="numpy", chunk_size=100, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(100, 250), (200, 250), (250, 250)]


@pytest.mark.slow
def test_working_memory_is_bounded(robots: dict[str, up.Robot]) -> None:
    robot = robots["6ups_ppps"]
    home = up.VARIANTS["6ups_ppps"].home
    excess = []
    for count in (20_000, 60_000):
        q = random_poses(robot, home, np.random.default_rng(6), count)
        tracemalloc.start()
        # One thread: the peak is then one chunk's temporaries, not however many chunks the
        # scheduler happened to run at once (with 2 threads a loaded CI machine gave 63 MB and 119 MB).
        result = sweep(robot, q, kernel="numpy", full=True, workers=1)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        kept = sum(a.nbytes for a in result.as_arrays().values()) + 2 * result.sigma_min.nbytes
        excess.append(peak - kept)
    assert max(excess) < 200e6, excess
    assert excess[1] < 1.5 * excess[0] + 20e6, excess  # does not grow with N


@pytest.mark.parametrize("kernel", KERNELS)
def test_large_angles_outside_the_limits_are_computed_right(
    robots: dict[str, up.Robot], kernel: str
) -> None:
    # The numba kernel's own sin/cos: Cody-Waite reduction, libm beyond 1e5 rad.
    robot = robots["4ups_ps"]
    home = np.array(up.VARIANTS["4ups_ps"].home)
    turns = np.array([0.0, 2 * np.pi, -6 * np.pi, 2e3 * np.pi, 2e5 * np.pi])
    q = np.tile(home, (len(turns), 1))
    q[:, 3] += turns  # rz: the same pose up to rounding of the angle
    result = sweep(robot, q, kernel=kernel, limits=False)
    assert result.outside_joint_limits[1:].all() and result.valid.all()
    for key in ("kcm_C_diag", "tsm_C_trace", "sigma_min"):
        values = getattr(result, key)
        np.testing.assert_allclose(values, np.broadcast_to(values[0], values.shape), rtol=1e-9)


def test_auto_falls_back_to_numpy_without_numba(
    robots: dict[str, up.Robot], monkeypatch: pytest.MonkeyPatch
) -> None:
    import sys

    from upspu_pin.batch import kernels

    monkeypatch.setitem(sys.modules, "numba", None)  # import numba -> ImportError
    monkeypatch.delitem(sys.modules, "upspu_pin.batch.kernel_numba", raising=False)
    # The package, not up.sweep (the function that shadows it once exported).
    monkeypatch.delattr(sys.modules["upspu_pin.batch"], "kernel_numba", raising=False)
    assert not kernels.numba_available()
    robot = robots["3ups_pu"]
    q = np.array([up.VARIANTS["3ups_pu"].home])
    assert sweep(robot, q).kernel == "numpy"
    with pytest.raises(up.UpspuError, match=r"upspu-pin\[fast\]") as info:
        sweep(robot, q, kernel="numba")
    assert isinstance(info.value, ImportError)


# ---------------------------------------------------------------- every core


@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_workers_give_the_same_results_bit_for_bit(name: str, kernel: str) -> None:
    robot = up.load(name, u_limit=35.0)
    rng = np.random.default_rng(11)
    q = full_range_poses(robot, rng, 700)
    k = rng.uniform(800, 1200, robot.m)  # one k per leg: the scaled SVDs too
    one = sweep(robot, q, kernel=kernel, full=True, k=k, chunk_size=64, workers=1).as_arrays()
    assert one["valid"].any() and not one["valid"].all()
    for workers in (2, 3):
        many = sweep(robot, q, kernel=kernel, full=True, k=k, chunk_size=64,
                     workers=workers).as_arrays()
        for key in one:
            np.testing.assert_array_equal(one[key], many[key], err_msg=f"{key}, {workers} workers")


def test_workers_run_chunks_on_several_threads_and_report_progress_in_order(
    robots: dict[str, up.Robot], monkeypatch: pytest.MonkeyPatch
) -> None:
    import threading
    import time

    from upspu_pin.batch.pipeline import Pipeline

    robot = robots["3ups_pu"]
    q = random_poses(robot, up.VARIANTS["3ups_pu"].home, np.random.default_rng(3), 1000)
    threads: set[int] = set()
    fill = Pipeline.fill
    ref = sweep(robot, q, kernel="numpy", chunk_size=100, workers=1).as_arrays()

    started: list[int] = []

    def slow_fill(self: Pipeline, qc: np.ndarray, *args: object) -> None:
        threads.add(threading.get_ident())
        started.append(1)
        if len(started) == 1:
            time.sleep(0.2)  # the first chunk finishes after later ones
        fill(self, qc, *args)  # type: ignore[arg-type]

    monkeypatch.setattr(Pipeline, "fill", slow_fill)
    calls: list[tuple[int, int]] = []
    result = sweep(robot, q, kernel="numpy", chunk_size=100, workers=3,
                   progress=lambda d, t: calls.append((d, t)))
    assert calls == [(stop, 1000) for stop in range(100, 1001, 100)]
    assert len(threads) > 1 and threading.get_ident() not in threads
    for key, value in result.as_arrays().items():
        np.testing.assert_array_equal(value, ref[key], err_msg=key)


def test_workers_default_to_every_core_and_are_checked(
    robots: dict[str, up.Robot], monkeypatch: pytest.MonkeyPatch
) -> None:
    from upspu_pin.batch import pipeline

    monkeypatch.setattr(pipeline.os, "cpu_count", lambda: 7)
    assert pipeline.resolve_workers(None) == 7
    assert pipeline.resolve_workers(2) == 2
    robot = robots["3ups_pu"]
    q = np.array([up.VARIANTS["3ups_pu"].home])
    for bad in (0, -1, 1.5, True):
        with pytest.raises(up.ParameterError, match="workers"):
            sweep(robot, q, workers=bad)  # type: ignore[arg-type]


# ---------------------------------------------------------------- no silent stall


@pytest.mark.parametrize("poses", [
    [[0.66, 0.17, 0j]],
    np.array([[0.66, 0.17, 0.0]], dtype=complex),
    [[0.66, True, 0.0]],
    [np.array([0.66, 0.1, 0.0]), np.array([True, False, False])],
    np.zeros((2, 3), dtype=bool),
    np.ma.masked_array(np.zeros((1, 3))),
    [["0.66", "0", "0"]],
], ids=["complex-list", "complex-array", "bool-in-list", "bool-row-array", "bool-array", "masked",
        "strings"])
def test_poses_that_are_not_real_numbers_are_refused_not_converted(
    robots: dict[str, up.Robot], poses: object
) -> None:
    with pytest.raises(up.ConfigurationError, match="real numbers") as err:
        sweep(robots["3ups_pu"], poses, kernel="numpy")  # type: ignore[arg-type]
    assert err.value.expected.startswith("an (N, 3) array")


def test_integer_and_float32_poses_are_real_numbers(robots: dict[str, up.Robot]) -> None:
    home = np.array(up.VARIANTS["3ups_pu"].home)
    ref = sweep(robots["3ups_pu"], home[None], kernel="numpy")
    got = sweep(robots["3ups_pu"], [list(home)], kernel="numpy")
    assert np.array_equal(ref.tsm_C_diag, got.tsm_C_diag)
    assert sweep(robots["3ups_pu"], np.array([[1, 0, 0]]), kernel="numpy", limits=False).q.dtype == float


def test_auto_picks_by_size_and_numba_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    from upspu_pin.batch import kernels

    monkeypatch.setattr(kernels, "numba_available", lambda: True)
    for state in ("loaded", "cached", "compile"):
        # What this process happens to have compiled or loaded must not change the choice.
        monkeypatch.setattr(kernels, "numba_state", lambda geom=None, state=state: state)
        assert kernels.auto_kernel(1) == "numpy"
        assert kernels.auto_kernel(kernels.AUTO_NUMBA_FROM - 1) == "numpy"
        assert kernels.auto_kernel(kernels.AUTO_NUMBA_FROM) == "numba"
        assert kernels.auto_kernel(None) == "numba"
    monkeypatch.setattr(kernels, "numba_available", lambda: False)
    assert kernels.auto_kernel(10**9) == "numpy"
    assert kernels.auto_kernel(None) == "numpy"


@pytest.mark.slow
@pytest.mark.skipif(_NO_NUMBA, reason="no numba")
def test_the_default_kernel_gives_the_same_bits_before_and_after_numba_is_loaded() -> None:
    import subprocess
    import sys

    # Issue 23 item 4: the same call returned other bits once numba's kernel had been loaded
    # (in the background, or by an explicit kernel="numba" sweep) in the same process.
    code = (
        "import numpy as np, upspu_pin as up\n"
        "from upspu_pin.batch import kernels, sweep\n"
        "from upspu_pin.batch.geometry import kernel_geometry\n"
        "r = up.load('3ups_pu'); g = kernel_geometry(r.geometry)\n"
        "q = np.array(up.VARIANTS['3ups_pu'].home) + np.random.default_rng(3).uniform(\n"
        "    -0.1, 0.1, (500, 3))\n"
        "before = sweep(r, q)\n"
        "sweep(r, q[:3], kernel='numba')\n"
        "assert kernels.numba_state(g) == 'loaded'\n"
        "after = sweep(r, q)\n"
        "for name, a in before.as_arrays().items():\n"
        "    b = after.as_arrays()[name]\n"
        "    assert np.array_equal(a, b, equal_nan=True), name\n"
        "wi = [up.workspace_indices(r, q[:50]).mean for _ in range(2)]\n"
        "assert wi[0] == wi[1], wi\n"
        "print(before.kernel, after.kernel)\n"
    )
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=False, timeout=600)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["numpy", "numpy"]


@pytest.mark.skipif(_NO_NUMBA, reason="no numba")
def test_the_compile_is_announced_once_through_notify(
    robots: dict[str, up.Robot], monkeypatch: pytest.MonkeyPatch
) -> None:
    from upspu_pin.batch import kernel_numba, kernel_numpy, kernels

    # No numba compile here: the "numba" kernel is the numpy one in disguise.
    monkeypatch.setattr(kernel_numba, "evaluate", kernel_numpy.evaluate)
    robot = robots["3ups_pu"]
    q = np.tile(up.VARIANTS["3ups_pu"].home, (101, 1))
    said: list[str] = []
    monkeypatch.setattr(kernels, "numba_state", lambda geom=None, *, full=False: "compile")
    assert sweep(robot, q, notify=said.append).kernel == "numpy"  # auto: below the crossover
    assert said == []
    assert sweep(robot, q, kernel="numba", notify=said.append).kernel == "numba"
    assert said == [kernels.COMPILE_MESSAGE]
    monkeypatch.setattr(kernels, "numba_state", lambda geom=None, *, full=False: "cached")
    sweep(robot, q, kernel="numba", notify=said.append)
    assert said == [kernels.COMPILE_MESSAGE]
    # Full matrices: a kernel of its own, compiled on its own (and said so).
    asked: list[bool] = []

    def state(geom: object = None, *, full: bool = False) -> str:
        asked.append(full)
        return "compile" if full else "cached"

    monkeypatch.setattr(kernels, "numba_state", state)
    sweep(robot, q, kernel="numba", notify=said.append)
    sweep(robot, q, kernel="numba", full=True, notify=said.append)
    assert asked == [False, True] and said == [kernels.COMPILE_MESSAGE] * 2


@pytest.mark.slow
@pytest.mark.skipif(_NO_NUMBA, reason="no numba")
def test_a_small_sweep_with_an_empty_cache_does_not_compile(tmp_path: object) -> None:
    import subprocess
    import sys

    code = (
        "import numpy as np, upspu_pin as up\n"
        "from upspu_pin.batch import kernels, kernel_numba, sweep\n"
        "from upspu_pin.batch.geometry import kernel_geometry\n"
        "g = kernel_geometry(up.load('3ups_pu').geometry)\n"
        "assert kernels.numba_state(g) == 'compile', kernels.numba_state(g)\n"
        "r = sweep(up.load('3ups_pu'), np.tile(up.VARIANTS['3ups_pu'].home, (101, 1)),\n"
        "          notify=print)\n"
        "print(r.kernel, len(kernel_numba.module_for(g).kernel.signatures))\n"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=False, timeout=120)
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["numpy", "0"]


@pytest.mark.parametrize(("n", "m"), [(3, 3), (6, 6), (4, 6)])
def test_the_numpy_jacobi_svd_of_a_pose_does_not_depend_on_its_stack(n: int, m: int) -> None:
    """Small stacks rotate J's columns and V's rows in one array, large ones apart: the same bits.

    A pose's singular values and vectors are those of the stack it was computed in, whatever
    its size (a chunk of a sweep, one pose, or more than ``JACOBI_FUSED_POSES``), and they are
    the singular values to rounding.
    """
    from upspu_pin.batch.kernel_numpy import JACOBI_FUSED_POSES, jacobi_svd

    rng = np.random.default_rng(n * 10 + m)
    count = JACOBI_FUSED_POSES + 700
    A = rng.normal(size=(n, m, count))
    A[-1, :, ::5] = A[0, :, ::5] * (1 + 1e-9)  # nearly dependent columns: many sweeps
    sigma, V = jacobi_svd(A)  # the stack apart; each part below in one array
    for start, stop in ((0, 1), (3, 4), (0, 500), (500, JACOBI_FUSED_POSES + 500), (count - 7, count)):
        part_sigma, part_V = jacobi_svd(A[:, :, start:stop])
        np.testing.assert_array_equal(part_sigma, sigma[:, start:stop])
        np.testing.assert_array_equal(part_V, V[:, :, start:stop])
    reference = np.linalg.svd(A.transpose(2, 1, 0), compute_uv=False)  # (count, n), descending
    np.testing.assert_allclose(np.sort(sigma, axis=0)[::-1].T, reference, rtol=1e-10, atol=1e-14)
