"""Shared fixtures: loaded variants, random poses near each variant's home."""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import upspu_pin as up

VARIANT_NAMES = tuple(up.VARIANTS)


TESTS = Path(__file__).resolve().parent


#: Test files that never run a numba kernel, here or in a subprocess (checked by wrapping the
#: kernels' entry points, and by reading what their subprocesses run: the wheel's venv has no numba,
#: the notebooks and the browsers' pages sweep a few hundred poses at most, which the numpy kernel
#: takes). In a run of the whole suite they start while the warmup compiles; the others wait for it.
WARMUP_FREE = frozenset({
    "test_calibration.py", "test_cluster.py", "test_compensation.py", "test_compensation_viewer.py",
    "test_design_front.py", "test_design_front_accuracy.py", "test_dynamics_hardening.py",
    "test_hardening_hybrid.py", "test_notebooks.py", "test_properties.py", "test_viewer_browser.py",
    "test_viewer_hybrid.py", "test_viewer_hybrid_browser.py", "test_viewer_viewer.py", "test_wheel.py",
    "test_xarray.py",
})
#: How long a test waits for the warmup before it goes on without it (and compiles what it needs) [s].
WARMUP_WAIT = 1800.0


def pytest_configure(config: pytest.Config) -> None:
    """Compile the variants' numba kernels once per run of the whole suite, beside the first tests.

    In a run of the whole suite (no paths or just ``tests``, the slow tier included) the
    controlling process -- not each pytest-xdist worker -- starts ``upspu-pin warmup``, which
    compiles both kernels of every variant into numba's cache, one structure a core, where every
    test then loads them: without it, the tests and the README's ``upspu-pin warmup`` block
    compiled the same kernels two or three times, on both workers at once. The warmup runs beside
    the tests of :data:`WARMUP_FREE`; any other test waits until it has ended
    (:func:`pytest_runtest_setup`), so no kernel is compiled twice. With two workers on two
    cores, the first worker starts with the slow warmup-free tests (see
    :func:`pytest_collection_modifyitems`) and the second waits: the warmup's two processes and
    the first worker share the cores, and none idles while the warmup's last structure compiles
    alone. Tests of a cold compile use caches of their own (``NUMBA_CACHE_DIR``/
    ``UPSPU_KERNEL_DIR`` in ``tmp_path``). ``UPSPU_TEST_WARMUP=0`` turns it off. What the warmup
    printed is kept in a file named by ``UPSPU_TEST_WARMUP_LOG``, and ``UPSPU_TEST_WARMUP_DONE``
    names the file written when it has ended (the workers inherit both):
    ``tests/test_warmup.py`` checks a cold warmup on the log, not on a second cold compile of its
    own. A run that ends first (an error, ^C, SIGTERM) kills the warmup's process group.
    """
    from upspu_pin.batch.kernels import numba_available

    whole = all(Path(arg).resolve() == TESTS for arg in config.args) or not config.args
    slow = "not slow" not in (config.option.markexpr or "")
    if (hasattr(config, "workerinput") or not whole or not slow or config.option.collectonly
            or os.environ.get("UPSPU_TEST_WARMUP") == "0" or not numba_available()):
        return
    handle, log = tempfile.mkstemp(prefix="upspu-warmup-", suffix=".txt")
    done = f"{log}.done"
    with os.fdopen(handle, "w", encoding="utf-8") as out:
        proc = subprocess.Popen([sys.executable, "-m", "upspu_pin", "warmup"], stdout=out,
                                stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True,
                                errors="replace", start_new_session=True)
    os.environ["UPSPU_TEST_WARMUP_LOG"] = log
    os.environ["UPSPU_TEST_WARMUP_DONE"] = done
    waiter = threading.Thread(target=_await_warmup, args=(proc, done, time.perf_counter()), daemon=True)
    waiter.start()

    def clean_up() -> None:
        if proc.poll() is None:  # still running: its process group is its own (never a reused pid's)
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
        waiter.join(timeout=10)  # it writes the done file: then remove it
        for path in (log, done, f"{done}.tmp"):
            with contextlib.suppress(FileNotFoundError):
                os.unlink(path)
    atexit.register(clean_up)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:  # a terminated run runs its atexit too
        signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))


def _await_warmup(proc: subprocess.Popen[str], done: str, start: float) -> None:
    """Wait for the warmup, keep what to say of it (the run's summary says it), then write ``done``.

    ``done`` is written whatever happens here, so that no test waits for a warmup that ended.
    """
    try:
        _, err = proc.communicate()
        said = f"numba kernels warmed up in {time.perf_counter() - start:.1f} s, beside the first tests"
        if proc.returncode:  # the tests then compile them themselves (and fail where it is broken)
            said = f"upspu-pin warmup failed ({proc.returncode}): {err.strip()[-300:]}"
        _SAID.append(said)
    finally:
        with open(f"{done}.tmp", "w", encoding="utf-8") as file:
            file.write(f"{proc.returncode}\n")
        os.replace(f"{done}.tmp", done)


