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


@pytest.mark.slow
@needs_numba
def test_warmup_compiles_structures_side_by_side_and_a_later_sweep_starts_without_compiling(
    tmp_path: Path,
) -> None:
    """Both kernels of each structure, one compile a structure, two at once; then a sweep loads them.

    One test (one empty cache, two cold compiles): each claim was a test with a cache of its own,
    and their three cold compiles were a quarter of a minute on two busy cores.
    """
    env = _env(tmp_path)
    # The control: with an empty cache a sweep would compile (test_sweep.py checks that it says
    # so); not run here, a cold compile costs seconds.
    assert _later_sweep(env, sweep=False) == {"state": "compile"}
    run = subprocess.run([sys.executable, "-m", "upspu_pin", "warmup", "3ups_pu", "4ups_pu", "3ups_pu",
                          "--jobs", "2"], env=env, capture_output=True, text=True, check=True,
                         timeout=900)
    lines = run.stdout.splitlines()
    assert [line.split(":")[0] for line in lines[:3]] == ["3ups_pu", "4ups_pu", "3ups_pu"]
    assert lines[0].startswith("3ups_pu: compiled in ") and "compiled in" in lines[1], lines
    assert "loaded from numba's cache" in lines[2], lines  # one compile per structure
    states = subprocess.run([sys.executable, "-c", _STATES], env=env, capture_output=True,
                            text=True, check=True, timeout=600)
    assert json.loads(states.stdout) == {"3ups_pu": ["cached", "cached"],
                                         "4ups_pu": ["cached", "cached"]}
    after = _later_sweep(env)
    assert after == {"state": "cached", "said": [], "kernel": "numba"}
