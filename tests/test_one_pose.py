"""The per-pose fast paths are the rule they stand for, on every pose.

The single-pose route takes shortcuts for speed: the quick test of
:func:`upspu_pin.kinematics.validity.check_pose` compares Python floats, the
rank rule is evaluated on Python floats, scratch spaces are lent from a free list
of leases, the result classes fill their fields directly, and the definition
of J_rigid takes its cross products without ``np.cross``. Each is checked
here against what it replaces: the array rule (``outside`` over the stacked
bounds, ``pose_masks``), ``singular`` on arrays, the pool's contract (own
scratch space per nested call and per thread), the dataclass fields, and
``np.cross``.
"""

from __future__ import annotations

import dataclasses
import inspect
import threading
from collections import Counter
from collections.abc import Iterator

import numpy as np
import pytest

import upspu_pin as up
from conftest import VARIANT_NAMES
from test_validity import leg_vectors_at, tilted, u_robot
from upspu_pin.description.geometry import RobotGeometry, cross_first, cross_rows, readonly
from upspu_pin.description.scratch import ScratchPool
from upspu_pin.kinematics.validity import (
    SINGULAR_RTOL,
    _any_near_a_bound,
    check_pose,
    check_regular,
    outside,
    pose_masks,
    singular,
)


def robots_for_the_rule() -> Iterator[up.Robot]:
    """Every variant with narrow U limits, and two with their U frames turned (no common U axis)."""
    for i, name in enumerate(VARIANT_NAMES):
        yield u_robot(name, 40 + i, u_limit=25.0)
    yield tilted(u_robot("4ups_ps", 50, u_limit=25.0), "shared", 1)
    yield tilted(u_robot("6ups_ppps", 51, u_limit=25.0), "per_leg", 2)


def poses_near_every_bound(robot: up.Robot, rng: np.random.Generator, count: int) -> tuple[np.ndarray, ...]:
    """(q, lengths, leg vectors): q and U angles near and beyond their limits, lengths across the strokes.

    Most poses break at most one part, so that each part (and each leg) is
    often the only one to decide.
    """
    geom = robot.geometry
    span = geom.upper - geom.lower
    q = geom.lower + span * rng.uniform(0.02, 0.98, (count, robot.n))
    beyond = rng.uniform(0, 1, q.shape) < 0.03
    q[beyond] = (geom.lower + span * rng.choice([-0.01, 1.01], q.shape))[beyond]
    # U angles mostly inside the 25 degree limits, a few legs just beyond.
    shape = (count, robot.m, 1)
    beyond_u = rng.uniform(0, 1, shape) < 0.1
    scale = np.where(beyond_u, rng.uniform(1.05, 1.4, shape), rng.uniform(0.2, 0.95, shape))
    angles = rng.uniform(-1, 1, (count, robot.m, 2)) * scale * np.radians(25.0)
    d = leg_vectors_at(robot, angles)
    unit = d / np.linalg.norm(d, axis=-1, keepdims=True)
    stroke = geom.length_upper - geom.length_lower
    t = np.where(rng.uniform(0, 1, (count, robot.m)) < 0.04, rng.choice([-0.01, 1.01], (count, robot.m)),
                 rng.uniform(0.02, 0.98, (count, robot.m)))
    lengths = geom.length_lower + stroke * t
    d = unit * lengths[..., None]
    lengths = np.linalg.norm(d, axis=-1)  # the norms of these vectors, as the route computes them
    q[rng.uniform(0, 1, q.shape) < 0.005] = np.nan
    lengths[rng.uniform(0, 1, lengths.shape) < 0.005] = np.nan
    return q, lengths, d


