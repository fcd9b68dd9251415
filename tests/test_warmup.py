"""``upspu-pin warmup``: the numba kernels compiled ahead of time, so that a later sweep starts at once."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch import warmup
from upspu_pin.batch.kernels import numba_available
from upspu_pin.cli import main
from upspu_pin.errors import MissingDependencyError

_NO_NUMBA = not numba_available() and not os.environ.get("CI")
needs_numba = pytest.mark.skipif(_NO_NUMBA, reason="no numba")

# A fresh process: where 3ups_pu's kernel would come from, then (argument "sweep") a large sweep,
# saying what it says.
_LATER_SWEEP = (
    "import json, sys, numpy as np, upspu_pin as up\n"
    "from upspu_pin.batch.geometry import kernel_geometry\n"
    "from upspu_pin.batch.kernels import numba_state\n"
    "r = up.load('3ups_pu'); state = numba_state(kernel_geometry(r.geometry)); said = []\n"
    "if sys.argv[1:] != ['sweep']: print(json.dumps({'state': state})); raise SystemExit\n"
    "q = np.tile(np.array(up.VARIANTS['3ups_pu'].home), (1_000_000, 1))\n"
    "res = up.sweep(r, q, notify=said.append)\n"
    "print(json.dumps({'state': state, 'said': said, 'kernel': res.kernel}))\n"
)


def _env(tmp_path: Path) -> dict[str, str]:
    src = str(Path(up.__file__).resolve().parents[1])
    return dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"),
                UPSPU_KERNEL_DIR=str(tmp_path / "kernels"),
                PYTHONPATH=os.pathsep.join([src, os.environ.get("PYTHONPATH", "")]))


def _later_sweep(env: dict[str, str], *, sweep: bool = True) -> dict[str, object]:
    run = subprocess.run([sys.executable, "-c", _LATER_SWEEP, *(["sweep"] if sweep else [])],
                         env=env, capture_output=True,
                         text=True, check=True, timeout=600)
    result: dict[str, object] = json.loads(run.stdout)
    return result


def test_every_name_is_checked_before_anything_compiles(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    warmed: list[object] = []
    monkeypatch.setattr(warmup, "warm_up", warmed.append)
    assert main(["warmup", "3ups_pu", "7ups_pu"]) == 2
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "unknown variant '7ups_pu'" in err[0] and "3ups_pu" in err[0]
    assert warmed == []


def test_warmup_without_numba_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(warmup, "numba_available", lambda: False)
    with pytest.raises(MissingDependencyError) as info:
        warmup.warm_up(up.load("3ups_pu"))
    assert (info.value.package, info.value.extra) == ("numba", "fast")
    assert main(["warmup", "3ups_pu"]) == 1
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and "pip install 'upspu-pin[fast]'" in err[0]


@pytest.mark.parametrize("name", list(up.VARIANTS))
def test_the_warmup_pose_is_inside_the_passive_limits(name: str) -> None:
    robot = up.load(name)
    q = warmup.middle_pose(robot)
    g = robot.geometry
    assert q.shape == (robot.n,) and np.all(np.isfinite(q))
    assert np.all((g.lower <= q) & (q <= g.upper))


_STATES = (
    "import json, upspu_pin as up\n"
    "from upspu_pin.batch.geometry import kernel_geometry\n"
    "from upspu_pin.batch.kernels import numba_state\n"
    "print(json.dumps({name: [numba_state(kernel_geometry(up.load(name).geometry), full=full)\n"
    "                         for full in (False, True)] for name in ('3ups_pu', '4ups_pu')}))\n"
)


def _cold_warmup(tmp_path: Path) -> tuple[dict[str, str], list[str], list[str]]:
    """A warmup that compiled: the suite's own (conftest), else one here with an empty cache.

    Returns: the environment whose cache it filled, the variants it was asked for, its lines.
    """
    log = os.environ.get("UPSPU_TEST_WARMUP_LOG")
    lines = Path(log).read_text(encoding="utf-8").splitlines() if log and Path(log).is_file() else []
    names = list(up.VARIANTS)
    if len(lines) > len(names) and all(" compiled in " in line for line in lines[:len(names)]):
        return dict(os.environ), names, lines  # the suite's warmup of every variant, from cold
    env, names = _env(tmp_path), ["3ups_pu", "4ups_pu", "3ups_pu"]
    run = subprocess.run([sys.executable, "-m", "upspu_pin", "warmup", *names, "--jobs", "2"], env=env,
                         capture_output=True, text=True, check=True, timeout=900)
    return env, names, run.stdout.splitlines()


@pytest.mark.slow
@needs_numba
def test_warmup_compiles_structures_side_by_side_and_a_later_sweep_starts_without_compiling(
    tmp_path: Path,
) -> None:
    """A cold warmup compiles both kernels of each structure, once; a later sweep loads them.

    The warmup checked is the suite's own (conftest compiles every variant into the run's cache
    while this test waits for it, from an empty cache in CI): a second cold compile here cost half a minute of
    two busy cores. Run without it (this file alone, or a warm cache), the test compiles 3ups_pu
    and 4ups_pu (and 3ups_pu again: one compile per structure) in a cache of its own.
    """
    # The control: with an empty cache a sweep would compile (test_sweep.py checks that it says
    # so); not run here, a cold compile costs seconds.
    assert _later_sweep(_env(tmp_path / "empty"), sweep=False) == {"state": "compile"}
    env, names, lines = _cold_warmup(tmp_path)
    assert [line.split(":")[0] for line in lines[:len(names)]] == names, lines
    firsts = {name: names.index(name) for name in names}
    for index, name in enumerate(names):  # one compile per structure: its first robot's
        assert lines[index].startswith(f"{name}: compiled in " if firsts[name] == index
                                       else f"{name}: loaded from numba's cache"), lines
    states = subprocess.run([sys.executable, "-c", _STATES], env=env, capture_output=True,
                            text=True, check=True, timeout=600)
    assert json.loads(states.stdout) == {"3ups_pu": ["cached", "cached"],
                                         "4ups_pu": ["cached", "cached"]}
    after = _later_sweep(env)
    assert after == {"state": "cached", "said": [], "kernel": "numba"}


def test_one_process_compiles_each_structure_and_the_lines_keep_the_order_given(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``--jobs 2``: the pool gets each structure's first robot only; every robot gets its line."""
    from upspu_pin.cli import warmup as cli_warmup

    pooled: list[object] = []

    class InProcessPool:  # ProcessPoolExecutor's part that run() uses, here in this process
        def __init__(self, max_workers: int, mp_context: object) -> None:
            pooled.append(max_workers)

        def __enter__(self) -> InProcessPool:
            return self

        def __exit__(self, *exc: object) -> None:
            return None

        def map(self, fn: object, names: list[str]) -> list[warmup.WarmUp]:
            pooled.append(list(names))
            return [warmup.WarmUp(structure=name, before="compile", after="loaded", seconds=1.0)
                    for name in names]

    def in_main(robot: up.Robot) -> warmup.WarmUp:
        return warmup.WarmUp(structure=robot.name, before="cached", after="loaded", seconds=0.5)

    monkeypatch.setattr(cli_warmup, "ProcessPoolExecutor", InProcessPool)
    monkeypatch.setattr(warmup, "warm_up", in_main)
    monkeypatch.setattr(warmup, "require_numba", lambda: None)
    assert main(["warmup", "3ups_pu", "4ups_pu", "3ups_pu", "4ups_pu", "--jobs", "2"]) == 0
    assert pooled == [2, ["4ups_pu", "3ups_pu"]]  # the larger structure first (it compiles longer)
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(" (")[0] for line in lines[:4]] == [
        "3ups_pu: compiled in 1.00 s", "4ups_pu: compiled in 1.00 s",
        "3ups_pu: loaded from numba's cache in 0.50 s", "4ups_pu: loaded from numba's cache in 0.50 s"]
    pooled.clear()
    assert main(["warmup", "3ups_pu", "6ups_ppps", "4ups_ps", "5ups_pppu", "4ups_pu", "--jobs", "2"]) == 0
    # Largest first (legs x passive joints: 36, 25, 16, 12, 9), so no core compiles a large one alone
    # at the end; the lines still come in the order given.
    assert pooled == [2, ["6ups_ppps", "5ups_pppu", "4ups_ps", "4ups_pu", "3ups_pu"]]
    lines = capsys.readouterr().out.splitlines()
    assert [line.split(":")[0] for line in lines[:5]] == [
        "3ups_pu", "6ups_ppps", "4ups_ps", "5ups_pppu", "4ups_pu"]
