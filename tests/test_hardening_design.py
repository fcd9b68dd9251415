"""Issue 11, item 13: design_sweep checks everything before any work, and keeps what succeeded."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

import upspu_pin as up
import upspu_pin.batch.design as design_module
from upspu_pin.batch.design import design_sweep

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
