from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.cli import main
from upspu_pin.figures.curves import QUANTITIES, paper_curves
from upspu_pin.figures.paper_figures import (
    PAPER_FIGURES,
    figure_curves,
    plot_paper_figure,
    write_paper_figures,
)
from upspu_pin.figures.style import pyplot
from upspu_pin.paper import reference as ref

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


@pytest.fixture(scope="module")
def curves(robot: up.Robot) -> dict[float, object]:
    return figure_curves(robot)


@pytest.fixture(scope="module")
def physical(robot: up.Robot) -> object:
    return paper_curves(robot, kcm_axes="physical")


def test_default_grid_is_the_papers(curves: dict) -> None:
    c = curves[1000.0]
    assert c.z[0] == pytest.approx(0.2) and c.z[-1] == pytest.approx(1.2)
    assert c.theta2 == pytest.approx(np.radians(10.0)) and c.theta3 == 0.0
    assert np.isclose(c.z, 0.66).any()


@pytest.mark.parametrize("model", ["TSM", "KCM", "DSM"])
def test_curves_at_066_round_to_table2(curves: dict, model: str) -> None:
    values = curves[1000.0].at(0.66)[model]
    z_, tx, ty, total = ref.TABLE2[model]
    for quantity, printed in zip(("z", "theta_x", "theta_y"), (z_, tx, ty)):
        assert round(values[quantity], ref.DECIMALS) == pytest.approx(printed, abs=1e-12), quantity
    # The paper adds its 4-decimal values; the exact trace may differ by the rounding.
    assert abs(values["sum"] - total) < 1.5e-4


def test_kcm_paper_mapping_swaps_the_world_rotations(curves: dict, physical: object) -> None:
    paper = curves[1000.0]
    assert np.array_equal(paper.curve("KCM", "theta_x"), physical.curve("KCM", "theta_y"))
    assert np.array_equal(paper.curve("KCM", "theta_y"), physical.curve("KCM", "theta_x"))
    assert np.array_equal(paper.curve("KCM", "z"), physical.curve("KCM", "z"))
    # Paper's mapping at z = 0.66: "theta_x" 0.1428 (world theta_y), "theta_y" 0.1461 (world theta_x).
    i = int(np.argmin(abs(paper.z - 0.66)))
    assert round(paper.curve("KCM", "theta_x")[i], 4) == 0.1428
    assert round(paper.curve("KCM", "theta_y")[i], 4) == 0.1461


def test_physical_kcm_equals_tsm_where_the_passive_rate_is_a_world_axis(physical: object) -> None:
    # k = 1/c: KCM = Js C Js^T; passive z and theta2 move the platform along world z and about
    # world x, so those KCM entries equal the TSM's; theta3 is tilted by theta2, so its entry
    # is C[theta3, theta3] cos^2(theta2).
    c = physical
    np.testing.assert_allclose(c.curve("KCM", "z"), c.curve("TSM", "z"), rtol=1e-9)
    np.testing.assert_allclose(c.curve("KCM", "theta_x"), c.curve("TSM", "theta_x"), rtol=1e-9)
    np.testing.assert_allclose(c.curve("KCM", "theta_y"),
                               c.curve("TSM", "theta_y") * np.cos(c.theta2) ** 2, rtol=1e-9)
    np.testing.assert_allclose(c.kcm_sum, c.tsm_sum, rtol=1e-9)


def test_tsm_compliance_scales_as_one_over_k(curves: dict) -> None:
    for quantity in QUANTITIES:
        np.testing.assert_allclose(curves[2000.0].curve("TSM", quantity),
                                   curves[1000.0].curve("TSM", quantity) / 2, rtol=1e-12)


def test_dsm_is_tsm_times_sum_of_squared_singular_values(curves: dict) -> None:
    c = curves[1000.0]
    ratio = c.curve("DSM", "z") / c.curve("TSM", "z")
    for quantity in ("theta_x", "theta_y", "sum"):
        np.testing.assert_allclose(c.curve("DSM", quantity) / c.curve("TSM", quantity), ratio,
                                   rtol=1e-9)
    assert np.all(ratio > 1)


@pytest.mark.parametrize("number", sorted(PAPER_FIGURES))
def test_curves_lie_in_the_papers_axis_ranges(curves: dict, number: int) -> None:
    spec = PAPER_FIGURES[number]
    lo, hi = spec.ylim
    for model in spec.models:
        k = spec.k_tsm if model == "TSM" else 1000.0
        values = curves[k].curve(model, spec.quantity)
        assert lo <= values.min() and values.max() <= hi, (model, values.min(), values.max())
        # and they fill a fair part of it, as the paper's automatic axes suggest
    spans = [curves[spec.k_tsm if m == "TSM" else 1000.0].curve(m, spec.quantity)
             for m in spec.models]
    assert max(v.max() for v in spans) - min(v.min() for v in spans) > 0.4 * (hi - lo)


def test_figure_2_and_6_orders_of_magnitude(curves: dict) -> None:
    for model in ("TSM", "KCM"):
        v = curves[1000.0].curve(model, "z")
        assert v.min() >= 3e-4 and v.max() <= 12e-4
    v = curves[2000.0].curve("TSM", "z")
    assert v.min() >= 1.5e-4 and v.max() <= 5e-4


def test_paper_curves_needs_a_pu_passive_leg(robots: dict) -> None:
    with pytest.raises(up.ParameterError):
        paper_curves(robots["5ups_pppu"])
    with pytest.raises(up.UnknownNameError):
        paper_curves(robots["3ups_pu"], kcm_axes="sideways")


