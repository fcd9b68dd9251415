r"""Global indices of a design over a task workspace, from one batch sweep.

The task workspace is a sample of passive coordinates (a grid or random
points, (N, n)). :func:`upspu_pin.sweep` evaluates the TSM, KCM and DSM there
and flags every pose that the validity rule rejects (outside the joint
limits, a stroke or a U's limits, or singular). Over the **valid** poses W
(reachable and regular):

* **worst-case, mean and percentile compliance** of a model (``tsm``,
  ``kcm`` or ``dsm``) in one direction (a diagonal entry of C) or its trace
  (the paper's "sum of the compliance"): :math:`\max_W c`,
  :math:`\tfrac{1}{|W|}\sum_W c` and the p-th percentile (linear
  interpolation between order statistics, Hyndman and Fan's type 7, numpy's
  default). The worst case is the usual design criterion for a stiffness
  requirement that must hold everywhere; the mean is Gosselin and Angeles'
  global average of a local index; a high percentile (95 %) is a worst case
  that ignores a thin boundary layer near singularities.
* **global condition index** (GCI), after Gosselin and Angeles, "A global
  performance index for the kinematic optimization of robotic
  manipulators", J. Mech. Des. 113(3), 220–226 (1991):
  :math:`\eta = \int_W \kappa^{-1}\,dW / \int_W dW`, here the mean of
  :math:`1/\kappa` over the sample (exact for a uniform grid as the grid
  refines), with :math:`\kappa = \sigma_{max}/\sigma_{min}` of
  :math:`J_{rigid}` in passive coordinates. In (0, 1]; 1 is isotropic
  everywhere. With mixed units (m and rad) :math:`\kappa` depends on them
  (Merlet, J. Mech. Des. 128(1), 199–206, 2006): compare designs of one
  passive code only.
* **valid fraction**: the share of the sample that is reachable and
  regular, :math:`|W|/N`, a discrete measure of how much of the task
  workspace the design covers.

Only the public fields of :class:`upspu_pin.SweepResult` are read (``valid``,
``condition``, ``*_C_diag``, ``*_C_trace``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from upspu_pin.batch import SweepResult, sweep
from upspu_pin.batch.request import SweepRequest, request_of
from upspu_pin.description.axes import joint_code
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.stiffness import registry

#: The unit of a compliance trace (the paper's "sum of the compliance": mixed units).
TRACE_UNIT = "sum of m/N and rad/(N·m)"


def compliance_models() -> tuple[str, ...]:
    """The models whose compliance the indices can read: every registered one."""
    return registry.model_names()


@dataclass(frozen=True)
class WorkspaceIndices:
    """Global indices of one design over a task workspace.

    Attributes:
        model: The compliance model, a registered name (``"tsm"``, ``"kcm"``, ``"dsm"``, ``"ksm"``, ...).
        measure: ``"trace"`` or the axis whose compliance is taken.
        unit: The unit of the compliance figures.
        worst: The largest compliance over the valid poses.
        mean: Its mean over the valid poses.
        percentile: Its ``level``-th percentile over the valid poses.
        level: The percentile level [%].
        gci: Global condition index, the mean of 1/cond(J_rigid) over the valid poses [1].
        valid_fraction: Share of the poses that are reachable and regular [1].
        valid_count: Number of valid poses.
        count: Number of poses in the task workspace.
        worst_pose: (n,) the valid pose with the worst compliance [m, rad].
    """

    model: str
    measure: str
    unit: str
    worst: float
    mean: float
    percentile: float
    level: float
    gci: float
    valid_fraction: float
    valid_count: int
    count: int
    worst_pose: np.ndarray

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data."""
        return {
            "model": self.model, "measure": self.measure, "unit": self.unit, "worst": self.worst,
            "mean": self.mean, "percentile": self.percentile, "level": self.level, "gci": self.gci,
            "valid_fraction": self.valid_fraction, "valid_count": self.valid_count,
            "count": self.count, "worst_pose": self.worst_pose.tolist(),
        }


def check_compliance_model(model: object) -> str:
    """``model`` if it is a registered model (:mod:`upspu_pin.stiffness.registry`).

    Raises:
        UnknownNameError: It is not (lists them).
    """
    if not isinstance(model, str) or model not in registry.model_names():
        raise UnknownNameError("compliance model", str(model), registry.model_names())
    return model


def compliance_measures(model: str, passive_joints: Sequence[str]) -> tuple[str, ...]:
    """The measures of ``model``'s compliance: ``"trace"`` and its axes.

    The axes are the passive joints (a model in passive coordinates: TSM, DSM,
    ...) or x ... theta_z (a Cartesian one: KCM, KSM, ...).

    Raises:
        UnknownNameError: ``model`` is not registered.
    """
    return ("trace", *registry.get(check_compliance_model(model)).axes(passive_joints))


