"""``design.results``: the files of a run, the chosen design and its map, a front read back."""

from __future__ import annotations

import csv
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from design_problems import PROBLEM, problem_file
from upspu_pin.design.evaluate import evaluate_design
from upspu_pin.design.optimize import OptimizationResult, optimize
from upspu_pin.design.problem_file import read_problem
from upspu_pin.design.results import DATA_FILES, chosen_design, chosen_map, front_design, write_results
from upspu_pin.errors import ModelFileError, ParameterError

pytest.importorskip("pymoo")

def _file(tmp_path: Path, text: str = PROBLEM) -> Path:
    return problem_file(tmp_path, text)


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open() as handle:
        return list(csv.DictReader(handle))


@pytest.mark.slow
def test_the_files_hold_the_front_every_evaluation_and_the_history(tmp_path: Path) -> None:
    problem, run = read_problem(_file(tmp_path))
    result = optimize(problem, evaluations=run.evaluations, population=run.population, seed=run.seed)
    out = tmp_path / "out"
    out.mkdir()
    assert write_results(result, out) == [out / name for name in DATA_FILES]
    assert sorted(p.name for p in out.iterdir()) == sorted(DATA_FILES)  # nothing else, no litter
    every = _rows(out / "evaluations.csv")
    front = _rows(out / "front.csv")
    assert len(every) == 48 and 0 < len(front) < 48
    # The front, checked from the written evaluations alone: feasible and non-dominated, and
    # every feasible non-dominated row is in it.
    worst, radius = "worst_compliance [sum of m/N and rad/(N·m)]", "installation_radius [m]"
    assert list(every[0])[:5] == ["index", "rb [m]", "rp [m]", worst, radius]  # every column's unit
    assert list(every[0])[5:] == ["constraint_leg_clearance [m]", "feasible", "error"]
    F = np.array([[float(r[worst]), float(r[radius])] for r in every])
    ok = np.array([r["feasible"] == "1" for r in every])
    assert 0 < ok.sum() < 48  # the clearance bound cuts some designs
    dominated = [bool(((F[ok] <= f).all(axis=1) & (F[ok] < f).any(axis=1)).any()) for f in F]
    expected = {i for i in range(48) if ok[i] and not dominated[i]}
    assert {int(r["index"]) for r in front} <= expected
    assert {tuple(F[i]) for i in expected} == {tuple(F[int(r["index"])]) for r in front}
    # front.json agrees with front.csv, and a design re-evaluated from its parameters has its objectives.
    data = json.loads((out / "front.json").read_text())
    assert data["parameters"] == ["rb", "rp"] and len(data["front"]) == len(front)
    for i, row in enumerate(front):
        assert data["front"][i]["index"] == int(row["index"])
        assert float(row["rb [m]"]) == data["front"][i]["params"]["rb"]
    variant, params = front_design(out / "front.json", 0)
    assert variant == "3ups_pu" and data["front"][0]["view"].startswith("upspu-pin view 3ups_pu --param rb=")
    rb, rp = params["rb"], params["rp"]
    assert isinstance(rb, float) and isinstance(rp, float)
    again = evaluate_design(problem, [rb, rp])
    np.testing.assert_allclose(again.objectives, [float(front[0][worst]), float(front[0][radius])],
                               rtol=1e-12)
    assert [o["unit"] for o in data["objectives"]] == ["sum of m/N and rad/(N·m)", "m"]
    assert data["parameter_units"] == {"rb": "m", "rp": "m"}
    history = json.loads((out / "history.json").read_text())
    assert [h["evaluations"] for h in history] == [16, 32, 48]


def _fake(F: np.ndarray, front: list[int], senses: tuple[str, ...]) -> OptimizationResult:
    objectives = tuple(SimpleNamespace(sense=s) for s in senses)
    return SimpleNamespace(problem=SimpleNamespace(objectives=objectives), objectives=F,  # type: ignore[return-value]
                           front=np.array(front, dtype=int))


