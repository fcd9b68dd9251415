"""The model registry: one declaration per model, read by everything that lists models.

A model registered here, in this file only, shows up in a sweep and a
reduction, in ``upspu-pin stiffness --json``, in a map, as a design objective
and as a viewer ellipsoid. Every registered model's sweep equals its own
per-pose function.
"""

from __future__ import annotations

import json
from collections.abc import Iterator

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.cli import main
from upspu_pin.design.evaluate import evaluate_design, evaluate_designs
from upspu_pin.design.problem import DesignProblem, Objective, Parameter
from upspu_pin.stiffness import registry
from upspu_pin.viewer.ellipsoids import compliance_ellipsoids

PAPER = np.array([0.66, np.radians(10.0), 0.0])
#: The direction of the extra model: along x and theta_y, [linear; angular].
U = np.array([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]) / np.sqrt(2.0)


def _along(robot: up.Robot, q: np.ndarray, p: up.ModelParameters) -> up.ModelValue:
    """The KCM's compliance along U, as a rank-one 6 x 6 Cartesian compliance (uᵀCu) u uᵀ."""
    kcm = up.kinetostatic_compliance(robot, q, c=p.c)
    return up.ModelValue(float(U @ kcm.C @ U) * np.outer(U, U), None, kcm)


ALONG = up.Model("along", "KCM compliance along a direction", "cartesian", ("c",), _along, stiffness=False)


@pytest.fixture
def along() -> Iterator[up.Model]:
    with up.registered(ALONG) as model:
        yield model


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


def _poses(robot: up.Robot, count: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(0.6, 0.75, count), rng.uniform(-0.25, 0.25, count),
                            rng.uniform(-0.25, 0.25, count)])


def _reference(robot: up.Robot, q: np.ndarray) -> float:
    return float(U @ up.kinetostatic_compliance(robot, q).C @ U)


def test_a_new_model_is_swept_and_reduced(robot: up.Robot, along: up.Model) -> None:
    q = _poses(robot, 40)
    result = up.sweep(robot, q, models=("along",), kernel="numpy")
    assert result.models == ("tsm", "kcm", "dsm", "along")
    expected = np.array([np.trace(_along(robot, qi, up.ModelParameters()).C) for qi in q])
    assert np.array_equal(result["along_C_trace"], expected)  # the per-pose function's own numbers
    assert np.allclose(expected, [_reference(robot, qi) for qi in q], rtol=1e-14, atol=0)
    assert result["along_C_diag"].shape == (40, 6) and not result["along_failed"].any()
    reduction = up.sweep_reduce(robot, q, quantities=("along_C_trace",), kernel="numpy")
    assert reduction["along_C_trace"].max == expected.max()
    assert reduction["along_C_trace"].min == expected.min()
    assert reduction["along_C_trace"].unit == "mixed"


