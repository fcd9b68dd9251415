"""``upspu-pin optimize PROBLEM.toml --out DIR``: files written, bad problem files, resume."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from design_problems import PROBLEM, problem_file
from upspu_pin.cli import main
from upspu_pin.design.optimize import optimize
from upspu_pin.design.problem_file import read_problem
from upspu_pin.design.results import write_results

pytest.importorskip("pymoo")

def _file(tmp_path: Path, text: str = PROBLEM) -> Path:
    return problem_file(tmp_path, text)


@pytest.mark.slow
def test_a_run_writes_the_library_results_and_the_plots(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    """The CLI calls the library: its data files are design.results.write_results's, byte for byte."""
    out = tmp_path / "out"
    assert main(["optimize", str(_file(tmp_path)), "--out", str(out)]) == 0
    assert "on the front" in capsys.readouterr().err
    for name in ("front.csv", "front.json", "evaluations.csv", "history.json", "front.png", "traces.png",
                 "checkpoint.json"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "front.png").read_bytes()[:4] == b"\x89PNG"
    assert (out / "chosen_map.png").read_bytes()[:4] == b"\x89PNG"  # the chosen design's stiffness map
    problem, run = read_problem(_file(tmp_path))
    result = optimize(problem, evaluations=run.evaluations, population=run.population, seed=run.seed)
    (tmp_path / "lib").mkdir()
    for path in write_results(result, tmp_path / "lib"):
        assert (out / path.name).read_bytes() == path.read_bytes(), path.name