def compliance_unit(model: str, measure: str) -> str:
    """The unit of ``model``'s compliance in ``measure`` (``"trace"`` or an axis name).

    A Cartesian axis x, y, z and a prismatic passive joint (``passive_pz``) are
    translational (m/N), the others rotational (rad/(N·m)).

    Raises:
        UnknownNameError: An unknown model, or a measure that is neither
            ``"trace"`` nor one of the model's axes (a Cartesian axis; for a model
            in passive coordinates a passive joint ``<prefix>_<code>``).
    """
    spec = registry.get(check_compliance_model(model))
    if measure == "trace":
        return TRACE_UNIT
    if spec.space == "cartesian":
        if measure not in TWIST_AXES:
            raise UnknownNameError(f"{model} compliance measure", str(measure), ("trace", *TWIST_AXES))
        linear = measure in TWIST_AXES[:3]
    else:
        if not isinstance(measure, str) or joint_code(measure) is None:
            raise UnknownNameError(f"{model} compliance measure", str(measure), ("trace", "a passive joint"))
        linear = joint_code(measure) in ("px", "py", "pz")
    return "m/N" if linear else "rad/(N·m)"


def _column(result: SweepResult, model: str, measure: str) -> tuple[np.ndarray, str]:
    """The compliance values of ``model`` in ``measure`` over every pose, and their unit."""
    choices = compliance_measures(model, result.passive_joints)
    axes = choices[1:]
    if model not in result.models:
        raise ParameterError("model", model, f"a model of this sweep ({', '.join(result.models)}); "
                             f"sweep with models=({model!r},)")
    if measure == "trace":
        return np.asarray(result[f"{model}_C_trace"]), TRACE_UNIT
    if not isinstance(measure, str) or measure not in axes:
        raise UnknownNameError(f"{model} compliance measure", str(measure), choices)
    j = axes.index(measure)
    kinds = registry.get(model).kinds(result.units)
    unit = "m/N" if kinds[j] == "m" else "rad/(N·m)"
    return np.asarray(result[f"{model}_C_diag"])[:, j], unit


def _level(percentile: float) -> float:
    if not (isinstance(percentile, (int, float)) and not isinstance(percentile, bool)
            and 0.0 <= percentile <= 100.0):
        raise ParameterError("percentile", percentile, "a level in [0, 100] [%]")
    return float(percentile)


def require_valid_poses(result: SweepResult) -> np.ndarray:
    """The sweep's ``valid`` mask, if any pose is valid (the indices are undefined otherwise).

    Raises:
        ParameterError: No pose of the workspace is valid.
    """
    valid = np.asarray(result.valid, dtype=bool)
    if not valid.any():
        raise ParameterError(
            "q", f"{int(valid.shape[0])} poses", "a task workspace with at least one reachable, regular pose "
            "(none of these is valid for this design)",
        )
    return valid


def indices_from_sweep(
    result: SweepResult,
    *,
    model: str = "tsm",
    measure: str = "trace",
    percentile: float = 95.0,
) -> WorkspaceIndices:
    """The global indices of a sweep's poses (see the module).

    Args:
        result: A sweep over the task workspace (with ``limits=True`` for
            the valid fraction to mean "reachable and regular").
        model: A registered model (``"tsm"``, ``"kcm"``, ``"dsm"``, ``"ksm"``, ...).
        measure: ``"trace"``, or an axis: a passive joint (TSM, DSM) or
            one of x, y, z, theta_x, theta_y, theta_z (KCM).
        percentile: The percentile level [%].

    Raises:
        UnknownNameError: An unknown model or measure.
        ParameterError: ``percentile`` outside [0, 100], or no pose of the
            workspace is valid (the indices are undefined).
    """
    level = _level(percentile)
    values, unit = _column(result, model, measure)
    valid = require_valid_poses(result)
    count = int(valid.shape[0])
    good = values[valid]
    worst = int(np.argmax(good))
    inverse = 1.0 / np.asarray(result.condition)[valid]
    return WorkspaceIndices(
        model=model, measure=measure, unit=unit, worst=float(good[worst]), mean=float(good.mean()),
        percentile=float(np.percentile(good, level)), level=level, gci=float(inverse.mean()),
        valid_fraction=good.size / count, valid_count=int(good.size), count=count,
        worst_pose=np.asarray(result.q)[valid][worst].copy(),
    )


def workspace_indices(
    robot: Robot,
    q: Sequence[Sequence[float]] | np.ndarray,
    request: SweepRequest | None = None,
    /,
    *,
    model: str = "tsm",
    measure: str = "trace",
    percentile: float = 95.0,
    **options: Any,
) -> WorkspaceIndices:
    """Sweep the task workspace ``q`` and reduce it to the global indices.

    Args:
        robot: The design.
        q: (N, n) passive coordinates of the task workspace [m, rad].
        model: A registered model (``"tsm"``, ``"kcm"``, ``"dsm"``, ``"ksm"``, ...).
        measure: ``"trace"`` or an axis (see :func:`indices_from_sweep`).
        percentile: The percentile level [%].
        request: The sweep's options (:class:`~upspu_pin.batch.request.SweepRequest`: ``k``,
            ``c``, ``kernel``, the models' parameters, ...); its ``limits`` is always True
            here (the valid fraction means "reachable and regular"), and ``model`` is added
            to its models.
        **options: Fields of the request to set or replace, by name.

    Raises:
        UnknownNameError, ParameterError: See :func:`indices_from_sweep`
            (checked before the sweep runs, except an empty valid set).
    """
    _level(percentile)
    check_compliance_model(model)
    req = request_of(request, options)
    result = sweep(robot, q, req, limits=True, models=(*req.models, model))
    return indices_from_sweep(result, model=model, measure=measure, percentile=percentile)
