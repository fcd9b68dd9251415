"""upspu_pin: stiffness models of the nUPS-PU family of parallel manipulators, with Pinocchio.

The public API:

* :func:`load` a variant (see :data:`VARIANTS`), a URDF or a xacro file;
  :func:`generate_urdf` makes URDFs of the family with any parameters;
* :func:`inverse_kinematics`, :func:`forward_kinematics`, :func:`closure_residual`;
* :func:`platform_jacobian`, :func:`parallel_jacobians`, :func:`constraint_jacobian`;
* the paper's models: :func:`traditional_stiffness` (TSM),
  :func:`kinetostatic_compliance` (KCM), :func:`dexterous_stiffness` (DSM), and
  all three at once with :func:`stiffness_models`.

Units are SI. Cartesian 6-vectors are [linear; angular] (Pinocchio's order),
expressed in ``LOCAL_WORLD_ALIGNED`` at the platform centre.
"""

from upspu_pin.description.generate import generate_urdf
from upspu_pin.description.load import load
from upspu_pin.description.parameters import PASSIVE_CODES, DesignParameters
from upspu_pin.description.registry import VARIANTS, Variant
from upspu_pin.description.robot import Leg, PassiveChain, Robot
from upspu_pin.errors import (
    ConfigurationError,
    ConventionError,
    ConvergenceError,
    JointLimitError,
    ModelFileError,
    OutputError,
    ParameterError,
    SingularConfigurationError,
    UnknownNameError,
    UnreachablePoseError,
    UpspuError,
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
from upspu_pin.stiffness.dsm import dexterous_stiffness
from upspu_pin.stiffness.kcm import AXIS_ORDERS, kinetostatic_compliance
from upspu_pin.stiffness.models import stiffness_models
from upspu_pin.stiffness.results import CartesianCompliance, JointStiffness, StiffnessModels
from upspu_pin.stiffness.tsm import traditional_stiffness

__version__ = "0.1.0"

__all__ = [
    "AXIS_ORDERS",
    "CARTESIAN_FRAME",
    "PASSIVE_CODES",
    "TWIST_AXES",
    "VARIANTS",
    "CartesianCompliance",
    "ClosedChainPose",
    "ConfigurationError",
    "ConventionError",
    "ConvergenceError",
    "DesignParameters",
    "ForwardSolution",
    "JointLimitError",
    "JointStiffness",
    "Leg",
    "ModelFileError",
    "OutputError",
    "ParallelJacobians",
    "ParameterError",
    "PassiveChain",
    "PlatformJacobian",
    "Robot",
    "SingularConfigurationError",
    "StiffnessModels",
    "UnknownNameError",
    "UnreachablePoseError",
    "UpspuError",
    "Variant",
    "__version__",
    "closure_residual",
    "closure_residuals",
    "constraint_jacobian",
    "dexterous_stiffness",
    "direct_jacobian",
    "forward_kinematics",
    "generate_urdf",
    "inverse_kinematics",
    "kinetostatic_compliance",
    "load",
    "parallel_jacobians",
    "platform_jacobian",
    "stiffness_models",
    "traditional_stiffness",
]
