r"""The hybrid machine against its arm alone: what does the parallel module add or cost?

The *arm alone* is the same arm, at the same joint values, with its base fixed
where the platform holds it (the world placement of the mount frame times
``at``): the same tool point, loaded by the same wrench. Its tool compliance
is :math:`J_a K_a^{-1} J_a^T`, the arm part of the hybrid's
(:mod:`upspu_pin.hybrid.stiffness`); the hybrid adds the parallel module's
compliance in series, so it is never stiffer.

Along a wrench w the two compare by the work of the load, twice the elastic
energy, :math:`w^T C w` [J]: the **stiffness ratio**
:math:`w^T C_{alone} w / w^T C_{hybrid} w` is in [0, 1], the hybrid's
stiffness along w as a fraction of the arm alone's (1: the parallel module
costs nothing; 0.5: it halves the stiffness; 0: the arm alone is rigid
along w, the parallel module alone gives way).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.errors import ParameterError
from upspu_pin.hybrid.kinematics import TOOL_FRAME
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.stiffness import ToolCompliance, tool_compliance
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.loads import applied_wrench


@dataclass(frozen=True)
class ArmComparison:
    """The hybrid machine and its arm alone under one tool load.

    Attributes:
        C_hybrid: (6, 6) the hybrid's tool compliance.
        C_arm_alone: (6, 6) the arm alone's (fixed base, same tool point).
        wrench: The load [F; M] [N, N·m], world axes, at the tool tip.
        deflection_hybrid: C_hybrid w [m, rad].
        deflection_arm_alone: C_arm_alone w [m, rad].
        work_hybrid: w^T C_hybrid w [J].
        work_arm_alone: w^T C_arm_alone w [J].
        stiffness_ratio: work_arm_alone / work_hybrid, in [0, 1].
        axes: Labels, [linear; angular].
        frame: The frame.
    """

    C_hybrid: np.ndarray
    C_arm_alone: np.ndarray
    wrench: np.ndarray
    deflection_hybrid: np.ndarray
    deflection_arm_alone: np.ndarray
    work_hybrid: float
    work_arm_alone: float
    stiffness_ratio: float
    axes: tuple[str, ...] = TWIST_AXES
    frame: str = TOOL_FRAME

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data (the CLI's ``tool.arm_alone`` block)."""
        return {
            "C_arm_alone": self.C_arm_alone.tolist(), "wrench": self.wrench.tolist(),
            "deflection_hybrid": self.deflection_hybrid.tolist(),
            "deflection_arm_alone": self.deflection_arm_alone.tolist(),
            "work_hybrid": self.work_hybrid, "work_arm_alone": self.work_arm_alone,
            "stiffness_ratio": self.stiffness_ratio, "axes": list(self.axes), "frame": self.frame,
        }


def compare_with_arm_alone(
    hybrid: HybridRobot,
    q_passive: Sequence[float] | np.ndarray,
    arm_q: Sequence[float] | np.ndarray,
    *,
    force: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    moment: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    k: float | Sequence[float] = DEFAULT_K,
) -> ArmComparison:
    """Compare the hybrid's tool compliance with the arm alone's along a load.

    Args:
        hybrid: The machine.
        q_passive: Passive coordinates [m, rad].
        arm_q: Arm joint values [rad or m].
        force: Force at the tool tip [N], world axes.
        moment: Moment [N·m], world axes.
        k: Actuator stiffness of the parallel module [N/m].

    Raises:
        ParameterError: The load does no work on the hybrid (zero, or only
            along directions in which the whole machine is rigid).
    """
    wrench = applied_wrench(force, moment)
    return compare_compliance(tool_compliance(hybrid, q_passive, arm_q, k=k), wrench)


def compare_compliance(tc: ToolCompliance, wrench: np.ndarray) -> ArmComparison:
    """The comparison of :func:`compare_with_arm_alone` from a tool compliance and a wrench [F; M].

    Raises:
        ParameterError: The load does no work on the hybrid.
    """
    d_h, d_a = tc.C @ wrench, tc.C_arm @ wrench
    w_h, w_a = float(wrench @ d_h), float(wrench @ d_a)
    if not w_h > 1e-12 * float(np.abs(tc.C).max()) * float(wrench @ wrench):
        raise ParameterError("force/moment", wrench.tolist(),
                             "a load that deflects the tool (this one does no work on the machine)")
    return ArmComparison(
        C_hybrid=tc.C, C_arm_alone=tc.C_arm, wrench=wrench, deflection_hybrid=d_h,
        deflection_arm_alone=d_a, work_hybrid=w_h, work_arm_alone=w_a,
        stiffness_ratio=min(1.0, max(0.0, w_a / w_h)),
    )
