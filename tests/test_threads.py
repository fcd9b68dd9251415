"""Every per-pose public function, called from many threads on one Robot, gives the serial answer bit for bit.

Each case runs the same poses serially, then from THREADS threads at once
(started together by a barrier, with a tiny interpreter switch interval so
that the threads interleave inside the calls), and compares every array of
every result, and every error's message, exactly. Sharing a Pinocchio data or
a scratch vector between calls makes such a run differ (the previous core
did, on 113 to 447 of the poses).
"""

from __future__ import annotations

import dataclasses
import sys
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import upspu_pin as up

THREADS = 4
POSES = 500
_FORCE = (5.0, -3.0, -40.0)


def _flatten(value: object) -> Iterator[object]:
    """Every leaf of a result: arrays, numbers, strings, in a fixed order."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            yield f.name
            yield from _flatten(getattr(value, f.name))
    elif isinstance(value, (tuple, list)):
        for item in value:
            yield from _flatten(item)
    elif isinstance(value, dict):
        for key in sorted(value):
            yield key
            yield from _flatten(value[key])
    elif isinstance(value, np.ndarray):
        yield value.tobytes()
        yield value.shape
    else:
        yield repr(value)


def _outcome(fn: Callable[[np.ndarray], object], q: np.ndarray) -> tuple[object, ...]:
    try:
        return ("ok", *_flatten(fn(q)))
    except up.UpspuError as exc:
        return ("error", type(exc).__name__, str(exc))


def _threaded(fn: Callable[[np.ndarray], object], poses: np.ndarray) -> list[tuple[object, ...]]:
    barrier = threading.Barrier(THREADS)
    chunks = np.array_split(np.arange(len(poses)), THREADS)
    out: list[tuple[object, ...]] = [()] * len(poses)

    def work(indices: np.ndarray) -> None:
        barrier.wait()
        for i in indices.tolist():
            out[i] = _outcome(fn, poses[i])

    old = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        with ThreadPoolExecutor(THREADS) as pool:
            for future in [pool.submit(work, c) for c in chunks]:
                future.result()
    finally:
        sys.setswitchinterval(old)
    return out


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


def _poses(robot: up.Robot, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    home = np.array(up.VARIANTS["3ups_pu"].home)
    return home + rng.uniform(-1, 1, (count, robot.n)) * np.array([0.25, 0.35, 0.35])


CASES: dict[str, tuple[Callable[[up.Robot], Callable[[np.ndarray], object]], int]] = {
    "stiffness_models": (lambda r: lambda q: up.stiffness_models(r, q, k=[900.0, 1000.0, 1100.0]), POSES),
    "traditional_stiffness": (lambda r: lambda q: up.traditional_stiffness(r, q), POSES),
    "kinetostatic_compliance": (lambda r: lambda q: up.kinetostatic_compliance(r, q), POSES),
    "dexterous_stiffness": (lambda r: lambda q: up.dexterous_stiffness(r, q), POSES),
    "parallel_jacobians": (lambda r: lambda q: up.parallel_jacobians(r, q), POSES),
    "platform_jacobian": (lambda r: lambda q: up.platform_jacobian(r, q), POSES),
    "constraint_jacobian": (lambda r: lambda q: up.constraint_jacobian(r, q), POSES),
    "inverse_kinematics": (lambda r: lambda q: up.inverse_kinematics(r, q), POSES),
    "closure_residuals": (lambda r: lambda q: up.closure_residuals(r, up.inverse_kinematics(r, q).q), POSES),
    "forward_kinematics": (
        lambda r: lambda q: up.forward_kinematics(
            r, up.inverse_kinematics(r, q).leg_lengths, guess=np.array(up.VARIANTS["3ups_pu"].home)
        ),
        POSES,
    ),
    "kinetostatic_stiffness": (lambda r: lambda q: up.kinetostatic_stiffness(r, q), POSES),
    "virtual_joint_stiffness": (
        lambda r: lambda q: up.virtual_joint_stiffness(r, q, links=up.LinkStiffness(E=70e9)), POSES
    ),
    "congruence_stiffness": (lambda r: lambda q: up.congruence_stiffness(r, q, force=_FORCE), POSES),
    "loaded_equilibrium": (lambda r: lambda q: up.loaded_equilibrium(r, q, force=_FORCE), POSES),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(CASES))
def test_threads_give_the_serial_answer_bit_for_bit(robot: up.Robot, name: str) -> None:
    make, count = CASES[name]
    fn = make(robot)
    poses = _poses(robot, count, seed=sorted(CASES).index(name))
    serial = [_outcome(fn, q) for q in poses]
    kinds = {o[0] for o in serial}
    assert "ok" in kinds, "no pose succeeded: the comparison would prove nothing"
    threaded = _threaded(fn, poses)
    differing = [i for i, (a, b) in enumerate(zip(serial, threaded)) if a != b]
    assert not differing, f"{len(differing)} of {count} poses differ under {THREADS} threads"


def test_a_nested_call_gets_its_own_scratch(robot: up.Robot) -> None:
    with robot.scratch() as outer, robot.scratch() as inner:
        assert outer is not inner
        assert outer.data is not inner.data
    with robot.scratch() as again:
        assert again in (outer, inner)  # reused, not created anew


def test_threads_get_their_own_scratch(robot: up.Robot) -> None:
    seen: list[int] = []
    barrier = threading.Barrier(THREADS)

    def grab() -> None:
        with robot.scratch() as ws:
            barrier.wait()
            seen.append(id(ws.data))
            barrier.wait()

    threads = [threading.Thread(target=grab) for _ in range(THREADS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(set(seen)) == THREADS


def test_a_robots_chains_are_built_once_on_first_use_whichever_threads_ask(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``Robot.chain``: built by the first call (not at load), once, while 8 threads ask at once."""
    import time

    from upspu_pin.description import robot as robot_module

    built: list[bool] = []
    real = robot_module.build_chain

    def slow(*args: object, compliant: bool, **kwargs: object) -> object:
        built.append(compliant)
        time.sleep(0.05)  # a wide window for a second build
        return real(*args, compliant=compliant, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(robot_module, "build_chain", slow)
    robot = up.load("3ups_pu").with_model(up.load("3ups_pu").model)  # a new robot, whatever load caches
    assert built == []  # nothing built when the robot is
    start = threading.Barrier(8)

    def ask(i: int) -> object:
        start.wait()
        return robot.chain(compliant=bool(i % 2))

    with ThreadPoolExecutor(8) as pool:
        got = list(pool.map(ask, range(8)))
    assert sorted(built) == [False, True]
    assert all(c is got[0] for c in got[0::2]) and all(c is got[1] for c in got[1::2])
    assert got[0] is not got[1] and robot.chain() is got[0] and robot.chain(compliant=True) is got[1]
    assert got[1].virtual.size > 0 and got[0].virtual.size == 0