@pytest.mark.parametrize(("change", "match"), [
    (("[[objectives]]\nname = \"worst_compliance\"", "[[objectives]]\nname = \"stiffest\""), "objective"),
    (("variant = \"3ups_pu\"", "variant = \"3ups_pu\"\nvarient = 1"), "varient"),
    (("upper = 0.3", "upper = 0.05"), "lower < upper"),
    (("seed = 2", "seed = 2\nalgorithm = \"de\""), "algorithm"),
    (("evaluations = 48", "evaluations = 0"), "evaluations"),
    (("grid = [\"z=0.6:1.0:3\"", "grid = [\"zz=0.6:1.0:3\""), "zz"),
    (("[workspace]", "[workspace]\nposes = [[0.8, 0.0]]"), "either grid"),
    (("bound = 0.09", "bound = \"far\""), "bound"),
    (("[[parameters]]", "[[parameters]]\nname = \"m\"\nchoices = [2, 3]\n[[parameters]]"), "m"),
    (("variant = \"3ups_pu\"", "variant = [3ups_pu"), "TOML"),
])
def test_a_bad_problem_file_is_one_error_line_before_any_work(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], change: tuple[str, str], match: str) -> None:
    assert change[0] in PROBLEM
    out = tmp_path / "out"
    path = _file(tmp_path, PROBLEM.replace(change[0], change[1], 1))
    code = main(["optimize", str(path), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1 and err.startswith("upspu-pin optimize: error: ") and match in err, err
    assert not out.exists()


def test_a_missing_file_and_resume_without_a_checkpoint(tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["optimize", str(tmp_path / "none.toml"), "--out", str(tmp_path / "out")]) == 1
    assert capsys.readouterr().err.startswith("upspu-pin optimize: error: ")
    assert main(["optimize", str(_file(tmp_path)), "--out", str(tmp_path / "out"), "--resume"]) == 2
    assert "checkpoint.json" in capsys.readouterr().err


def test_an_out_that_is_not_a_folder_says_what_it_is(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    """As the other folder outputs (figures, urdf --all-variants): never "it exists" for a dangling link."""
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "file").write_text("x")
    cases = {"/dev/null": "it is not a folder: /dev/null is a character device",
             str(tmp_path / "dangling"): f"a symbolic link to '{tmp_path / 'nowhere'}', which does not exist",
             str(tmp_path / "file"): "is a regular file"}
    problem = str(_file(tmp_path))
    for path, message in cases.items():
        assert main(["optimize", problem, "--out", path, "--no-progress"]) == 1
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and message in err and "exists" not in err, err
    assert not (tmp_path / "nowhere").exists() and (tmp_path / "file").read_text() == "x"


def test_an_earlier_run_without_a_checkpoint_is_not_offered_resume(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "front.csv").write_text("x")
    assert main(["optimize", str(_file(tmp_path)), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "no checkpoint to resume from" in err and "pass --resume" not in err
    assert sorted(p.name for p in out.iterdir()) == ["front.csv"]


class _StopError(Exception):
    pass


@pytest.mark.slow
def test_resume_continues_an_interrupted_run_to_the_same_front(tmp_path: Path) -> None:
    whole, part = tmp_path / "whole", tmp_path / "part"
    path = _file(tmp_path)
    assert main(["optimize", str(path), "--out", str(whole), "--no-plots", "--no-progress"]) == 0
    problem, run = read_problem(path)

    def stop(done: int, total: int) -> None:
        if done >= 32:
            raise _StopError

    part.mkdir()
    with pytest.raises(_StopError):
        optimize(problem, evaluations=run.evaluations, population=run.population, seed=run.seed,
                 checkpoint=part / "checkpoint.json", progress=stop)
    assert main(["optimize", str(path), "--out", str(part), "--resume", "--no-plots", "--no-progress"]) == 0
    assert (part / "front.csv").read_text() == (whole / "front.csv").read_text()
    assert (part / "evaluations.csv").read_text() == (whole / "evaluations.csv").read_text()


@pytest.mark.slow
def test_view_opens_a_design_of_the_front_by_its_index(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    front = tmp_path / "front.json"
    front.write_text(json.dumps({"variant": "3ups_pu", "front": [
        {"params": {"rb": 0.2, "rp": 0.08}}, {"params": {"rb": 0.14, "rp": 0.06}}]}))
    page = tmp_path / "design1.html"
    code = main(["view", "3ups_pu", "--front", str(front), "--index", "1", "--html", str(page)])
    assert code == 0, capsys.readouterr().err
    assert "3ups_pu+rb0.14+rp0.06" in page.read_text()
    for argv, words in (
        (["view", "3ups_pu", "--front", str(front), "--index", "2"], "0 to 1"),
        (["view", "4ups_pu", "--front", str(front), "--index", "0"], "the front's variant, 3ups_pu"),
        (["view", "3ups_pu", "--front", str(front)], "both --front"),
        (["view", "3ups_pu", "--front", str(front), "--index", "0", "--param", "rb=0.3"], "no --param"),
    ):
        code = main([*argv, "--html", str(tmp_path / "x.html")])
        err = capsys.readouterr().err
        assert code == 2 and len(err.strip().splitlines()) == 1 and words in err, err
    assert not (tmp_path / "x.html").exists()


def test_help_lists_every_file_written(capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.cli.optimize import CHECKPOINT, OUTPUTS

    assert main(["optimize", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for name in (*OUTPUTS, CHECKPOINT):
        assert name in text, name


def test_front_labels_are_few_and_apart() -> None:
    from upspu_pin.figures.design_plots import LABEL_SPACING, MAX_LABELS, labelled_points

    rng = np.random.default_rng(23)
    for trial in range(40):
        n = int(rng.integers(1, 300))
        x = np.sort(rng.random(n) ** int(rng.integers(1, 6)))  # dense clusters near 0
        y = 1.0 / (x + 0.01) + rng.random(n) * 0.01
        chosen = labelled_points(x, y)
        assert 1 <= len(chosen) <= MAX_LABELS and chosen[0] == 0, trial
        scaled = np.column_stack([(v - v.min()) / (np.ptp(v) or 1.0) for v in (x, y)])
        for a in chosen:
            for b in chosen:
                if a < b:
                    assert np.hypot(*(scaled[a] - scaled[b])) >= LABEL_SPACING, (trial, a, b)
    assert labelled_points(np.arange(5.0), np.arange(5.0)) == [0, 1, 2, 3, 4]
    assert labelled_points(np.array([]), np.array([])) == []


def test_front_plot_axes_carry_units_and_few_labels() -> None:
    pytest.importorskip("matplotlib")
    from upspu_pin.figures.design_plots import MAX_LABELS, plot_pareto_front

    F = np.column_stack([np.linspace(0, 1, 200) ** 4, 1 - np.linspace(0, 1, 200) ** 0.25])
    fig = plot_pareto_front(F, np.ones(200, bool), np.arange(200),
                            ["worst_compliance [m/N]", "installation_radius [m]"])
    ax = fig.axes[0]
    assert ax.get_xlabel() == "worst_compliance [m/N]" and ax.get_ylabel() == "installation_radius [m]"
    assert 2 <= len(ax.texts) <= MAX_LABELS


def test_objective_units_agree_with_the_indices() -> None:
    import upspu_pin as up
    from upspu_pin.description.axes import home_pose
    from upspu_pin.design.indices import _column
    from upspu_pin.design.problem import Objective

    for variant in ("3ups_pu", "6ups_ppps"):
        robot = up.load(variant)
        home = home_pose(robot)
        assert home is not None
        result = up.sweep(robot, [[home[j] for j in robot.passive_joints]], kernel="numpy")
        for model, axes in (("tsm", robot.passive_joints), ("dsm", robot.passive_joints),
                            ("kcm", ("x", "y", "z", "theta_x", "theta_y", "theta_z"))):
            for measure in ("trace", *axes):  # the unit the indices give it, from the robot's joints
                assert Objective("worst_compliance", model=model, measure=measure).unit \
                    == _column(result, model, measure)[1], (variant, model, measure)
