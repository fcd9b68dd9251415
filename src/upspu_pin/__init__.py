"""upspu_pin: stiffness models of the nUPS-PU family of parallel manipulators, with Pinocchio.

The public API:

* :func:`load` a variant (see :data:`VARIANTS`), a URDF or a xacro file;
  :func:`generate_urdf` makes URDFs of the family with any parameters;
* :func:`inverse_kinematics`, :func:`forward_kinematics`, :func:`closure_residual`;
* :func:`platform_jacobian`, :func:`parallel_jacobians`, :func:`constraint_jacobian`;
* the paper's models: :func:`traditional_stiffness` (TSM),
  :func:`kinetostatic_compliance` (KCM), :func:`dexterous_stiffness` (DSM), and
  all three at once with :func:`stiffness_models`;
* beyond the paper: :func:`kinetostatic_stiffness` (KSM, a compliant passive
  leg), :func:`congruence_stiffness` (CCT, stiffness under load),
  :func:`virtual_joint_stiffness` (VJM, link flexibility) and the nonlinear
  statics :func:`loaded_equilibrium`;
* the model registry (:mod:`upspu_pin.stiffness.registry`): every model
  declared once; :func:`register` a :class:`Model` of your own and every
  sweep, map, design objective and the viewer know it;
* :func:`sweep` evaluates the models over millions of poses (numba kernel
  with the ``fast`` extra, numpy otherwise) on every core, streaming to CSV,
  NPZ or Zarr, :func:`sweep_reduce` reduces them without storing them,
  :func:`sweep_to_zarr` writes them to a Zarr store here or chunk by chunk on
  a Dask cluster, :func:`design_sweep` over a grid
  of designs, in-process or on a Dask cluster (``dask`` extra);
* design synthesis: :func:`natural_frequencies` and :func:`self_weight_deflection`
  from Pinocchio's dynamics, :func:`workspace_indices` (worst/mean compliance,
  GCI) and :func:`clearances` over a task workspace, :func:`optimize` (NSGA-II,
  the ``design`` extra) over a :class:`DesignProblem`;
* hybrid machines: :func:`mount` a serial arm (example-robot-data or any
  URDF) on the platform; :func:`tool_compliance` at the tool tip,
  :func:`compare_with_arm_alone`, :func:`hybrid_equilibrium`;
* accuracy: :func:`calibrate` the stiffness from :class:`Measurements`
  (:func:`read_measurements`), :func:`plan_measurements` (where to measure),
  :func:`compensate` a path's deflection under a process load,
  :func:`place_path` where it deflects least;
* :class:`Viewer`, a meshcat viewer of the pose and the compliance ellipsoids;
* the paper's figures and stiffness maps: :func:`write_paper_figures`,
  :func:`stiffness_map` (matplotlib is imported only to draw).

Units are SI. Cartesian 6-vectors are [linear; angular] (Pinocchio's order),
expressed in ``LOCAL_WORLD_ALIGNED`` at the platform centre.
"""

from importlib import metadata as _metadata