def stacked(geom: RobotGeometry, q: np.ndarray, lengths: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The values the quick test compares with ``[pose_lower, pose_upper]``, computed with arrays."""
    cosine = (geom.u_zero_directions * d).sum(axis=1) / lengths
    return np.concatenate((q, lengths, cosine))


def array_rule(geom: RobotGeometry, values: np.ndarray) -> bool:
    return bool(outside(values, geom.pose_lower, geom.pose_upper).any())


@pytest.mark.slow
def test_the_quick_test_is_the_array_rule_on_every_pose() -> None:
    rng = np.random.default_rng(9)
    seen: Counter[str] = Counter()
    for robot in robots_for_the_rule():
        geom = robot.geometry
        q, lengths, d = poses_near_every_bound(robot, rng, 150)
        for i in range(len(q)):
            values = stacked(geom, q[i], lengths[i], d[i])
            expected = array_rule(geom, values)
            assert _any_near_a_bound(geom, q[i], lengths[i], d[i]) == expected, (robot.name, i)
            seen[f"near={expected}"] += 1
            if np.isnan(values).any():
                continue
            # On a bound exactly (inside: limits are inclusive) and one float beyond it, for one value.
            j = int(rng.integers(len(values)))
            side = "pose_lower" if rng.uniform() < 0.5 else "pose_upper"
            if side == "pose_upper" and not np.isfinite(geom.pose_upper[j]):
                side = "pose_lower"
            away = -np.inf if side == "pose_lower" else np.inf
            for bound, kind in ((values[j], "on"), (np.nextafter(values[j], -away), "beyond")):
                edited = getattr(geom, side).copy()
                edited[j] = bound
                moved = dataclasses.replace(geom, **{side: readonly(edited)})
                expected = array_rule(moved, values)
                assert _any_near_a_bound(moved, q[i], lengths[i], d[i]) == expected, (robot.name, i, j, kind)
                assert expected or kind == "on"
                seen[f"{kind} {'cone' if j >= robot.n + robot.m else 'limit'}"] += 1
    assert seen["near=True"] > 100 and seen["near=False"] > 100, seen
    assert min(seen[k] for k in ("on cone", "beyond cone", "on limit", "beyond limit")) > 50, seen


def test_a_zero_length_leg_is_looked_at_closer_not_divided_by() -> None:
    robot = u_robot("3ups_pu", 60)
    geom = robot.geometry
    lower = geom.pose_lower.copy()
    lower[robot.n : robot.n + robot.m] = 0.0  # strokes that reach zero
    reaching = dataclasses.replace(geom, pose_lower=readonly(lower))
    q = np.array(up.VARIANTS["3ups_pu"].home)
    d = np.array([[0.0, 0.0, 0.3]] * robot.m)
    lengths = np.array([0.3] * robot.m)
    assert not _any_near_a_bound(reaching, q, lengths, d)
    d[1], lengths[1] = 0.0, 0.0
    assert _any_near_a_bound(reaching, q, lengths, d)


def _first_failing_part(robot: up.Robot, q: np.ndarray, lengths: np.ndarray, d: np.ndarray) -> str:
    try:
        check_pose(robot, q, lengths=lengths, leg_vectors=d)
    except up.JointLimitError:
        return "joint"
    except up.UnreachablePoseError as exc:
        return "stroke" if exc.quantity.startswith("length") else "u"
    return "valid"


@pytest.mark.slow
def test_check_pose_is_pose_masks_on_every_pose() -> None:
    rng = np.random.default_rng(10)
    seen: Counter[str] = Counter()
    last_leg_alone = 0
    for robot in robots_for_the_rule():
        geom = robot.geometry
        q, lengths, d = poses_near_every_bound(robot, rng, 150)
        ones = np.ones(len(q))
        masks = pose_masks(geom, q, lengths, d, ones, ones)
        for i in range(len(q)):
            if masks.outside_joint_limits[i]:
                expected = "joint"
            elif masks.outside_strokes[i]:
                expected = "stroke"
            elif masks.outside_u_limits[i]:
                expected = "u"
                u_bad = masks_for_one(geom, q[i], lengths[i], d[i])
                last_leg_alone += int(u_bad[-1] and not u_bad[:-1].any())
            else:
                expected = "valid"
            assert _first_failing_part(robot, q[i], lengths[i], d[i]) == expected, (robot.name, i)
            seen[expected] += 1
    for part in ("joint", "stroke", "u", "valid"):
        assert seen[part] >= 40, seen
    assert last_leg_alone >= 5, last_leg_alone  # a skipped last leg would be seen


def masks_for_one(geom: RobotGeometry, q: np.ndarray, lengths: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(m,) which legs' U cannot reach, by the batch rule on a batch of one."""
    from upspu_pin.kinematics.validity import u_limit_violations

    out: np.ndarray = u_limit_violations(geom, d[None], lengths[None])[0]
    return out


def test_the_rank_rule_on_floats_is_the_rank_rule_on_arrays() -> None:
    rng = np.random.default_rng(3)
    smax = rng.uniform(1e-3, 1e3, 300)
    smin = smax * rng.choice([1e-7, 1e-6, 1e-5, 0.5], 300)
    # Zero, NaN and infinities: NaN is singular, sigma_min = inf > anything finite.
    smax = np.concatenate([smax, [1.0, 1.0, 2.0, np.nan, 1.0, np.inf, 0.0, 1.0]])
    smin = np.concatenate([smin, [0.0, np.nan, np.inf, 1.0, SINGULAR_RTOL, 1.0, 0.0, -1.0]])
    on = SINGULAR_RTOL * smax[:40]
    smin[:20] = on[:20]  # on the rule's bound: singular
    smin[20:40] = np.nextafter(on[20:40], np.inf)  # one float above it: regular
    arrays = singular(smin, smax)
    assert isinstance(arrays, np.ndarray) and arrays.dtype == bool
    assert arrays[:20].all() and not arrays[20:40].any()
    outcomes: Counter[str] = Counter()
    for a, b, expected in zip(smin.tolist(), smax.tolist(), arrays.tolist()):
        got = singular(a, b)
        assert type(got) is bool and got == expected, (a, b)
        try:
            check_regular(np.array([b, a]))
            outcomes["regular"] += 1
            assert not expected, (a, b)
        except up.SingularConfigurationError:
            outcomes["singular"] += 1
            assert expected, (a, b)
    assert outcomes["regular"] > 50 and outcomes["singular"] > 50, outcomes


# ---------------------------------------------------------------- scratch spaces


def test_a_lease_lends_its_scratch_to_one_with_block() -> None:
    made: list[object] = []

    def make() -> object:
        made.append(object())
        return made[-1]

    pool: ScratchPool[object] = ScratchPool(make)
    with pool.acquire() as a, pool.acquire() as b:
        with pool.acquire() as c:
            assert len({id(a), id(b), id(c)}) == 3  # nested: each its own
        with pool.acquire() as again:
            assert again is c  # the inner one came back and is reused
    with pytest.raises(ZeroDivisionError), pool.acquire() as x:
        raise ZeroDivisionError
    with pool.acquire() as y, pool.acquire() as z, pool.acquire() as w:
        assert {id(y), id(z), id(w)} == {id(a), id(b), id(c)}  # an error gives its scratch back too
        assert x in (y, z, w)
    assert len(made) == 3
    lease = pool.acquire()
    with lease:
        pass
    with pytest.raises(RuntimeError), lease:  # a lease is for one with block
        pass
    held = pool.acquire()
    with held as first, pytest.raises(RuntimeError), held:  # and is not entered twice
        pass
    del first


def test_interleaved_leases_in_one_thread_stay_apart() -> None:
    """A generator that holds a scratch space across a yield, around the caller's own leases."""
    pool: ScratchPool[list[int]] = ScratchPool(list)

    def holder() -> Iterator[list[int]]:
        with pool.acquire() as mine:
            yield mine
            yield mine

    gen = holder()
    held = next(gen)
    with pool.acquire() as caller:
        assert caller is not held
        next(gen)
        with pytest.raises(StopIteration):
            next(gen)  # the generator's block exits while the caller's is open
        with pool.acquire() as third:
            assert third is held and third is not caller  # only the generator's came back


def test_threads_never_share_a_lease() -> None:
    pool: ScratchPool[list[int]] = ScratchPool(list)
    barrier = threading.Barrier(4)
    seen: list[set[int]] = []

    def work() -> None:
        ids: set[int] = set()
        barrier.wait()
        for _ in range(2000):
            with pool.acquire() as a, pool.acquire() as b:
                assert a is not b
                a.append(1)
                b.append(1)
                ids.update((id(a), id(b)))
        seen.append(ids)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(seen) == 4 and all(len(s) == 2 for s in seen)
    assert len(set().union(*seen)) == 8


# ---------------------------------------------------------------- results


@pytest.mark.parametrize("cls", [up.JointStiffness, up.CartesianCompliance, up.StiffnessModels])
def test_the_result_classes_init_is_their_fields(cls: type) -> None:
    fields = dataclasses.fields(cls)
    params = list(inspect.signature(cls).parameters.values())  # those of __init__, self left out
    assert [p.name for p in params] == [f.name for f in fields]
    assert [p.default for p in params] == [
        inspect.Parameter.empty if f.default is dataclasses.MISSING else f.default for f in fields
    ]
    values = [object() for _ in fields]
    obj = cls(*values)
    assert [getattr(obj, f.name) for f in fields] == values  # each field gets its own argument
    assert cls(**{f.name: v for f, v in zip(fields, values)}) == obj
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, fields[0].name, 1)
    other = object()
    replaced = dataclasses.replace(obj, **{fields[-1].name: other})
    assert getattr(replaced, fields[-1].name) is other and getattr(replaced, fields[0].name) is values[0]


