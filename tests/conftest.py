"""Shared fixtures: loaded variants, random poses near each variant's home."""

from __future__ import annotations

import atexit
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up

VARIANT_NAMES = tuple(up.VARIANTS)


TESTS = Path(__file__).resolve().parent


def pytest_configure(config: pytest.Config) -> None:
    """Compile the variants' numba kernels once per run of the whole suite, before the tests.

    In a run of the whole suite (no paths or just ``tests``, the slow tier included) on the
    controlling process -- not on each pytest-xdist worker -- ``upspu-pin warmup`` compiles
    both kernels of every variant into numba's cache, one structure a core, where every test
    then loads them: without it, the tests and the README's ``upspu-pin warmup`` block compiled
    the same kernels two or three times, on both workers at once. Tests of a cold compile use
    caches of their own (``NUMBA_CACHE_DIR``/``UPSPU_KERNEL_DIR`` in ``tmp_path``).
    ``UPSPU_TEST_WARMUP=0`` turns it off. What the warmup printed is kept in a file named by
    ``UPSPU_TEST_WARMUP_LOG`` (the workers inherit it): ``tests/test_warmup.py`` checks a cold
    warmup on it, not on a second cold compile of its own.
    """
    from upspu_pin.batch.kernels import numba_available

    whole = all(Path(arg).resolve() == TESTS for arg in config.args) or not config.args
    slow = "not slow" not in (config.option.markexpr or "")
    if (hasattr(config, "workerinput") or not whole or not slow or config.option.collectonly
            or os.environ.get("UPSPU_TEST_WARMUP") == "0" or not numba_available()):
        return
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "upspu_pin", "warmup"], capture_output=True,
                          text=True, check=False)
    said = f"numba kernels warmed up in {time.perf_counter() - start:.1f} s"
    if done.returncode:  # the tests then compile them themselves (and fail where it is broken)
        said = f"upspu-pin warmup failed ({done.returncode}): {done.stderr.strip()[-300:]}"
    else:
        handle, log = tempfile.mkstemp(prefix="upspu-warmup-", suffix=".txt")
        with os.fdopen(handle, "w", encoding="utf-8") as file:
            file.write(done.stdout)
        atexit.register(os.unlink, log)
        os.environ["UPSPU_TEST_WARMUP_LOG"] = log
    print(said, file=sys.stderr)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Run the slow tests first (a stable sort: the order within each tier is the files').

    pytest-xdist hands tests out in this order, so the long ones (seconds to a minute each)
    start early on every worker and the many short ones fill in the end: the whole suite
    ends sooner than when a minute-long test starts last.
    """
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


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
