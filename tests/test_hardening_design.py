"""Issue 11, item 13: design_sweep checks everything before any work, and keeps what succeeded."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import upspu_pin as up
import upspu_pin.design.sweep as design_module
from design_problems import SMALL_PROBLEM
from upspu_pin.design.sweep import design_sweep

Q = {"z": [0.6, 0.7]}


@pytest.fixture()
def no_work(monkeypatch: pytest.MonkeyPatch) -> list[object]:
    """Record every design evaluation: a check that fails must leave this empty."""
    calls: list[object] = []
    real = design_module._summarize

    def spy(params: dict[str, object], **kwargs: Any) -> Any:
        calls.append(params)
        return real(params, **kwargs)

    monkeypatch.setattr(design_module, "_summarize", spy)
    return calls


@pytest.mark.parametrize("grid, error, note", [
    ([{"rb": 0.15}, {"rb": 0.16}, {"rb": "wide"}], up.ParameterError, "design 2"),
    ([{"rb": 0.15}, {"radius": 0.2}], up.UnknownNameError, "design 1"),
    ({"rb": [0.15, 0.16], "m": [3, 2]}, up.ParameterError, "design 1"),
    ([{"rb": 0.15}, {"base_angle": 1e308}], up.ParameterError, "design 1"),
])
def test_a_bad_design_anywhere_is_refused_before_any_work(
    no_work: list[object], grid: Any, error: type[Exception], note: str
) -> None:
    with pytest.raises(error) as info:
        design_sweep(grid, Q, kernel="numpy")
    assert note in getattr(info.value, "__notes__", [])
    assert no_work == []


def test_per_leg_k_is_checked_against_every_design_up_front(no_work: list[object]) -> None:
    designs = [{"m": 3}, {"m": 4, "passive": "PU"}]
    with pytest.raises(up.ParameterError) as info:
        design_sweep(designs, Q, k=[1000.0, 1000.0, 1000.0], kernel="numpy")
    assert info.value.name == "k" and "design 1" in info.value.__notes__
    assert no_work == []


def test_per_leg_k_that_fits_every_design_is_used() -> None:
    result = design_sweep([{"rb": 0.15}, {"rb": 0.17}], Q, k=[900.0, 1000.0, 1100.0], kernel="numpy")
    assert len(result) == 2 and result.failed == () and math.isnan(result.k)
    assert all(np.isfinite(d.tsm_C_trace_max) for d in result.designs)


@pytest.mark.parametrize("q_grid", [{"z": "0.2:1.2:x"}, {"z": [np.nan]}, {"z": "1e400"}, {"z": []},
                                    {"z": "0.5", "pz": "0.6"}])
def test_bad_pose_values_are_refused_before_any_work(no_work: list[object], q_grid: Any) -> None:
    with pytest.raises(up.ParameterError):
        design_sweep({"rb": [0.15, 0.16]}, q_grid, kernel="numpy")
    assert no_work == []


@pytest.mark.parametrize("options, error", [
    ({"kernel": "fortran"}, up.UnknownNameError),
    ({"client": object()}, up.ParameterError),
    ({"chunk_designs": 0}, up.ParameterError),
    ({"c": -1.0}, up.ParameterError),
])
def test_bad_options_are_refused_before_any_work(
    no_work: list[object], options: dict[str, object], error: type[Exception]
) -> None:
    with pytest.raises(error):
        design_sweep({"rb": [0.15, 0.16]}, Q, **{"kernel": "numpy", **options})  # type: ignore[arg-type]
    assert no_work == []


def test_a_design_that_fails_at_run_time_is_reported_and_the_others_kept(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    real = design_module._summarize

    def flaky(params: dict[str, object], **kwargs: Any) -> Any:
        if params.get("rb") == 0.16:
            raise up.ModelFileError("generated", "Pinocchio cannot build a model: boom")
        if params.get("rb") == 0.17:
            raise RuntimeError("a bug")
        return real(params, **kwargs)

    monkeypatch.setattr(design_module, "_summarize", flaky)
    result = design_sweep({"rb": [0.15, 0.16, 0.17, 0.18]}, Q, kernel="numpy", chunk_designs=4)
    assert len(result) == 4 and result.failed == (1, 2)
    ok, bad, bug, last = result.designs
    assert not ok.failed and not last.failed and np.isfinite(last.tsm_C_trace_max)
    assert "boom" in bad.error and bad.n_poses == 0 and math.isnan(bad.tsm_C_trace_max)
    assert bug.error.startswith("internal error RuntimeError") and bug.design.rb == 0.17
    assert np.isnan(result.as_arrays()["kcm_C_diag_max"][1]).all()


def test_a_failed_dask_task_loses_only_its_chunk() -> None:
    class Future:
        def __init__(self, chunk: Any, options: dict[str, Any]) -> None:
            self.chunk, self.options = chunk, options

    class Client:
        """A stand-in for dask.distributed.Client whose second task's worker dies."""

        def map(self, func: Any, chunks: list[Any], pure: bool, **options: Any) -> list[Future]:
            self.func = func
            return [Future(c, options) for c in chunks]

        def gather(self, future: Future) -> Any:
            if future.chunk[0]["rb"] == 0.17:
                raise OSError("worker lost")
            return self.func(future.chunk, **future.options)

    pytest.importorskip("distributed")
    result = design_sweep({"rb": [0.15, 0.16, 0.17, 0.18]}, Q, kernel="numpy", chunk_designs=2,
                          client=Client())
    assert result.failed == (2, 3)
    assert "worker lost" in result.designs[3].error
    assert np.isfinite(result.designs[1].tsm_C_trace_max)