def test_a_new_model_is_in_stiffness_json(along: up.Model, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["stiffness", "3ups_pu", "--q", "0.66", "10deg", "0", "--models", "along", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    C = np.array(payload["along"]["C"])
    assert payload["along"]["axes"] == list(up.TWIST_AXES)
    assert np.trace(C) == pytest.approx(_reference(up.load("3ups_pu"), PAPER), rel=1e-14)
    assert payload["units"]["along.C"] == payload["units"]["kcm.C"]


def test_a_new_model_is_mapped(robot: up.Robot, along: up.Model) -> None:
    m = up.stiffness_map(robot, x=("theta2", -0.2, 0.2, 3), y=("z", 0.62, 0.7, 2), quantity="along_C_trace")
    q = np.array([0.62, -0.2, 0.0])
    assert m.values[0, 0] == pytest.approx(_reference(robot, q), rel=1e-14)
    assert m.label.startswith("ALONG")
    diag = up.stiffness_map(robot, x=("theta2", -0.2, 0.2, 3), y=("z", 0.62, 0.7, 2),
                            quantity="along_C_diag:theta_y")
    assert diag.values[0, 0] == pytest.approx(_reference(robot, q) / 2, rel=1e-15)


def test_a_new_model_is_a_design_objective(robot: up.Robot, along: up.Model) -> None:
    q = _poses(robot, 6)
    problem = DesignProblem("3ups_pu", (Parameter("rb", 0.12, 0.2),),
                            (Objective("worst_compliance", model="along"),), q)
    assert problem.objectives[0].unit == "sum of m/N and rad/(N·m)"
    evaluation = evaluate_design(problem, [0.16])
    expected = max(_reference(robot, qi) for qi in q)
    assert evaluation.objectives[0] == pytest.approx(expected, rel=1e-14)
    # Many designs: a model computed per pose is swept by each design's own robot, the same bits.
    together = evaluate_designs(problem, np.array([[0.16], [0.13]]))
    assert together[0].objectives.tobytes() == evaluation.objectives.tobytes()


def test_a_new_model_is_an_ellipsoid(robot: up.Robot, along: up.Model) -> None:
    translational, rotational = compliance_ellipsoids(robot, PAPER, models=("along",))
    value = _reference(robot, PAPER)
    assert translational.model == "along"
    assert translational.eigenvalues[0] == pytest.approx(value / 2, rel=1e-12)
    assert rotational.eigenvalues[0] == pytest.approx(value / 2, rel=1e-12)
    assert translational.shape == "needle"  # rank one in each block


def test_an_unregistered_model_is_gone(robot: up.Robot) -> None:
    with up.registered(ALONG):
        assert "along" in registry.model_names()
    assert "along" not in registry.model_names()
    with pytest.raises(up.UnknownNameError, match=r"along.*tsm, kcm, dsm"):
        up.sweep(robot, PAPER[None], models=("along",))
    with pytest.raises(up.ParameterError, match="not registered yet"):
        up.register(registry.get("tsm"))


@pytest.mark.parametrize("name", registry.model_names())
def test_every_sweep_route_equals_the_model_s_own_function(robot: up.Robot, name: str) -> None:
    """The registry's per-pose function is the reference; the numpy kernel and the fallback agree."""
    model = registry.get(name)
    q = _poses(robot, 12, seed=11)
    parameters = up.ModelParameters(force=(3.0, -2.0, -40.0), moment=(0.5, 0.0, 0.2))
    result = up.sweep(robot, q, models=(name,), kernel="numpy", full=True, force=parameters.force,
                      moment=parameters.moment)
    assert result.valid.all()
    for i, qi in enumerate(q):
        value = model.evaluate(robot, qi, parameters)
        scale = np.abs(value.C).max()
        assert np.abs(result[f"{name}_C"][i] - value.C).max() <= 1e-12 * scale
        assert result[f"{name}_C_trace"][i] == pytest.approx(np.trace(value.C), rel=1e-12)
        if value.K is not None:
            assert np.abs(result[f"{name}_K"][i] - value.K).max() <= 1e-12 * np.abs(value.K).max()
        if not model.kernels:  # the fallback calls the very function: the same bits
            assert np.array_equal(result[f"{name}_C"][i], value.C)


def test_a_pose_a_model_refuses_is_flagged(robot: up.Robot) -> None:
    """The CCT under a load that buckles the structure: NaN and the model's flag, not a silent NaN."""
    q = np.array([PAPER, PAPER])
    result = up.sweep(robot, q, models=("cct",), kernel="numpy", force=(0.0, 0.0, -1e9))
    assert result.valid.all() and result["cct_failed"].all()
    assert np.isnan(result["cct_C_trace"]).all()
    assert not np.isnan(result.tsm_C_trace).any()


def test_the_request_is_one_object(robot: up.Robot) -> None:
    request = up.SweepRequest(models=("ksm",), k=2000.0, kernel="numpy", workers=1)
    a = up.sweep(robot, PAPER[None], request)
    b = up.sweep(robot, PAPER[None], models=("ksm",), k=2000.0, kernel="numpy", workers=1)
    assert np.array_equal(a["ksm_C_diag"], b["ksm_C_diag"]) and a.models == b.models
    c = up.sweep(robot, PAPER[None], request, k=4000.0)
    assert c.tsm_C_trace[0] == pytest.approx(a.tsm_C_trace[0] / 2, rel=1e-14)
    with pytest.raises(up.UnknownNameError, match=r"sweep option.*kernel"):
        up.sweep(robot, PAPER[None], kernal="numpy")
    with pytest.raises(up.UnknownNameError, match="kernel"):
        up.SweepRequest(kernel="fortran")


def test_a_model_swept_per_pose_is_nan_at_invalid_poses(robot: up.Robot) -> None:
    """An invalid pose (outside the joint limits, or singular) is NaN in every model, by ``valid``."""
    q = np.array([PAPER, [5.0, 0.0, 0.0], PAPER])
    result = up.sweep(robot, q, models=("ksm", "vjm"), kernel="numpy")
    assert result.valid.tolist() == [True, False, True]
    for name in ("ksm", "vjm"):
        assert np.isnan(result[f"{name}_C_diag"][1]).all() and np.isnan(result[f"{name}_C_trace"][1])
        assert not np.isnan(result[f"{name}_C_trace"][[0, 2]]).any()
        assert not result[f"{name}_failed"].any()  # invalid, not refused by the model


def test_the_docs_table_lists_every_model() -> None:
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "models.md").read_text()
    rows = [line.split("|")[1:-1] for line in text.splitlines() if line.startswith("| `")]
    table = {cells[0].strip().strip("`"): [c.strip() for c in cells[1:]] for cells in rows}
    for model in registry.models():
        assert model.name in table, f"docs/models.md does not list {model.name}"
        title, space, needs, kernels = table[model.name]
        assert (title, space, needs) == (model.title, model.space, ", ".join(model.needs))
        assert kernels == (", ".join(model.kernels) or "per pose (`batch/fallback.py`)")
    assert set(table) == set(registry.model_names())


def _fast_routes(robot: up.Robot, q: np.ndarray, name: str) -> dict[str, np.ndarray]:
    """The per-pose fast path's compliance of a kernel model (``stiffness_models``)."""
    models = up.stiffness_models(robot, q)
    return {"tsm": models.tsm.C, "kcm": models.kcm.C, "dsm": models.dsm.C}[name]


@pytest.mark.parametrize("name", registry.kernel_models())
def test_the_per_pose_fast_path_equals_each_kernel_model(robot: up.Robot, name: str) -> None:
    model = registry.get(name)
    for qi in _poses(robot, 20, seed=5):
        reference = model.evaluate(robot, qi, up.ModelParameters()).C
        assert np.abs(_fast_routes(robot, qi, name) - reference).max() <= 1e-12 * np.abs(reference).max()


@pytest.mark.slow
@pytest.mark.parametrize("name", registry.kernel_models())
def test_the_numba_kernel_equals_each_kernel_model(robot: up.Robot, name: str) -> None:
    pytest.importorskip("numba")
    model = registry.get(name)
    q = _poses(robot, 50, seed=9)
    result = up.sweep(robot, q, kernel="numba", full=True, k=[900.0, 1000.0, 1200.0])
    parameters = up.ModelParameters(k=[900.0, 1000.0, 1200.0])
    for i, qi in enumerate(q):
        reference = model.evaluate(robot, qi, parameters).C
        assert np.abs(result[f"{name}_C"][i] - reference).max() <= 1e-12 * np.abs(reference).max()


def test_a_name_given_to_another_model_gets_that_model_s_columns(robot: up.Robot) -> None:
    from upspu_pin.batch.export import columns

    def joint_along(robot: up.Robot, q: np.ndarray, p: up.ModelParameters) -> up.ModelValue:
        tsm = up.traditional_stiffness(robot, q, k=p.k)
        return up.ModelValue(tsm.C, tsm.K, tsm)

    joint = up.Model("along", "the TSM under the same name", "joint", ("k",), joint_along)
    names = {}
    for model in (ALONG, joint):  # the same name, the same kind of sweep, one after the other
        with up.registered(model):
            result = up.sweep(robot, PAPER[None, :], models=("along",), kernel="numpy")
            names[model.space] = [name for name, _, _ in columns(result) if name.startswith("along_C_diag")]
    assert names["cartesian"] == [f"along_C_diag_{a}" for a in registry.TWIST_AXES]
    assert names["joint"] == [f"along_C_diag_{j}" for j in robot.passive_joints]
