"""Design synthesis: the criteria a designer optimises over a task workspace.

* :mod:`~upspu_pin.design.indices`: global stiffness and condition indices
  from one batch sweep (:func:`workspace_indices`);
* :mod:`~upspu_pin.design.clearance`: leg–leg and leg–column clearance and
  the installation-space radius (:func:`clearances`, or the radius alone: :func:`installation_radius`);
* :mod:`~upspu_pin.design.problem`: a design problem as data
  (:class:`DesignProblem`: parameters with bounds, objectives, constraints,
  task workspace), checked when built;
* :mod:`~upspu_pin.design.evaluate`: one design's figures
  (:func:`evaluate_design`), many in-process or on Dask;
* :mod:`~upspu_pin.design.builder`: a design's robot, fast (moved attachment
  points) when the problem allows it (:func:`design_robot`);
* :mod:`~upspu_pin.design.optimize`: NSGA-II, SMS-EMOA, differential evolution
  or a GA (pymoo, the ``design`` extra), seeded, checkpointed and resumable
  (:func:`optimize`);
* :mod:`~upspu_pin.design.polish`: the optimiser's bound repair and the local
  polish of its front (:func:`~upspu_pin.design.polish.polish_front`);
* :mod:`~upspu_pin.design.problem_file`: a problem from a TOML file (:func:`read_problem`);
* :mod:`~upspu_pin.design.sweep`: design sweeps, a grid of designs each over a
  pose grid reduced to summary figures (:func:`design_sweep`,
  :class:`DesignSweepResult`), in-process or on a Dask cluster.

See ``docs/design.md`` for what each index means and its source.
"""

from upspu_pin.design.builder import PLACEMENT_PARAMETERS, design_robot
from upspu_pin.design.clearance import Clearance, clearances, installation_radius, segment_distance
from upspu_pin.design.evaluate import DesignEvaluation, evaluate_design, evaluate_designs
from upspu_pin.design.indices import (
    WorkspaceIndices,
    compliance_models,
    indices_from_sweep,
    workspace_indices,
)
from upspu_pin.design.optimize import ALGORITHMS, OptimizationResult, optimize, pareto_front
from upspu_pin.design.problem import CONSTRAINTS, OBJECTIVES, Constraint, DesignProblem, Objective, Parameter
from upspu_pin.design.problem_file import RunOptions, read_problem
from upspu_pin.design.sweep import DesignSummary, DesignSweepResult, design_sweep

__all__ = [
    "ALGORITHMS",
    "CONSTRAINTS",
    "OBJECTIVES",
    "PLACEMENT_PARAMETERS",
    "Clearance",
    "Constraint",
    "DesignEvaluation",
    "DesignProblem",
    "DesignSummary",
    "DesignSweepResult",
    "Objective",
    "OptimizationResult",
    "Parameter",
    "RunOptions",
    "WorkspaceIndices",
    "clearances",
    "compliance_models",
    "design_robot",
    "design_sweep",
    "evaluate_design",
    "evaluate_designs",
    "indices_from_sweep",
    "installation_radius",
    "optimize",
    "pareto_front",
    "read_problem",
    "segment_distance",
    "workspace_indices",
]