# ---------------------------------------------------------------- issue 23: the optimiser's runs and files

OPT_PROBLEM = SMALL_PROBLEM


def _problem_file(folder: Path, text: str = OPT_PROBLEM, name: str = "problem.toml") -> Path:
    path = folder / name
    path.write_text(text)
    return path


def _optimize(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    from upspu_pin.cli import main

    code = main(["optimize", *argv, "--no-progress"])
    return code, capsys.readouterr().err


def _one_line(err: str) -> None:
    assert len(err.strip().splitlines()) == 1 and "internal error" not in err and "Traceback" not in err, err


def _tree(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


@pytest.mark.slow
def test_a_new_run_never_replaces_or_mixes_with_an_earlier_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("pymoo")
    out = tmp_path / "out"
    code, err = _optimize([str(_problem_file(tmp_path)), "--out", str(out)], capsys)
    assert code == 0, err
    assert (out / "chosen_map.png").exists()
    before = _tree(out)
    # Another problem (no design is feasible) into the same folder: refused before any work,
    # so neither the checkpoint nor the earlier run's chosen_map.png is lost or mixed in.
    other = _problem_file(tmp_path, OPT_PROBLEM.replace("bound = 0.05", "bound = 5.0"), "other.toml")
    for argv in ([str(other), "--out", str(out)], [str(other), "--out", str(out), "--no-plots"]):
        code, err = _optimize(argv, capsys)
        assert code == 2 and "--resume" in err and "checkpoint.json" in err and "another folder" in err, err
        _one_line(err)
        assert _tree(out) == before
    # With --resume it is the same run, and the same files.
    code, err = _optimize([str(_problem_file(tmp_path)), "--out", str(out), "--resume"], capsys)
    assert code == 0, err
    assert _tree(out)["front.csv"] == before["front.csv"]


def test_an_interrupted_runs_checkpoint_is_kept(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("pymoo")
    from upspu_pin.design.optimize import optimize
    from upspu_pin.design.problem_file import read_problem

    path = _problem_file(tmp_path)
    problem, run = read_problem(path)
    out = tmp_path / "out"
    out.mkdir()

    def stop(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        optimize(problem, evaluations=run.evaluations, population=run.population, seed=run.seed,
                 checkpoint=out / "checkpoint.json", progress=stop)
    saved = (out / "checkpoint.json").read_bytes()
    code, err = _optimize([str(path), "--out", str(out)], capsys)
    assert code == 2 and "--resume" in err, err
    with pytest.raises(up.ParameterError, match="resume=True"):
        optimize(problem, evaluations=run.evaluations, population=run.population, seed=run.seed,
                 checkpoint=out / "checkpoint.json")
    assert (out / "checkpoint.json").read_bytes() == saved


def test_an_empty_out_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    path = _problem_file(tmp_path)
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    for out in ("", "  "):
        code, err = _optimize([str(path), "--out", out], capsys)
        assert code == 2 and "--out" in err and "folder name" in err, err
        _one_line(err)
    assert list(work.iterdir()) == []


class _Planted:
    """Unpickling this creates a file: the proof that a pickle checkpoint would run code."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[object, tuple[object, ...]]:
        return (Path.touch, (self.marker,))


def test_a_pickle_checkpoint_is_refused_and_never_run(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    import pickle

    pytest.importorskip("pymoo")
    from upspu_pin.design.optimize import optimize
    from upspu_pin.design.problem_file import read_problem

    marker = tmp_path / "pwned"
    crafted = pickle.dumps({"format": "upspu-pin design checkpoint 2", "algorithm": _Planted(marker)})
    assert not marker.exists()
    path = _problem_file(tmp_path)
    for name in ("checkpoint.json", "checkpoint.pkl"):  # as the new checkpoint, and as an old one
        out = tmp_path / name.replace(".", "_")
        out.mkdir()
        (out / name).write_bytes(crafted)
        code, err = _optimize([str(path), "--out", str(out), "--resume"], capsys)
        message = err.replace(str(tmp_path), "TMP")
        assert code in (1, 2) and "pickle" in message and "never reads" in message, err
        _one_line(err)
        assert not marker.exists()
        assert (out / name).read_bytes() == crafted and sorted(p.name for p in out.iterdir()) == [name]
    problem, run = read_problem(path)
    with pytest.raises(up.ModelFileError, match="pickle"):
        optimize(problem, evaluations=run.evaluations, population=run.population, seed=run.seed,
                 checkpoint=tmp_path / "checkpoint_json" / "checkpoint.json", resume=True)
    assert not marker.exists()
    code, err = _optimize([str(path), "--out", str(tmp_path / "checkpoint_pkl")], capsys)  # no --resume
    assert code == 2 and "cannot be resumed" in err and "pass --resume" not in err, err
    _one_line(err)
    assert not marker.exists()
    pickle.loads(crafted)  # the planted pickle does run code: the test above is not vacuous
    assert marker.exists()


def _checkpoint(tmp_path: Path) -> tuple[Path, Path]:
    from upspu_pin.design.optimize import optimize
    from upspu_pin.design.problem_file import read_problem

    path = _problem_file(tmp_path)
    problem, run = read_problem(path)
    out = tmp_path / "out"
    out.mkdir()
    optimize(problem, evaluations=run.evaluations, population=run.population, seed=run.seed,
             checkpoint=out / "checkpoint.json")
    return path, out / "checkpoint.json"


def _rewrite(body: dict[str, object]) -> bytes:
    import json

    return _signed(json.dumps(body).encode())


def _signed(raw: bytes) -> bytes:
    import hashlib
    import json

    from upspu_pin.design.optimize import CHECKPOINT_FORMAT

    return json.dumps({"format": CHECKPOINT_FORMAT, "sha256": hashlib.sha256(raw).hexdigest()}).encode() \
        + b"\n" + raw


def test_a_crafted_or_damaged_checkpoint_is_a_clear_error(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    import json

    pytest.importorskip("pymoo")
    problem_path, checkpoint = _checkpoint(tmp_path)
    good = checkpoint.read_bytes()
    head, _, raw = good.partition(b"\n")
    body = json.loads(raw)
    flipped = bytearray(good)
    flipped[len(head) + 40] ^= 0x04
    cases = {
        "only a format key": (json.dumps({"format": json.loads(head)["format"]}).encode(), "header"),
        "a flipped bit": (bytes(flipped), "damaged"),
        "a flipped bit in the header": (good.replace(b"checkpoint 3", b"checkpoint 7", 1), "header"),
        "history = 5": (_rewrite({**body, "history": 5}), "fields"),
        "the wrong archive type": (_rewrite({**body, "objectives": {"a": 1}}), "objectives"),
        "an archive of strings": (_rewrite({**body, "asked": [["0.1", "0.2"]] * len(body["asked"])}),
                                  "asked"),
        "a bool in the archive": (_rewrite({**body, "constraints": [[True]] * len(body["asked"])}),
                                  "constraints"),
        "another key": (_rewrite({**body, "key": "0" * 64}), "another run"),
        "an edited design": (_rewrite({**body, "asked": [[0.2, 0.1], *body["asked"][1:]]}),
                             "does not replay"),
        "damaged and nested too deep": (head + b"\n" + b"[" * 100000, "damaged"),
        "nested too deep": (_signed(b"[" * 100000 + b"]" * 100000), "not JSON"),
        "empty": (b"", "header"),
        "binary": (bytes(range(256)) * 4, "header"),
    }
    for name, (data, words) in cases.items():
        checkpoint.write_bytes(data)
        code, err = _optimize([str(problem_path), "--out", str(checkpoint.parent), "--resume"], capsys)
        assert code in (1, 2) and words in err.replace(str(tmp_path), "TMP"), (name, err)
        _one_line(err)
        assert checkpoint.read_bytes() == data, name  # never replaced
        assert sorted(p.name for p in checkpoint.parent.iterdir()) == ["checkpoint.json"], name


@pytest.mark.parametrize("kind", ["fifo", "dev_zero", "folder"])
def test_optimizes_files_must_be_regular_and_bounded(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                     kind: str) -> None:
    import os
    import threading

    from upspu_pin.cli import main

    if kind == "fifo":
        special = tmp_path / "fifo"
        os.mkfifo(special)
    elif kind == "folder":
        special = tmp_path / "folder"
        special.mkdir()
    else:
        special = Path("/dev/zero")
    good = _problem_file(tmp_path)
    resume = tmp_path / "resume"
    resume.mkdir()
    (resume / "checkpoint.json").symlink_to(special)
    runs = {
        "problem file": ["optimize", str(special), "--out", str(tmp_path / "a"), "--no-progress"],
        "checkpoint": ["optimize", str(good), "--out", str(resume), "--resume", "--no-progress"],
        "front": ["view", "3ups_pu", "--front", str(special), "--index", "0", "--html",
                  str(tmp_path / "x.html")],
    }
    for what, argv in runs.items():
        if what == "checkpoint":
            pytest.importorskip("pymoo")
        codes: list[int] = []
        worker = threading.Thread(target=lambda argv=argv: codes.append(main(argv)), daemon=True)
        worker.start()
        worker.join(20)
        assert not worker.is_alive(), f"{what}: blocked"
        err = capsys.readouterr().err
        assert codes == [1] and "regular file" in err, (what, err)
        _one_line(err)
    assert not (tmp_path / "a").exists() and not (tmp_path / "x.html").exists()


def test_a_file_over_its_limit_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    import upspu_pin.design.problem_file as problem_file
    from upspu_pin.design.files import read_regular_file

    path = _problem_file(tmp_path)
    monkeypatch.setattr(problem_file, "PROBLEM_FILE_LIMIT", 100)
    code, err = _optimize([str(path), "--out", str(tmp_path / "out")], capsys)
    assert code == 1 and "larger than the limit of 100 bytes" in err, err
    assert not (tmp_path / "out").exists()
    assert read_regular_file(path, limit=len(OPT_PROBLEM), what="a problem file") == OPT_PROBLEM.encode()
    with pytest.raises(up.ModelFileError, match="limit"):
        read_regular_file(path, limit=len(OPT_PROBLEM) - 1, what="a problem file")


@pytest.mark.parametrize(("change", "words"), [
    (("seed = 1", "seed = 1\nalgorithm = [\"de\"]"), "algorithm"),
    (("seed = 1", "seed = 1\nalgorithm = {a = 1}"), "algorithm"),
    (("name = \"worst_compliance\"", "name = [\"worst_compliance\"]"), "name"),
    (("name = \"leg_clearance\"", "name = {a = 1}"), "name"),
    (("bound = 0.05\n", ""), "bound"),
    (("name = \"worst_compliance\"", "name = \"worst_compliance\"\nmeasure = \"bogus\""), "passive_pz"),
    (("name = \"worst_compliance\"", "name = \"worst_compliance\"\nmeasure = 3"), "measure"),
    (("name = \"worst_compliance\"", "name = \"worst_compliance\"\nmeasure = \"theta_x\""), "passive_rx"),
    (("name = \"worst_compliance\"", "name = \"worst_compliance\"\nmodel = [\"tsm\"]"), "model"),
    (("variant = \"3ups_pu\"", "variant = \"3ups_pu\"\nk = 1e300"), "1e+100"),
    (("grid = [\"z=0.6:1.0:2\", \"theta2=-10:10:2deg\"]", "poses = [[0.8, true, 0.0]]"), "booleans"),
    (("grid = [\"z=0.6:1.0:2\", \"theta2=-10:10:2deg\"]", "poses = [[0.8, \"0\", 0.0]]"), "task poses"),
    (("grid = [\"z=0.6:1.0:2\", \"theta2=-10:10:2deg\"]", "poses = [0.8, 0.0, 0.0]"), "task poses"),
    (("grid = [\"z=0.6:1.0:2\", \"theta2=-10:10:2deg\"]", "poses = " + "[" * 5000 + "]" * 5000), "TOML"),
    (("population = 8", "population = 100000000"), "100,000,000 designs is too large"),
    (("evaluations = 16", "evaluations = 1000000000000"), "max-designs"),
])
def test_a_bad_problem_is_refused_before_any_work_or_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], change: tuple[str, str], words: str
) -> None:
    import time

    assert change[0] in OPT_PROBLEM
    path = _problem_file(tmp_path, OPT_PROBLEM.replace(change[0], change[1], 1))
    out = tmp_path / "out"
    start = time.perf_counter()
    code, err = _optimize([str(path), "--out", str(out)], capsys)
    assert time.perf_counter() - start < 5
    assert code == 2 and words in err.replace(str(tmp_path), "TMP"), err
    _one_line(err)
    assert not out.exists()


def test_the_design_limit_is_raised_on_purpose() -> None:
    from upspu_pin.batch.budget import SizeLimitError
    from upspu_pin.design.optimize import check_options
    from upspu_pin.design.problem_file import problem_from_dict

    pytest.importorskip("pymoo")
    import tomllib

    problem, _ = problem_from_dict(tomllib.loads(OPT_PROBLEM))
    options = {"population": 16, "offspring": None, "seed": 0, "algorithm": "auto"}
    with pytest.raises(SizeLimitError) as info:
        check_options(problem, evaluations=20_000, **options)  # type: ignore[arg-type]
    assert info.value.keyword == "max_designs" and info.value.count == 20_000 and info.value.limit == 10_000
    assert check_options(problem, evaluations=20_000, max_designs=20_000, **options) == "nsga2"  # type: ignore[arg-type]
    with pytest.raises(SizeLimitError, match="100,000,000 designs"):
        check_options(problem, evaluations=16, **{**options, "population": 10**8})  # type: ignore[arg-type]


def test_an_objective_without_a_figure_is_an_unknown_name(monkeypatch: pytest.MonkeyPatch) -> None:
    import upspu_pin.design.problem as problem_module
    from upspu_pin.design.evaluate import evaluate_design

    monkeypatch.setitem(problem_module.OBJECTIVES, "stiffest", ("max", "not computed anywhere"))
    problem = up.DesignProblem("3ups_pu", parameters=(up.Parameter("rb", 0.1, 0.3),),
                               objectives=(up.Objective("stiffest"),), workspace=[[0.8, 0.0, 0.0]])
    with pytest.raises(up.UnknownNameError) as info:
        evaluate_design(problem, [0.2])
    assert info.value.name == "stiffest" and "lowest_frequency" in info.value.choices


@pytest.mark.parametrize(("text", "words"), [
    ("[1, 2]", "expected an object"),
    ('{"variant": "3ups_pu", "front": {"params": {}}}', "expected an object"),
    ('{"variant": "3ups_pu", "front": ["x"]}', "expected an object"),
    ('{"variant": 3, "front": []}', "expected an object"),
    ('{"variant": "3ups_pu", "front": [{"params": {"rb": [0.2]}}]}', "parameter rb"),
    ('{"variant": "3ups_pu", "front": [{"params": {"rb": true}}]}', "parameter rb"),
    ("[" * 100000 + "]" * 100000, "nested too deep"),
    ("{", "not JSON"),
    ("\udcff", "not JSON"),
])
def test_view_refuses_a_front_of_the_wrong_shape(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                 text: str, words: str) -> None:
    from upspu_pin.cli import main

    front = tmp_path / "front.json"
    front.write_bytes(text.encode("utf-8", "surrogateescape"))
    code = main(["view", "3ups_pu", "--front", str(front), "--index", "0", "--html",
                 str(tmp_path / "x.html")])
    err = capsys.readouterr().err
    assert code == 1 and words in err.replace(str(tmp_path), "TMP"), err
    _one_line(err)
    assert not (tmp_path / "x.html").exists()


SIGNAL_PROBLEM = OPT_PROBLEM.replace("evaluations = 16", "evaluations = 64").replace(
    'name = "rp"\nlower = 0.04\nupper = 0.15', 'name = "leg_radius"\nlower = 0.01\nupper = 0.03')


@pytest.fixture(scope="module")
def signal_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The signal tests' problem file and its run without a signal (one for the three signals)."""
    import contextlib
    import io

    from upspu_pin.cli import main

    pytest.importorskip("pymoo")
    folder = tmp_path_factory.mktemp("signal")
    path = _problem_file(folder, SIGNAL_PROBLEM)  # leg_radius: xacro builds, some 2 s in all
    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        code = main(["optimize", str(path), "--out", str(folder / "whole"), "--no-plots", "--no-progress"])
    assert code == 0, err.getvalue()
    return path, folder / "whole"


@pytest.mark.slow
@pytest.mark.parametrize("signame", ["SIGTERM", "SIGINT", "SIGKILL"])
def test_a_run_stopped_by_a_signal_resumes_to_the_same_bits(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], signame: str, signal_run: tuple[Path, Path]
) -> None:
    import os
    import signal
    import subprocess
    import sys
    import time

    path, whole = signal_run  # the same problem file: nothing of a run may depend on where it is
    part = tmp_path / "part"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1] / "src")}
    # A child inherits an ignored SIGINT (pytest-xdist's workers ignore it), and Python then keeps
    # ignoring it: give the child the default, as a terminal's foreground process has.
    proc = subprocess.Popen([sys.executable, "-m", "upspu_pin", "optimize", str(path), "--out", str(part),
                             "--no-plots", "--no-progress"], env=env, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while not (part / "checkpoint.json").exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.005)
        proc.send_signal(getattr(signal, signame))
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    expected = {"SIGTERM": 128 + signal.SIGTERM, "SIGINT": 130, "SIGKILL": -signal.SIGKILL}[signame]
    assert proc.returncode == expected, stderr  # stopped mid-run, not finished
    assert not (part / "front.csv").exists()
    code, err = _optimize([str(path), "--out", str(part), "--resume", "--no-plots"], capsys)
    assert code == 0, err
    for name in ("front.csv", "evaluations.csv", "history.json", "front.json"):
        assert (part / name).read_bytes() == (whole / name).read_bytes(), name
    assert (part / "checkpoint.json").read_bytes() == (whole / "checkpoint.json").read_bytes()
    assert not [p.name for p in part.iterdir() if p.name.endswith(".upspu.tmp")]


