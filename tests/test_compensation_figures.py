"""The plot of the deflection along a path before and after compensation (figures/compensation_plot.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.figures import plot_compensation, save_compensation_plot
from upspu_pin.figures.compensation_plot import FLOOR

pytest.importorskip("matplotlib")


@pytest.fixture(scope="module")
def result() -> up.Compensation:
    t = np.linspace(0, 2 * np.pi, 10, endpoint=False)
    path = np.c_[0.8 + 0.05 * np.sin(t), 0.2 * np.cos(t), 0.2 * np.sin(t)]
    return up.compensate(up.load("3ups_pu"), path, wrench=(20, -10, -100, 0.1, 0.2, 0.05))


@pytest.mark.slow
def test_the_plot_draws_the_errors_before_and_after(result: up.Compensation) -> None:
    fig = plot_compensation(result, title="circle")
    assert result.uncompensated is not None
    position, rotation = fig.axes
    before, after = (line.get_ydata() for line in position.get_lines())
    np.testing.assert_allclose(before, np.linalg.norm(result.uncompensated[:, :3], axis=1))
    np.testing.assert_allclose(after, np.maximum(np.linalg.norm(result.residual[:, :3], axis=1), FLOOR))
    before, _ = (line.get_ydata() for line in rotation.get_lines())
    np.testing.assert_allclose(before, np.linalg.norm(result.uncompensated[:, 3:], axis=1))
    assert position.get_yscale() == "log" and "[m]" in position.get_ylabel()
    assert "[rad]" in rotation.get_ylabel()


@pytest.mark.slow
def test_plain_arrays_and_bad_ones(result: up.Compensation, tmp_path: Path) -> None:
    assert result.uncompensated is not None
    fig = plot_compensation(uncompensated=result.uncompensated, residual=np.zeros((10, 6)))
    _, after = (line.get_ydata() for line in fig.axes[0].get_lines())
    assert (after == FLOOR).all()  # an exact 0 at the floor, not dropped from the log axis
    with pytest.raises(up.ParameterError):
        plot_compensation(uncompensated=result.uncompensated, residual=np.zeros((9, 6)))
    with pytest.raises(up.ParameterError):
        plot_compensation(uncompensated=np.full((10, 6), np.nan), residual=np.zeros((10, 6)))
    with pytest.raises(up.ParameterError):
        plot_compensation(residual=np.zeros((10, 6)))
    out = tmp_path / "errors.png"
    save_compensation_plot(result, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
