"""Hybrid machines: a serial arm mounted on the parallel module's platform.

* :func:`mount` builds one Pinocchio model of the machine (a
  :class:`HybridRobot`) on a frame of :func:`platform_frames`; arms come from example-robot-data by name
  (:func:`available_arms`) or from any URDF (:func:`load_arm`);
* :func:`hybrid_configuration`, :func:`tool_pose`, :func:`tool_jacobian`:
  the machine's kinematics in its independent coordinates (passive, then arm);
* :func:`tool_compliance`: the linear compliance at the tool tip;
  :func:`tool_congruence_stiffness`: the CCT under a tool load;
* :func:`compare_with_arm_alone`: the same arm on a fixed base, the stiffness ratio;
* :func:`hybrid_equilibrium`: the nonlinear statics of the whole chain;
* :func:`hybrid_sweep` over many (passive, arm) poses, :func:`hybrid_grid` for a grid of them.

Tool-tip quantities are [linear; angular], ``LOCAL_WORLD_ALIGNED`` at the tool tip.
"""

from upspu_pin.hybrid.arms import ARMS, ArmEntry, SerialArm, available_arms, load_arm
from upspu_pin.hybrid.comparison import ArmComparison, compare_with_arm_alone
from upspu_pin.hybrid.kinematics import (
    TOOL_FRAME,
    HybridPose,
    ToolJacobian,
    hybrid_configuration,
    tool_jacobian,
    tool_pose,
)
from upspu_pin.hybrid.mount import HybridRobot, mount, platform_frames
from upspu_pin.hybrid.statics import HybridEquilibrium, hybrid_equilibrium
from upspu_pin.hybrid.stiffness import (
    ToolCompliance,
    ToolCongruenceStiffness,
    tool_compliance,
    tool_congruence_stiffness,
)
from upspu_pin.hybrid.sweep import HybridSweepResult, hybrid_grid, hybrid_sweep

__all__ = [
    "ARMS",
    "TOOL_FRAME",
    "ArmComparison",
    "ArmEntry",
    "HybridEquilibrium",
    "HybridPose",
    "HybridRobot",
    "HybridSweepResult",
    "SerialArm",
    "ToolCompliance",
    "ToolCongruenceStiffness",
    "ToolJacobian",
    "available_arms",
    "compare_with_arm_alone",
    "hybrid_configuration",
    "hybrid_equilibrium",
    "hybrid_grid",
    "hybrid_sweep",
    "load_arm",
    "mount",
    "platform_frames",
    "tool_compliance",
    "tool_congruence_stiffness",
    "tool_jacobian",
    "tool_pose",
]