def test_the_chosen_design_is_the_front_point_nearest_the_ideal() -> None:
    F = np.array([[0.0, 1.0], [1.0, 10.0], [0.5, 9.0], [0.1, 2.0], [9.0, 0.0]])
    result = _fake(F, [0, 1, 2, 3], ("min", "max"))
    # scaled to the front's ranges (0..1 and 1..10, maximised): (0.5, 9) is at (0.5, 1/9), the nearest.
    assert chosen_design(result) == 2
    result = _fake(F, [0, 1], ("min", "max"))
    assert chosen_design(result) in (0, 1)


def test_the_chosen_design_of_an_empty_front_is_an_error() -> None:
    result = _fake(np.zeros((3, 2)), [], ("min", "min"))
    with pytest.raises(ParameterError, match="feasible design"):
        chosen_design(result)
    assert chosen_map(result) is None  # nothing to map, no error


def test_the_chosen_map_says_what_it_is(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    import upspu_pin.figures.design_plots as design_plots
    from upspu_pin.figures.maps import stiffness_map

    problem, _ = read_problem(_file(tmp_path))
    result = optimize(problem, evaluations=16, population=8, seed=2)
    chosen = chosen_map(result)
    assert chosen is not None and chosen.index == chosen_design(result)
    assert chosen.robot.params is not None and chosen.robot.params.rb == result.design(chosen.index)["rb"]
    # the two widest axes of the task workspace (z spans 0.4 m of its stroke, theta2 and theta3 40 deg)
    assert {chosen.x[0], chosen.y[0]} <= set(chosen.robot.passive_joints) and chosen.x[0] != chosen.y[0]
    assert chosen.x[3] == chosen.y[3] == 41 and chosen.x[1] < chosen.x[2] and chosen.y[1] < chosen.y[2]
    titles: list[str] = []
    monkeypatch.setattr(design_plots, "save_png", lambda fig, path: titles.append(fig.axes[0].get_title()))
    drawn = stiffness_map(chosen.robot, x=chosen.x, y=chosen.y, fixed=chosen.fixed, quantity=chosen.quantity)
    design_plots.save_chosen_map(drawn, tmp_path / "chosen_map.png", title=chosen.title)
    title = titles[0]
    assert title.startswith("Chosen design (the front's design nearest the ideal point; evaluation "), title
    assert "\nrb = " in title and " m, rp = " in title and "TSM compliance" in title, title
    assert "3ups_pu+" not in title  # not the generated design name


def test_a_front_is_read_back_by_index_and_a_bad_one_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "front.json"
    path.write_text(json.dumps({"variant": "3ups_pu", "front": [
        {"params": {"rb": 0.2, "rp": 0.08}}, {"params": {"rb": 0.14, "m": 4, "passive": "ppps"}}]}))
    assert front_design(path, 1) == ("3ups_pu", {"rb": 0.14, "m": 4, "passive": "ppps"})
    assert front_design(str(path), 0) == ("3ups_pu", {"rb": 0.2, "rp": 0.08})
    for index, words in ((2, "0 to 1"), (-1, "0 to 1"), (True, "0 to 1")):
        with pytest.raises(ParameterError, match=words):
            front_design(path, index)
    for text, words in (("[1]", "expected an object"), ("{", "not JSON"),
                        ('{"variant": "3ups_pu", "front": [{"params": {"rb": [1]}}]}', "rb is a list"),
                        ('{"variant": "3ups_pu", "front": [{"params": {"rb": true}}]}', "rb is a bool"),
                        ("[" * 100_000 + "]" * 100_000, "nested too deep")):
        path.write_text(text)
        with pytest.raises(ModelFileError, match=words):
            front_design(path, 0)
    path.write_text('{"variant": "3ups_pu", "front": []}')
    with pytest.raises(ParameterError, match="it is empty"):
        front_design(path, 0)


def test_threads_read_the_same_front(tmp_path: Path) -> None:
    from concurrent.futures import ThreadPoolExecutor

    path = tmp_path / "front.json"
    path.write_text(json.dumps({"variant": "3ups_pu", "front": [
        {"params": {"rb": 0.1 + i / 1000, "rp": 0.08}} for i in range(50)]}))
    serial = [front_design(path, i % 50) for i in range(400)]
    with ThreadPoolExecutor(4) as pool:
        assert list(pool.map(lambda i: front_design(path, i % 50), range(400))) == serial