@pytest.mark.slow
def test_any_flipped_bit_or_signed_json_is_a_clear_checkpoint_error(tmp_path: Path) -> None:
    import json

    from hypothesis import HealthCheck, given, settings
    from hypothesis import strategies as st

    pytest.importorskip("pymoo")
    import tomllib

    from upspu_pin.design.optimize import _fingerprint, read_checkpoint
    from upspu_pin.design.polish import polish_budget
    from upspu_pin.design.problem_file import problem_from_dict

    _, checkpoint = _checkpoint(tmp_path)
    good = checkpoint.read_bytes()
    problem, run = problem_from_dict(tomllib.loads(OPT_PROBLEM))
    key = json.loads(good.partition(b"\n")[2])["key"]
    reserve = polish_budget(run.evaluations, population=run.population, objectives=len(problem.objectives))
    assert key == _fingerprint(problem, run.seed, run.population, run.evaluations, None, "nsga2",
                               "bound repair", reserve)
    assert len(read_checkpoint(checkpoint, problem, key=key, evaluations=16)) == 16
    target = tmp_path / "fuzzed.json"

    def refused(data: bytes) -> None:
        target.write_bytes(data)
        with pytest.raises((up.ModelFileError, up.ParameterError)):
            read_checkpoint(target, problem, key=key, evaluations=16)

    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.integers(0, 8 * len(good) - 1))
    def flipped(bit: int) -> None:
        data = bytearray(good)
        data[bit // 8] ^= 1 << (bit % 8)
        refused(bytes(data))

    json_values = st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
        lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=5), inner, max_size=4),
        max_leaves=20)
    body = json.loads(good.partition(b"\n")[2])

    @settings(max_examples=60, deadline=None, suppress_health_check=list(HealthCheck))
    @given(st.sampled_from(sorted(body)), json_values)
    def edited(field: str, value: object) -> None:
        if value == body[field]:
            return
        refused(_signed(json.dumps({**body, field: value}).encode()))

    flipped()
    edited()