# ---------------------------------------------------------------- the definition's cross products


def test_cross_rows_is_np_cross_bit_for_bit() -> None:
    rng = np.random.default_rng(4)
    for rows in (1, 3, 6, 24):
        for _ in range(50):
            a = rng.normal(size=(rows, 3)) * 10.0 ** rng.integers(-12, 12, (rows, 3))
            b = rng.normal(size=(rows, 3)) * 10.0 ** rng.integers(-12, 12, (rows, 3))
            np.testing.assert_array_equal(cross_rows(a, b), np.cross(a, b))
    odd = np.array([[np.nan, 1.0, 2.0], [np.inf, 0.0, 1.0], [1e308, 1e308, -1e308]])
    with np.errstate(all="ignore"):  # overflow and inf - inf, alike in both
        np.testing.assert_array_equal(cross_rows(odd, odd[::-1]), np.cross(odd, odd[::-1]))


def test_cross_first_is_np_cross_along_the_first_axis_bit_for_bit() -> None:
    """``cross_first``: ``np.cross(a, b, axis=0)`` on the numpy kernel's shapes, broadcasts included."""
    rng = np.random.default_rng(5)
    for shape_a, shape_b in (((3,), (3,)), ((3, 7), (3, 7)), ((3, 1), (3, 7)), ((3, 4, 7), (3, 4, 7))):
        for _ in range(50):
            a = rng.normal(size=shape_a) * 10.0 ** rng.integers(-12, 12, shape_a)
            b = rng.normal(size=shape_b) * 10.0 ** rng.integers(-12, 12, shape_b)
            got, want = cross_first(a, b), np.cross(a, b, axis=0)
            assert got.shape == want.shape
            np.testing.assert_array_equal(got, want)


def test_contract_is_np_tensordot_bit_for_bit() -> None:
    """``contract``: the numbers of ``np.tensordot(w, T, axes=1)`` on C- and F-ordered slices alike."""
    from upspu_pin.mechanics.small_linalg import contract

    rng = np.random.default_rng(12)
    for _ in range(300):
        k = int(rng.integers(1, 9))
        rest = tuple(int(v) for v in rng.integers(1, 8, int(rng.integers(0, 3))))
        w = rng.normal(size=k) * 10.0 ** rng.integers(-8, 8, k)
        T = rng.normal(size=(k + 2, *rest)) * 10.0 ** rng.integers(-8, 8, (k + 2, *rest))
        T = np.asfortranarray(T)[:k] if rng.integers(2) else T[1:k + 1]  # the Hessians' F-ordered slices too
        got, want = contract(w, T), np.tensordot(w, T, axes=1)
        assert got.shape == want.shape == rest
        np.testing.assert_array_equal(got, want)
    with pytest.raises(ValueError, match=r"weights \(3,\) and stack \(2, 4\)"):
        contract(np.ones(3), np.ones((2, 4)))
