"""Design results as labelled datasets and tables (issue 26, item 1): design sweeps, optimiser runs."""

from __future__ import annotations

import csv
import math
import sys
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from design_problems import problem_file
from upspu_pin.design.optimize import optimize
from upspu_pin.design.problem_file import read_problem
from upspu_pin.design.results import write_results
from upspu_pin.stiffness import registry

xr = pytest.importorskip("xarray")
pd = pytest.importorskip("pandas")

Q_GRID = {"z": "0.5:0.9:3", "theta2": "0:20:2deg"}


@pytest.fixture(scope="module")
def designs() -> up.DesignSweepResult:
    return up.design_sweep({"rb": [0.14, 0.18], "rp": [0.06, 0.07, 0.08]}, Q_GRID, kernel="numpy")


@pytest.mark.slow
def test_a_design_sweep_has_one_dimension_per_varied_parameter(designs: up.DesignSweepResult) -> None:
    ds = designs.to_xarray()
    assert ds.tsm_C_trace_max.dims == ("rb", "rp") and ds.kcm_C_diag_max.dims == ("rb", "rp", "twist_axis")
    assert ds.rb.values.tolist() == [0.14, 0.18] and ds.rp.attrs["units"] == "m"
    kcm = registry.get("kcm").quantities((), ())[0]
    assert ds.kcm_C_diag_max.attrs["entry_units"] == kcm.units.tolist()
    assert ds.sigma_min_min.attrs["units"] == "mixed" and ds.n_valid.attrs["units"] == "1"
    for i, summary in enumerate(designs.designs):  # rp varies fastest
        cell = ds.sel(rb=summary.params["rb"], rp=summary.params["rp"])
        assert float(cell.tsm_C_trace_max) == summary.tsm_C_trace_max, i
        np.testing.assert_array_equal(cell.kcm_C_diag_mean.values, summary.kcm_C_diag_mean)
        assert not bool(cell.failed) and str(cell.error.values) == ""
    # the same design swept alone gives the cell's worst trace
    robot = up.load("3ups_pu", rb=0.18, rp=0.07)
    alone = up.sweep(robot, up.batch.pose_grid(robot, Q_GRID), kernel="numpy")
    assert float(ds.tsm_C_trace_max.sel(rb=0.18, rp=0.07)) == float(np.nanmax(alone.tsm_C_trace))


def test_a_list_of_designs_has_one_design_dimension_and_each_designs_values(tmp_path: Path) -> None:
    result = up.design_sweep([{"rb": 0.14}, {"rb": 0.2, "m": 4}], {"z": "0.6:0.8:2"}, kernel="numpy")
    ds = result.to_xarray()
    assert ds.n_poses.dims == ("design",) and ds.m.dims == ("design",)
    assert ds.m.values.tolist() == [3, 4]  # the first design's m is the variant's, not None
    frame = result.to_dataframe()
    assert frame["m"].tolist() == [3, 4] and frame.index.name == "design"
    assert frame["kcm_C_diag_max_theta_z"].tolist() == [d.kcm_C_diag_max[5] for d in result.designs]
    assert frame.attrs["units"]["rb"] == "m" and frame.attrs["units"]["kcm_C_diag_max_z"] == "m/N"


def test_the_design_sweep_table_has_a_row_per_design(designs: up.DesignSweepResult) -> None:
    frame = designs.to_dataframe()
    assert len(frame) == 6 and list(frame.columns[:2]) == ["rb", "rp"]
    arrays = designs.as_arrays()
    for key in ("n_valid", "tsm_C_trace_max", "condition_max"):
        np.testing.assert_array_equal(frame[key].to_numpy(), arrays[key])


def test_optimiser_evaluations_and_front_are_the_files_rows(tmp_path: Path) -> None:
    pytest.importorskip("pymoo")
    problem, run = read_problem(problem_file(tmp_path))
    result = optimize(problem, evaluations=run.evaluations, population=run.population, seed=run.seed)
    out = tmp_path / "out"
    out.mkdir()
    write_results(result, out)
    for front, name in ((False, "evaluations.csv"), (True, "front.csv")):
        frame = result.to_dataframe(front=front)
        with (out / name).open() as handle:
            rows = list(csv.reader(handle))
        assert len(frame) == len(rows) - 1 > 0
        assert frame.index.tolist() == [int(r[0]) for r in rows[1:]]
        for label, column in zip(rows[0][1:], frame.columns):
            assert label.split(" [")[0] == column  # the bare name of each column
            unit = frame.attrs["units"][column]
            assert (f"[{unit}]" in label) if unit else "[" not in label
        for row, (_, values) in zip(rows[1:], frame.iterrows()):
            for text, value in zip(row[1:-2], values.iloc[:-2]):
                assert float(text) == value or (math.isnan(float(text)) and math.isnan(value))
            assert (row[-2], row[-1]) == (str(int(values["feasible"])), values["error"])
    assert result.to_dataframe(front=True).index.tolist() == result.front.tolist()


def test_without_pandas_the_error_names_the_extra(designs: up.DesignSweepResult,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(up.MissingDependencyError, match=r"upspu-pin\[xarray\]") as info:
        designs.to_dataframe()
    assert info.value.package == "pandas"