def test_paper_curves_raise_on_an_unreachable_sample(robot: up.Robot) -> None:
    with pytest.raises(up.JointLimitError):
        paper_curves(robot, z=[0.5, 0.6], theta2=np.radians(80))


def test_unknown_figure(curves: dict) -> None:
    pytest.importorskip("matplotlib")
    with pytest.raises(up.UnknownNameError):
        plot_paper_figure(9, curves)


def test_missing_matplotlib_gives_an_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(up.OutputError, match="pip install"):
        pyplot()


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == PNG
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.mark.slow
def test_write_paper_figures(tmp_path: Path, robot: up.Robot) -> None:
    pytest.importorskip("matplotlib")
    paths = write_paper_figures(tmp_path, robot=robot, kcm_axes="physical")
    assert [p.name for p in paths] == [f"fig{n}.png" for n in range(2, 9)]
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in paths)
    for path in paths:
        width, height = _png_size(path)
        assert width > 300 and height > 300


def test_write_paper_figures_needs_a_folder(tmp_path: Path) -> None:
    """A missing folder is created (test_hardening_outputs3.py); a file is refused, untouched."""
    (tmp_path / "file").write_text("x")
    with pytest.raises(up.OutputError, match="it is not a folder"):
        write_paper_figures(tmp_path / "file")
    assert (tmp_path / "file").read_text() == "x"


@pytest.mark.slow
def test_cli_writes_exactly_seven_pngs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "figs"
    assert main(["figures", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(f"fig{n}.png" for n in range(2, 9))
    assert capsys.readouterr().out.split() == [str(out / f"fig{n}.png") for n in range(2, 9)]


def test_plot_uses_the_papers_labels(curves: dict) -> None:
    pytest.importorskip("matplotlib")
    plt = pyplot()
    fig = plot_paper_figure(3, curves)
    try:
        ax = fig.axes[0]
        assert ax.get_xlabel() == "z (m)"
        assert ax.get_ylabel() == r"Compliance in $\theta_x$"
        assert [t.get_text() for t in ax.get_legend().get_texts()] == ["TSM", "KCM", "DSM"]
        texts = [t.get_text() for t in fig.texts]
        assert r"Fig. 3. Compliance in $\theta_x$." in texts
        assert any("paper's mapping" in t for t in texts)
        assert ax.get_ylim() == pytest.approx(PAPER_FIGURES[3].ylim)
    finally:
        plt.close(fig)
    fig = plot_paper_figure(7, curves)
    try:
        assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["TSM", "KCM"]
        assert "Difference" in [t.get_text() for t in fig.axes[0].texts]
    finally:
        plt.close(fig)


def _contour_levels_drawn(fig: object) -> list[float]:
    """Condition numbers of the contour lines drawn with at least one segment."""
    from matplotlib.contour import ContourSet

    out = []
    for cs in (c for c in fig.axes[0].collections if isinstance(c, ContourSet)):  # type: ignore[attr-defined]
        if cs.filled:
            continue
        for level, path in zip(cs.levels, cs.get_paths()):
            if len(path.vertices):
                out.append(float(10 ** level))
    return out


def test_readme_map_draws_contours_inside_its_condition_range(robot: up.Robot) -> None:
    """The README's map (condition number 20-32, below the default levels 100 and 1000) draws
    contours at levels inside its range, and its title says why."""
    from upspu_pin.figures.map_plot import contour_levels, plot_stiffness_map

    m = up.stiffness_map(robot, x=("passive_rx", -np.radians(30), np.radians(30), 41),
                         y=("passive_ry", -np.radians(30), np.radians(30), 41),
                         fixed={"passive_pz": 0.66}, quantity="sigma_min")
    cond = m.condition[np.isfinite(m.condition)]
    lo, hi = float(cond.min()), float(cond.max())
    assert lo > 15 and hi < 40 and hi < 100  # the README's range: no default level inside
    fig = plot_stiffness_map(m)
    try:
        drawn = _contour_levels_drawn(fig)
        assert len(drawn) >= 2 and all(lo < v < hi for v in drawn), (drawn, lo, hi)
        title = fig.axes[0].get_title()
        assert "no κ = 100, 1000 here" in title and f"{lo:.3g}" in title
    finally:
        pyplot().close(fig)
    # Requested levels inside the range are drawn as asked, with no note.
    assert contour_levels(m.condition, [25.0, 1000.0]) == ([25.0], "")
    assert contour_levels(m.condition, []) == ([], "")
    flat = np.full((3, 3), 7.0)
    assert contour_levels(flat, [100.0])[0] == [] and "constant" in contour_levels(flat, [100.0])[1]


@pytest.mark.slow
def test_cli_map_example_draws_contours(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """``upspu-pin map`` as in the README (fewer samples): the figure it saves has contours."""
    figures: list[object] = []
    import upspu_pin.figures.map_plot as map_plot

    plot = map_plot.plot_stiffness_map

    def keep(*args: object, **kwargs: object) -> object:
        fig = plot(*args, **kwargs)  # type: ignore[arg-type]
        figures.append(fig)
        return fig

    monkeypatch.setattr(map_plot, "plot_stiffness_map", keep)
    out = tmp_path / "map.png"
    assert main(["map", "3ups_pu", "--x", "passive_rx=-30deg:30deg:31", "--y", "passive_ry=-30deg:30deg:31",
                 "--fixed", "passive_pz=0.66", "--quantity", "sigma_min", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == PNG
    assert len(_contour_levels_drawn(figures[0])) >= 2