#: Where code runs a numba kernel (compiles it or loads it from the cache): module -> functions.
NUMBA_ENTRIES = {
    "upspu_pin.batch.kernel_numba": ("module_for",),
    "upspu_pin.batch.fold_numba": ("fold", "compile_fold"),
    "upspu_pin.batch.grid_numba": ("rows_into", "compile_rows"),
}
#: A guarded test's patches and what they saw (see pytest_runtest_setup).
_GUARD = pytest.StashKey[tuple[pytest.MonkeyPatch, set[str], list[str]]]()


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    """Before a test's fixtures (of any scope) are set up: wait for the warmup, or guard the test.

    A test outside :data:`WARMUP_FREE` waits until the suite's warmup has ended (once per
    process). A test of :data:`WARMUP_FREE` does not wait, and fails (at its teardown) if it, or
    a fixture set up for it, runs a numba kernel in this process after all: one of
    :data:`NUMBA_ENTRIES` called, or its module imported.
    """
    if item.path.name not in WARMUP_FREE:
        done = os.environ.get("UPSPU_TEST_WARMUP_DONE")
        if done is not None and not _WARMED_UP:
            deadline = time.monotonic() + WARMUP_WAIT
            while not os.path.exists(done) and time.monotonic() < deadline:
                time.sleep(0.05)
            _WARMED_UP.append(True)
        return
    patches, before, ran = pytest.MonkeyPatch(), {n for n in NUMBA_ENTRIES if n in sys.modules}, []
    for name in before:
        for entry in NUMBA_ENTRIES[name]:
            patches.setattr(sys.modules[name], entry,
                            _recorded(getattr(sys.modules[name], entry), f"{name}.{entry}", ran))
    item.stash[_GUARD] = (patches, before, ran)


@pytest.hookimpl(hookwrapper=True, trylast=True)
def pytest_runtest_teardown(item: pytest.Item) -> Iterator[None]:
    """After a guarded test's teardown: undo the guard's patches, and fail if it saw a kernel run."""
    yield
    if _GUARD not in item.stash:
        return
    patches, before, ran = item.stash[_GUARD]
    del item.stash[_GUARD]
    patches.undo()
    ran = ran + [f"import {name}" for name in NUMBA_ENTRIES if name in sys.modules and name not in before]
    assert not ran, (f"{item.path.name} is in WARMUP_FREE (tests/conftest.py) but ran a numba "
                     f"kernel ({', '.join(sorted(set(ran)))}): take it out of WARMUP_FREE")


def _recorded(function: Callable[..., Any], name: str, calls: list[str]) -> Callable[..., Any]:
    def call(*args: Any, **kwargs: Any) -> Any:
        calls.append(name)
        return function(*args, **kwargs)
    return call


#: Whether this process has seen the warmup end (a list, so that the hook can set it).
_WARMED_UP: list[bool] = []
#: What the controlling process says of its warmup at the end of the run.
_SAID: list[str] = []


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """Say how the warmup went (its time, or why it failed), if it ended before the run did."""
    for said in _SAID:
        terminalreporter.write_line(said)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Run the slow tests first, those of :data:`WARMUP_FREE` before the others (a stable sort).

    pytest-xdist hands tests out in this order, so the long ones (seconds to a minute each)
    start early and the many short ones fill in the end: the whole suite ends sooner than when a
    minute-long test starts last. ``--dist worksteal`` first hands each worker a contiguous half
    of this order: the first worker starts with the slow warmup-free tests, which run while the
    warmup compiles (minutes of them, longer than the warmup), and the second waits for it.
    """
    items.sort(key=lambda item: (item.get_closest_marker("slow") is None,
                                 item.path.name not in WARMUP_FREE))


@pytest.fixture(scope="session")
def robots() -> dict[str, up.Robot]:
    """Every registered variant, loaded once."""
    return {name: up.load(name) for name in VARIANT_NAMES}


def random_poses(
    robot: up.Robot, home: tuple[float, ...], rng: np.random.Generator, count: int
) -> np.ndarray:
    """Poses around ``home``: +-0.2 m in z, +-0.04 m laterally, +-15 deg in rotation."""
    spread = np.array([
        {"passive_pz": 0.2, "passive_px": 0.04, "passive_py": 0.04}.get(j, np.radians(15))
        for j in robot.passive_joints
    ])
    return np.asarray(home) + rng.uniform(-1, 1, size=(count, robot.n)) * spread


def random_geometry(rng: np.random.Generator) -> dict[str, float]:
    """Generator parameters other than the paper's."""
    return {
        "rb": float(rng.uniform(0.12, 0.25)),
        "rp": float(rng.uniform(0.05, 0.11)),
        "base_angle": float(rng.uniform(0, 60)),
        "platform_angle": float(rng.uniform(60, 120)),
    }


def regular_pose(
    name: str, seed: int, *, max_condition: float = 1e3, params: dict[str, float] | None = None
) -> tuple[up.Robot, np.ndarray]:
    """Variant ``name`` with random geometry (updated by ``params``) and a pose near home.

    The pose is the first of 20 :func:`random_poses` whose stiffness models
    exist and whose condition number is below ``max_condition``.
    """
    rng = np.random.default_rng(seed)
    robot = up.load(name, **(random_geometry(rng) | (params or {})))
    for q in random_poses(robot, up.VARIANTS[name].home, rng, 20):
        try:
            if up.stiffness_models(robot, q).condition < max_condition:
                return robot, q
        except up.UpspuError:
            continue
    raise AssertionError("no regular pose found")
