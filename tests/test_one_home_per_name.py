"""Issue 22, item 4: one meaning per word, one home per name.

A public function or class name is defined in one module only (the
exceptions are the interfaces that many modules implement on purpose, and
the names listed in ``NOT_YET`` that are still to be looked at), and the
words that had two meanings have one.
"""

from __future__ import annotations

import ast
import importlib.util
from collections import defaultdict
from pathlib import Path

import pytest

import upspu_pin

SRC = Path(upspu_pin.__file__).resolve().parent

#: Names that several modules implement as one interface: each CLI module's
#: ``add_parser``/``run``, each batch kernel's ``evaluate``/``jacobians``,
#: each export module's ``write_csv``/``write_npz``/``columns`` (the same
#: meaning for another result type), the two ``main`` entry points.
INTERFACES = {"add_parser", "run", "evaluate", "jacobians", "write_csv", "write_npz", "columns", "main"}
#: Shared names not looked at yet (kernel-private twins of public functions and the like).
NOT_YET = {"assemble", "forward_kinematics", "platform_jacobian", "resolve_axis", "rigid_jacobian",
           "singular"}


def _homes() -> dict[str, set[str]]:
    homes: dict[str, set[str]] = defaultdict(set)
    for path in sorted(SRC.rglob("*.py")):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.FunctionDef | ast.ClassDef) and not node.name.startswith("_"):
                homes[node.name].add(str(path.relative_to(SRC)))
    return homes


@pytest.mark.slow
def test_a_public_name_has_one_home() -> None:
    allowed = INTERFACES | NOT_YET
    shared = {name: sorted(where) for name, where in _homes().items()
              if len(where) > 1 and name not in allowed}
    assert not shared, shared


@pytest.mark.slow
def test_the_renamed_names_have_one_home_each() -> None:
    homes = _homes()
    assert homes["evaluate_designs"] == {"design/evaluate.py"}  # the optimiser's designs of a DesignProblem
    assert homes["summarize_designs"] == {"design/sweep.py"}  # a design sweep's chunk
    assert homes["check_poses"] == {"batch/budget.py"}  # a pose count against the limit
    assert homes["checked_poses"] == {"batch/poses.py"}  # a pose array, checked
    assert homes["per_leg"] == {"mechanics/actuators.py"}  # check a k or c and spread it over the legs
    assert homes["scalar_or_list"] == {"cli/options.py"}


def test_design_sweeps_live_in_design() -> None:
    assert importlib.util.find_spec("upspu_pin.batch.design") is None
    assert importlib.util.find_spec("upspu_pin.design.sweep") is not None
    assert upspu_pin.design_sweep.__module__ == "upspu_pin.design.sweep"


@pytest.mark.slow
def test_workspace_means_task_poses_and_scratch_means_scratch() -> None:
    assert importlib.util.find_spec("upspu_pin.description.workspace") is None
    methods = {
        node.name
        for path in SRC.rglob("*.py")
        for cls in ast.walk(ast.parse(path.read_text())) if isinstance(cls, ast.ClassDef)
        for node in cls.body if isinstance(node, ast.FunctionDef)
    }
    assert "workspace" not in methods  # scratch space is .scratch(); DesignProblem.workspace is task poses
    robot = upspu_pin.load("3ups_pu")
    with robot.scratch() as ws:
        assert ws.model.nq == robot.model.nq
    with robot.chain().scratch() as data:
        assert data is not None