from upspu_pin.accuracy import (
    Calibration,
    Compensation,
    Identifiability,
    MeasurementPlan,
    Measurements,
    Placement,
    calibrate,
    candidate_table,
    compensate,
    measurement_table,
    place_path,
    plan_measurements,
    read_measurements,
    simulate_measurements,
    write_measurements,
)
from upspu_pin.batch import (
    SweepReduction,
    SweepRequest,
    SweepResult,
    WriteSummary,
    sweep,
    sweep_reduce,
    sweep_to_zarr,
)
from upspu_pin.description.generate import generate_urdf
from upspu_pin.description.load import load
from upspu_pin.description.parameters import PASSIVE_CODES, DesignParameters
from upspu_pin.description.registry import VARIANTS, Variant
from upspu_pin.description.robot import Leg, PassiveChain, Robot
from upspu_pin.design import (
    Clearance,
    Constraint,
    DesignProblem,
    DesignSweepResult,
    Objective,
    OptimizationResult,
    Parameter,
    WorkspaceIndices,
    clearances,
    design_sweep,
    indices_from_sweep,
    optimize,
    workspace_indices,
)
from upspu_pin.dynamics import (
    FrequencyMap,
    GravityLoad,
    NaturalFrequencies,
    ReducedMass,
    SelfWeightDeflection,
    SelfWeightMap,
    frequency_map,
    gravity_load,
    natural_frequencies,
    reduced_mass_matrix,
    self_weight_deflection,
    self_weight_map,
)
from upspu_pin.errors import (
    ConfigurationError,
    ConventionError,
    ConvergenceError,
    JointLimitError,
    LoadCapacityError,
    MeasurementError,
    MissingDependencyError,
    MissingOptionError,
    ModelFileError,
    OutputError,
    ParameterError,
    PortInUseError,
    PrecisionError,
    SingularConfigurationError,
    SingularMassError,
    SizeLimitError,
    UnderactuatedError,
    UnholdableTargetError,
    UnidentifiableError,
    UnknownNameError,
    UnreachablePoseError,
    UpspuError,
    ViewerError,
)
from upspu_pin.figures import (
    PAPER_FIGURES,
    HybridStiffnessMap,
    MapAxis,
    PaperCurves,
    StiffnessMap,
    figure_curves,
    hybrid_stiffness_map,
    paper_curves,
    plot_compensation,
    plot_hybrid_map,
    plot_paper_figure,
    plot_parameter_traces,
    plot_pareto_front,
    plot_stiffness_map,
    save_design_plots,
    save_hybrid_map,
    save_stiffness_map,
    stiffness_map,
    write_paper_figures,
)
from upspu_pin.figures.calibration_plot import plot_calibration
from upspu_pin.figures.deflection import DeflectionCurve, deflection_curve, plot_deflection_curve
from upspu_pin.hybrid import (
    TOOL_FRAME,
    ArmComparison,
    HybridEquilibrium,
    HybridPose,
    HybridRobot,
    HybridSweepResult,
    SerialArm,
    ToolCompliance,
    ToolCongruenceStiffness,
    ToolJacobian,
    available_arms,
    compare_with_arm_alone,
    hybrid_configuration,
    hybrid_equilibrium,
    hybrid_grid,
    hybrid_sweep,
    load_arm,
    mount,
    tool_compliance,
    tool_congruence_stiffness,
    tool_jacobian,
    tool_pose,
)
from upspu_pin.kinematics.closure import closure_residual, closure_residuals
from upspu_pin.kinematics.forward import ForwardSolution, forward_kinematics
from upspu_pin.kinematics.inverse import ClosedChainPose, inverse_kinematics
from upspu_pin.kinematics.jacobians import (
    CARTESIAN_FRAME,
    TWIST_AXES,
    ParallelJacobians,
    PlatformJacobian,
    constraint_jacobian,
    direct_jacobian,
    parallel_jacobians,
    platform_jacobian,
)
from upspu_pin.statics import Equilibrium, PassiveLegStiffness, loaded_equilibrium
from upspu_pin.stiffness.cct import CongruenceStiffness, congruence_stiffness
from upspu_pin.stiffness.dsm import dexterous_stiffness
from upspu_pin.stiffness.kcm import AXIS_ORDERS, kinetostatic_compliance
from upspu_pin.stiffness.ksm import KinetostaticStiffness, kinetostatic_stiffness, ksm_compliance
from upspu_pin.stiffness.models import stiffness_models
from upspu_pin.stiffness.registry import (
    Model,
    ModelParameters,
    ModelValue,
    Quantity,
    register,
    registered,
    unregister,
)
from upspu_pin.stiffness.results import CartesianCompliance, JointStiffness, StiffnessModels
from upspu_pin.stiffness.tsm import traditional_stiffness
from upspu_pin.stiffness.vjm import LinkStiffness, VirtualJointStiffness, virtual_joint_stiffness
from upspu_pin.viewer.hybrid_viewer import HybridViewer
from upspu_pin.viewer.viewer import Viewer


def _installed_version() -> str:
    """The version of the installed ``upspu-pin`` distribution, or ``0+unknown`` when it is not installed."""
    try:
        return _metadata.version("upspu-pin")
    except _metadata.PackageNotFoundError:  # run from a source tree that was never installed
        return "0+unknown"


#: The installed distribution's version (its metadata, from pyproject.toml: one home).
__version__ = _installed_version()

