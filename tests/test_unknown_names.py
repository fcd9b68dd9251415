"""Issue 22, item 4: every place that takes a model, objective, measure or quantity by name.

An unknown name (or a value that is no name at all) raises
:class:`~upspu_pin.errors.UnknownNameError` listing the valid choices, never a
silent default, an ``AttributeError`` or a ``KeyError`` of ours.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.cli import main
from upspu_pin.cli._extra_models import parse_models
from upspu_pin.design.indices import (
    compliance_measures,
    compliance_unit,
    indices_from_sweep,
    workspace_indices,
)
from upspu_pin.design.problem import Constraint, DesignProblem, Objective, Parameter
from upspu_pin.figures.curves import paper_curves
from upspu_pin.viewer.ellipsoids import cartesian_compliances, check_models

HOME = [0.66, np.radians(10.0), 0.0]
ARM = """<robot name="one">
  <link name="base"/><link name="tip"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="tip"/><axis xyz="0 0 1"/>
    <origin xyz="0 0 0.1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def robot() -> up.Robot:
    return up.load("3ups_pu")


def _poses() -> np.ndarray:
    return np.array([HOME, [0.7, 0.0, 0.05]])


def _problem(**changes: object) -> DesignProblem:
    fields: dict[str, object] = {
        "variant": "3ups_pu",
        "parameters": (Parameter("rb", 0.1, 0.3),),
        "objectives": (Objective("worst_compliance"),),
        "workspace": _poses(),
    }
    return DesignProblem(**(fields | changes))  # type: ignore[arg-type]


def _hybrid_map(robot: up.Robot, tmp: Path, name: object) -> object:
    path = tmp / "one.urdf"
    path.write_text(ARM)
    hybrid = up.mount(robot, path, joint_stiffness=10.0)
    return up.hybrid_stiffness_map(hybrid, x=("z", 0.6, 0.7, 2), y=("rx", 0.0, 0.1, 2),
                                   quantity=name)  # type: ignore[arg-type]


Case = Callable[[up.Robot, Path, object], object]

#: Every place that dispatches on a model, objective, measure or quantity name.
CASES: dict[str, Case] = {
    "viewer-models": lambda r, t, n: cartesian_compliances(r, HOME, models=[n]),  # type: ignore[list-item]
    "viewer-check-models": lambda r, t, n: check_models([n]),  # type: ignore[list-item]
    "indices-model": lambda r, t, n: workspace_indices(r, _poses(), model=n, kernel="numpy"),  # type: ignore[arg-type]
    "indices-measure": lambda r, t, n: workspace_indices(r, _poses(), measure=n, kernel="numpy"),  # type: ignore[arg-type]
    "sweep-indices-model": lambda r, t, n: indices_from_sweep(up.sweep(r, _poses(), kernel="numpy"),
                                                              model=n),  # type: ignore[arg-type]
    "compliance-measures": lambda r, t, n: compliance_measures(n, r.passive_joints),  # type: ignore[arg-type]
    "compliance-unit": lambda r, t, n: compliance_unit(n, "trace"),  # type: ignore[arg-type]
    "compliance-unit-measure": lambda r, t, n: compliance_unit("kcm", n),  # type: ignore[arg-type]
    "objective": lambda r, t, n: _problem(objectives=(Objective(n),)),  # type: ignore[arg-type]
    "objective-model": lambda r, t, n: _problem(objectives=(Objective("worst_compliance", model=n),)),  # type: ignore[arg-type]
    "objective-measure": lambda r, t, n: _problem(objectives=(Objective("worst_compliance", measure=n),)),  # type: ignore[arg-type]
    "constraint": lambda r, t, n: _problem(constraints=(Constraint(n, 0.0),)),  # type: ignore[arg-type]
    "cli-extra-models": lambda r, t, n: parse_models([n]),  # type: ignore[list-item]
    "frequencies-stiffness": lambda r, t, n: up.natural_frequencies(r, HOME, stiffness=n),  # type: ignore[arg-type]
    "frequency-map-stiffness": lambda r, t, n: up.frequency_map(r, _poses(), stiffness=n),  # type: ignore[arg-type]
    "map-quantity": lambda r, t, n: up.stiffness_map(r, x=("z", 0.6, 0.7, 2), y=("rx", 0.0, 0.1, 2),
                                                     quantity=n),  # type: ignore[arg-type]
    "paper-curve-model": lambda r, t, n: paper_curves(r, z=[0.66]).curve(n, "C_trace"),  # type: ignore[arg-type]
    "paper-kcm-axes": lambda r, t, n: paper_curves(r, z=[0.66], kcm_axes=n),  # type: ignore[arg-type]
    "hybrid-map-quantity": _hybrid_map,
}


@pytest.mark.parametrize("name", ["bogus", 3])
@pytest.mark.parametrize("case", CASES, ids=str)
def test_an_unknown_name_lists_the_choices(robot: up.Robot, tmp_path: Path, case: str, name: object) -> None:
    with pytest.raises(up.UnknownNameError) as info:
        CASES[case](robot, tmp_path, name)
    err = info.value
    assert err.name == str(name)
    assert err.choices and str(name) not in err.choices
    assert str(name) in str(err) and err.choices[0] in str(err)


@pytest.mark.parametrize("argv", [
    ["stiffness", "3ups_pu", "--q", "0.66", "0.17", "0", "--models", "bogus"],
])
def test_the_cli_names_the_unknown_model(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bogus" in err[0] and "ksm" in err[0]
