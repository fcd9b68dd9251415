r"""The identification model: predicted displacements and their sensitivities to the parameters.

The forward model is the package's nonlinear statics,
:func:`~upspu_pin.statics.loaded_equilibrium` (a parallel robot, rigid or
compliant passive leg) and :func:`~upspu_pin.hybrid.hybrid_equilibrium`
(the tool tip of a hybrid machine). The sensitivities are exact at the
equilibrium (implicit function theorem on :math:`r(x, \theta) = 0`):

.. math::
    \frac{\partial x}{\partial\theta} = -K_t^{-1}\frac{\partial r}{\partial\theta},\qquad
    \frac{\partial r}{\partial k_i} = J_i^T(\rho_i - \rho_i^0),\qquad
    \frac{\partial r}{\partial k_{s,j}} = e_j (x_j - x_{0,j}),

and the displacement :math:`d = [P - P_0;\ \log_3(R R_0^T)]` changes by
:math:`J_{s,lin}\,\delta x` and :math:`J_{\log}(R R_0^T) (R R_0^T)^T J_{s,ang}\,\delta x`.

**Parameters** (``fit``): ``"k"`` (one per leg) [N/m]; ``"lateral"`` [N/m]
and ``"torsion"`` [N·m/rad], the passive leg's springs (KSM; needs a
compliant passive leg); ``"joint_stiffness"`` (one per arm joint of a hybrid
machine) [N·m/rad or N/m]. The VJM's link modulus E is not a parameter of the
nonlinear statics (its links are rigid) and is refused.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.accuracy.measurements import Machine, Measurements
from upspu_pin.description.geometry import readonly
from upspu_pin.errors import MeasurementError, ParameterError, UnknownNameError, UpspuError
from upspu_pin.hybrid.kinematics import tool_kinematics
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.statics import hybrid_equilibrium, leg_kinematics
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.mechanics.chain_kinematics import chain_kinematics
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness
from upspu_pin.statics.equilibrium import loaded_equilibrium

#: The parameters that can be fitted, with their units.
FIT_PARAMETERS = {"k": "N/m", "lateral": "N/m", "torsion": "N·m/rad", "joint_stiffness": "N·m/rad or N/m"}
#: Parameters of other models that the nonlinear statics does not have, and why.
NOT_IN_STATICS = {
    "E": "a parameter of the nonlinear statics (k, lateral, torsion, joint_stiffness): the link modulus E "
    "is the VJM's, and the statics' links are rigid, so E cannot be identified with this forward model",
}
#: Default bounds of a fitted parameter, as factors of its start value.
DEFAULT_BOUND_FACTORS = (1e-2, 1e2)


@dataclass(frozen=True)
class ParameterSet:
    """The fitted parameters, flat.

    Attributes:
        names: One name per parameter (``k[leg1]``, ``lateral``, ``joint_stiffness[J1]``).
        groups: The ``fit`` entry each belongs to.
        units: Their units.
        start: Start values (read-only).
        lower: Lower bounds (read-only).
        upper: Upper bounds (read-only).
        index: Per parameter, its index within its group (a leg or arm joint; 0 otherwise).
    """

    names: tuple[str, ...]
    groups: tuple[str, ...]
    units: tuple[str, ...]
    start: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    index: tuple[int, ...]

    @property
    def size(self) -> int:
        """The number of parameters."""
        return len(self.names)


@dataclass(frozen=True)
class IdentificationModel:
    """A machine, its fixed stiffness values and the parameters fitted: everything the forward model needs.

    Attributes:
        machine: The robot or hybrid machine.
        k: Actuator stiffness per leg [N/m] (start values of fitted legs).
        passive: The passive leg's springs, None for a rigid leg.
        parameters: The fitted parameters.
    """

    machine: Machine
    k: np.ndarray
    passive: PassiveLegStiffness | None
    parameters: ParameterSet

    def values(self, theta: np.ndarray) -> tuple[np.ndarray, PassiveLegStiffness | None, Machine]:
        """(k, passive, machine) with the parameters ``theta`` put in."""
        k = np.array(self.k, dtype=float)
        springs = {} if self.passive is None else self.passive.as_dict()
        machine = self.machine
        joints = None if not isinstance(machine, HybridRobot) else np.array(machine.joint_stiffness)
        for value, group, i in zip(theta, self.parameters.groups, self.parameters.index):
            if group == "k":
                k[i] = value
            elif group == "joint_stiffness" and joints is not None:
                joints[i] = value
            else:
                springs[group] = float(value)
        passive = None if self.passive is None else PassiveLegStiffness(**springs)
        if joints is not None and isinstance(machine, HybridRobot):
            machine = with_joint_stiffness(machine, joints)
        return k, passive, machine


def with_joint_stiffness(hybrid: HybridRobot, values: np.ndarray) -> HybridRobot:
    """The same hybrid machine with other arm joint stiffness [N·m/rad or N/m] (model and scratch shared)."""
    values = np.asarray(values, dtype=float)
    if values.shape != (hybrid.n_arm,) or not (np.isfinite(values) & (values > 0)).all():
        raise ParameterError("joint_stiffness", values, f"{hybrid.n_arm} finite numbers > 0")
    return dataclasses.replace(hybrid, joint_stiffness=readonly(values))


def identification_model(
    machine: Machine,
    *,
    fit: Sequence[str],
    k: float | Sequence[float] = DEFAULT_K,
    passive: PassiveLegStiffness | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
) -> IdentificationModel:
    """The forward model of ``machine`` with the parameters ``fit``.

    Args:
        machine: The robot or hybrid machine.
        fit: Parameters to fit, a subset of :data:`FIT_PARAMETERS`.
        k: Actuator stiffness [N/m]: the start value of a fitted ``k``, else the fixed value.
        passive: The passive leg's springs (start values of ``lateral``/``torsion``); None: rigid.
        bounds: Per ``fit`` entry, (lower, upper) [its unit]; default
            :data:`DEFAULT_BOUND_FACTORS` times each start value.

    Raises:
        ParameterError: An empty or repeated ``fit``, a parameter the statics does not
            have (``E``), the passive springs without a compliant passive leg (or
            with a hybrid machine), ``joint_stiffness`` without an arm, bad bounds.
        UnknownNameError: An unknown parameter (lists the valid ones).
    """
    parallel = machine.parallel if isinstance(machine, HybridRobot) else machine
    hybrid = isinstance(machine, HybridRobot)
    if isinstance(fit, str) or not fit or len(set(fit)) != len(fit):
        raise ParameterError("fit", fit, f"a non-empty list of distinct names from {list(FIT_PARAMETERS)}")
    if hybrid and passive is not None:
        raise ParameterError(
            "passive", passive, "None with a hybrid machine (its statics has a rigid passive leg)"
        )
    k_arr = np.array(per_leg("k", k, parallel.m), dtype=float)
    bounds = dict(bounds or {})
    for name in bounds:
        if name not in fit:
            raise ParameterError("bounds", name, f"bounds of fitted parameters only ({', '.join(fit)})")
    names: list[str] = []
    groups: list[str] = []
    units: list[str] = []
    start: list[float] = []
    index: list[int] = []
    for group in fit:
        if group in NOT_IN_STATICS:
            raise ParameterError("fit", group, NOT_IN_STATICS[group])
        if group not in FIT_PARAMETERS:
            raise UnknownNameError("fit parameter", group, tuple(FIT_PARAMETERS))
        if group == "k":
            values, labels = list(k_arr), [f"k[{leg.name}]" for leg in parallel.legs]
            unit = ["N/m"] * parallel.m
        elif group == "joint_stiffness":
            if not isinstance(machine, HybridRobot):
                raise ParameterError(
                    "fit", group, "a hybrid machine (mount an arm) to fit its joint stiffness"
                )
            values = list(machine.joint_stiffness)
            labels = [f"joint_stiffness[{j}]" for j in machine.arm_joints]
            unit = ["N/m" if u == "m" else "N·m/rad" for u in machine.arm_units]
        else:
            if passive is None:
                raise ParameterError(
                    "fit",
                    group,
                    "a compliant passive leg (passive=PassiveLegStiffness(...), "
                    "the start values) to fit its springs",
                )
            values, labels, unit = [getattr(passive, group)], [group], [FIT_PARAMETERS[group]]
        names += labels
        groups += [group] * len(labels)
        units += unit
        start += [float(v) for v in values]
        index += list(range(len(labels)))
    s = np.array(start)
    lo, hi = _bounds(bounds, groups, s)
    return IdentificationModel(
        machine,
        k_arr,
        passive,
        ParameterSet(
            tuple(names), tuple(groups), tuple(units), readonly(s), readonly(lo), readonly(hi), tuple(index)
        ),
    )


def _bounds(
    bounds: Mapping[str, tuple[float, float]], groups: list[str], start: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    lo = start * DEFAULT_BOUND_FACTORS[0]
    hi = start * DEFAULT_BOUND_FACTORS[1]
    for name, pair in bounds.items():
        try:
            low, high = (float(v) for v in pair)
        except (TypeError, ValueError):
            raise ParameterError(f"bounds[{name}]", pair, "(lower, upper), two numbers") from None
        mask = np.array([g == name for g in groups])
        if not (0 < low < high < np.inf) or not ((start[mask] >= low) & (start[mask] <= high)).all():
            raise ParameterError(
                f"bounds[{name}]",
                pair,
                f"0 < lower < upper < inf around the start values {start[mask].tolist()}",
            )
        lo[mask], hi[mask] = low, high
    return lo, hi


@dataclass(frozen=True)
class Prediction:
    """The forward model at one parameter vector.

    Attributes:
        displacement: (N, 6) predicted displacements [m, rad], [linear; angular], world axes.
        sensitivity: (N, 6, p) their derivatives with respect to the parameters [per parameter unit].
    """

    displacement: np.ndarray
    sensitivity: np.ndarray


def predict(
    model: IdentificationModel, table: Measurements, theta: np.ndarray, *, strict: bool = True
) -> Prediction | None:
    """Predicted displacements and sensitivities of every row of ``table`` at parameters ``theta``.

    Args:
        model: The forward model.
        table: The measurements (their poses and wrenches).
        theta: The parameter values, ``model.parameters`` order.
        strict: Raise on a row that the model cannot hold; otherwise return None.

    Raises:
        MeasurementError: (strict) a row whose pose or load the statics refuses
            (it names the row and the statics' reason).
    """
    try:
        k, passive, machine = model.values(np.asarray(theta, dtype=float))
    except UpspuError:
        if strict:
            raise
        return None
    n_rows, p = table.size, model.parameters.size
    d = np.empty((n_rows, 6))
    s = np.empty((n_rows, 6, p))
    for i in range(n_rows):
        try:
            d[i], s[i] = _row(model, machine, k, passive, table.pose[i], table.wrench[i])
        except UpspuError as exc:
            if not strict:
                return None
            raise MeasurementError(
                table.source,
                i + 1,
                "pose and wrench",
                table.pose[i].tolist(),
                f"a pose and load the statics can hold with the start values ({exc})",
            ) from exc
    return Prediction(d, s)


def _row(
    model: IdentificationModel,
    machine: Machine,
    k: np.ndarray,
    passive: PassiveLegStiffness | None,
    pose: np.ndarray,
    wrench: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    params = model.parameters
    if isinstance(machine, HybridRobot):
        n_p = machine.parallel.n
        heq = hybrid_equilibrium(
            machine, pose[:n_p], pose[n_p:], force=wrench[:3], moment=wrench[3:], k=k.tolist()
        )
        x, x0, K, deflection = heq.x_loaded, heq.x, heq.K_tangent, heq.deflection
        D = tool_kinematics(machine, x, hessians=False).J
        legs = leg_kinematics(machine, x[:n_p], hessians=False)
        leg_J, stretch, real = legs.J, legs.lengths - heq.rest_lengths, np.arange(n_p)
        spring_index: dict[str, list[int]] = {}
        arm = n_p + np.arange(machine.n_arm)
    else:
        eq = loaded_equilibrium(
            machine, pose, force=wrench[:3], moment=wrench[3:], k=k.tolist(), passive=passive
        )
        chain = machine.chain(compliant=passive is not None)
        x, K, deflection = eq.x_loaded, eq.K_tangent, eq.deflection
        x0 = chain.coordinates_from(eq.q)
        kin = chain_kinematics(chain, x, hessians=False)
        D, leg_J, stretch, real = kin.Js, kin.J, eq.leg_lengths - eq.rest_lengths, np.arange(chain.size)
        virtual = chain.virtual.tolist()
        spring_index = {
            kind: [j for j, kd in zip(virtual, chain.virtual_kinds) if kd == kind]
            for kind in ("lateral", "torsion")
        }
        arm = np.zeros(0, dtype=int)
    dr = np.zeros((x.size, params.size))
    for c, (group, i) in enumerate(zip(params.groups, params.index)):
        if group == "k":
            dr[real, c] = leg_J[i] * stretch[i]
        elif group == "joint_stiffness":
            dr[arm[i], c] = x[arm[i]] - x0[arm[i]]
        else:
            rows = spring_index[group]
            dr[rows, c] = x[rows] - x0[rows]
    dx = -np.linalg.solve(K, dr)
    relative = pin.exp3(deflection[3:])
    out = np.vstack([D[:3], pin.Jlog3(relative) @ relative.T @ D[3:]]) @ dx
    return deflection, out