__all__ = [
    "AXIS_ORDERS",
    "CARTESIAN_FRAME",
    "PAPER_FIGURES",
    "PASSIVE_CODES",
    "TOOL_FRAME",
    "TWIST_AXES",
    "VARIANTS",
    "ArmComparison",
    "Calibration",
    "CartesianCompliance",
    "Clearance",
    "ClosedChainPose",
    "Compensation",
    "ConfigurationError",
    "CongruenceStiffness",
    "Constraint",
    "ConventionError",
    "ConvergenceError",
    "DeflectionCurve",
    "DesignParameters",
    "DesignProblem",
    "DesignSweepResult",
    "Equilibrium",
    "ForwardSolution",
    "FrequencyMap",
    "GravityLoad",
    "HybridEquilibrium",
    "HybridPose",
    "HybridRobot",
    "HybridStiffnessMap",
    "HybridSweepResult",
    "HybridViewer",
    "Identifiability",
    "JointLimitError",
    "JointStiffness",
    "KinetostaticStiffness",
    "Leg",
    "LinkStiffness",
    "LoadCapacityError",
    "MapAxis",
    "MeasurementError",
    "MeasurementPlan",
    "Measurements",
    "MissingDependencyError",
    "MissingOptionError",
    "Model",
    "ModelFileError",
    "ModelParameters",
    "ModelValue",
    "NaturalFrequencies",
    "Objective",
    "OptimizationResult",
    "OutputError",
    "PaperCurves",
    "ParallelJacobians",
    "Parameter",
    "ParameterError",
    "PassiveChain",
    "PassiveLegStiffness",
    "Placement",
    "PlatformJacobian",
    "PortInUseError",
    "PrecisionError",
    "Quantity",
    "ReducedMass",
    "Robot",
    "SelfWeightDeflection",
    "SelfWeightMap",
    "SerialArm",
    "SingularConfigurationError",
    "SingularMassError",
    "SizeLimitError",
    "StiffnessMap",
    "StiffnessModels",
    "SweepReduction",
    "SweepRequest",
    "SweepResult",
    "ToolCompliance",
    "ToolCongruenceStiffness",
    "ToolJacobian",
    "UnderactuatedError",
    "UnholdableTargetError",
    "UnidentifiableError",
    "UnknownNameError",
    "UnreachablePoseError",
    "UpspuError",
    "Variant",
    "Viewer",
    "ViewerError",
    "VirtualJointStiffness",
    "WorkspaceIndices",
    "WriteSummary",
    "__version__",
    "available_arms",
    "calibrate",
    "candidate_table",
    "clearances",
    "closure_residual",
    "closure_residuals",
    "compare_with_arm_alone",
    "compensate",
    "congruence_stiffness",
    "constraint_jacobian",
    "deflection_curve",
    "design_sweep",
    "dexterous_stiffness",
    "direct_jacobian",
    "figure_curves",
    "forward_kinematics",
    "frequency_map",
    "generate_urdf",
    "gravity_load",
    "hybrid_configuration",
    "hybrid_equilibrium",
    "hybrid_grid",
    "hybrid_stiffness_map",
    "hybrid_sweep",
    "indices_from_sweep",
    "inverse_kinematics",
    "kinetostatic_compliance",
    "kinetostatic_stiffness",
    "ksm_compliance",
    "load",
    "load_arm",
    "loaded_equilibrium",
    "measurement_table",
    "mount",
    "natural_frequencies",
    "optimize",
    "paper_curves",
    "parallel_jacobians",
    "place_path",
    "plan_measurements",
    "platform_jacobian",
    "plot_calibration",
    "plot_compensation",
    "plot_deflection_curve",
    "plot_hybrid_map",
    "plot_paper_figure",
    "plot_parameter_traces",
    "plot_pareto_front",
    "plot_stiffness_map",
    "read_measurements",
    "reduced_mass_matrix",
    "register",
    "registered",
    "save_design_plots",
    "save_hybrid_map",
    "save_stiffness_map",
    "self_weight_deflection",
    "self_weight_map",
    "simulate_measurements",
    "stiffness_map",
    "stiffness_models",
    "sweep",
    "sweep_reduce",
    "sweep_to_zarr",
    "tool_compliance",
    "tool_congruence_stiffness",
    "tool_jacobian",
    "tool_pose",
    "traditional_stiffness",
    "unregister",
    "virtual_joint_stiffness",
    "workspace_indices",
    "write_measurements",
    "write_paper_figures",
]
