r"""Stiffness maps: one quantity over a 2-D slice of the passive workspace.

A map samples two passive coordinates on a grid, holds the others fixed, and
evaluates the paper's three models at every grid pose. Which quantity it
holds (:data:`MAP_QUANTITIES`):

* ``tsm_C_diag:<joint>``, ``dsm_C_diag:<joint>``: a diagonal compliance
  entry in passive coordinates; ``<joint>`` is a passive joint name or an
  alias (:func:`resolve_joint`) [m/N or rad/(N·m)];
* ``kcm_C_diag:<axis>``: a diagonal KCM entry, ``<axis>`` one of
  ``TWIST_AXES`` (x, y, z, theta_x, theta_y, theta_z), ``LOCAL_WORLD_ALIGNED``
  at the platform centre [m/N or rad/(N·m)];
* ``tsm_C_trace``, ``kcm_C_trace``, ``dsm_C_trace``: the paper's compliance
  sums (mixed units);
* ``sigma_min``: the smallest singular value of :math:`J_{rigid}` and
  ``condition``: :math:`\sigma_{max} / \sigma_{min}`.

A grid pose that cannot be evaluated is not an error here but is flagged:
``unreachable`` (a passive coordinate outside its limits, or a leg outside
its stroke or U limits) or ``singular`` (:math:`\sigma_{min} \le 10^{-9}
\sigma_{max}`). Their values are NaN, and the flags say why; singular poses
still carry their ``sigma_min`` and ``condition``.

The grid is evaluated with the batch API :func:`upspu_pin.batch.sweep`
(:func:`evaluate_poses` is the per-pose equivalent). Arrays are indexed
``[iy, ix]``: rows follow the y axis, columns the x axis (matplotlib's image
convention).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from upspu_pin.batch import sweep
from upspu_pin.batch.grid import axis_aliases
from upspu_pin.batch.request import SweepRequest, request_of
from upspu_pin.description.axes import home_pose, resolve_axis
from upspu_pin.description.robot import Robot
from upspu_pin.errors import (
    JointLimitError,
    ParameterError,
    SingularConfigurationError,
    UnknownNameError,
    UnreachablePoseError,
)
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.stiffness import registry
from upspu_pin.stiffness.models import stiffness_models

#: The quantities a map can hold, for the paper's models; ``<joint>`` and ``<axis>`` are filled
#: in. Every registered model has its ``<model>_C_trace`` and ``<model>_C_diag:<axis>``
#: (:mod:`upspu_pin.stiffness.registry`).
MAP_QUANTITIES = (
    "sigma_min", "condition", "tsm_C_trace", "kcm_C_trace", "dsm_C_trace",
    "tsm_C_diag:<joint>", "dsm_C_diag:<joint>", "kcm_C_diag:<axis>",
)
_SCALARS = ("sigma_min", "condition", "tsm_C_trace", "kcm_C_trace", "dsm_C_trace")

#: An axis given as ``(joint, lower, upper, samples)`` [m or rad].
AxisSpec = tuple[str, float, float, int]


@dataclass(frozen=True)
class MapAxis:
    """One axis of a map.

    Attributes:
        joint: The passive joint's name.
        values: The grid values [m or rad], increasing.
        unit: ``"m"`` or ``"rad"``.
    """

    joint: str
    values: np.ndarray
    unit: str


class GridMap:
    """What every map over two coordinates shares: its axes, its masks and the grid they span."""

    x: MapAxis
    y: MapAxis
    unreachable: np.ndarray
    singular: np.ndarray

    @property
    def regular(self) -> np.ndarray:
        """(ny, nx) poses that are neither unreachable nor singular (where the quantity was evaluated)."""
        regular: np.ndarray = np.logical_not(self.unreachable | self.singular)
        return regular

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """``(X, Y)``: (ny, nx) coordinate arrays [m or rad], as ``numpy.meshgrid``."""
        X, Y = np.meshgrid(self.x.values, self.y.values)
        return X, Y


@dataclass(frozen=True)
class StiffnessMap(GridMap):
    """A quantity over a 2-D slice of the workspace; arrays indexed ``[iy, ix]``.

    Attributes:
        robot_name: The robot's name.
        x: The x axis.
        y: The y axis.
        fixed: The other passive coordinates, ``{joint: value}`` [m or rad].
        quantity: The quantity's name, for example ``"kcm_C_diag:theta_x"``.
        label: A readable name for it, for plots.
        unit: Its unit, for example ``"rad/(N·m)"``.
        values: (ny, nx) the quantity; NaN where ``unreachable`` or ``singular``
            (but ``sigma_min`` and ``condition`` are kept at singular poses).
        sigma_min: (ny, nx) smallest singular value of J_rigid; NaN where unreachable.
        condition: (ny, nx) sigma_max / sigma_min; NaN where unreachable.
        unreachable: (ny, nx) outside the passive joint limits, or a leg
            outside its stroke or U limits.
        singular: (ny, nx) sigma_min <= 1e-9 sigma_max.
        k: Actuator stiffness of TSM and DSM [N/m].
        c: Actuator compliance of KCM [m/N].
        units: The unit of every passive joint, ``{joint: "m" or "rad"}``.
        paper_names: The paper's names of the passive joints that have one,
            ``{joint: name}``, for example ``{"passive_rx": "theta2"}``.
    """

    robot_name: str
    x: MapAxis
    y: MapAxis
    fixed: Mapping[str, float]
    quantity: str
    label: str
    unit: str
    values: np.ndarray
    sigma_min: np.ndarray
    condition: np.ndarray
    unreachable: np.ndarray
    singular: np.ndarray
    k: float
    c: float
    units: Mapping[str, str] = field(default_factory=dict)
    paper_names: Mapping[str, str] = field(default_factory=dict)



def resolve_joint(robot: Robot, name: str) -> str:
    """The passive joint that ``name`` (a joint name or an alias) means.

    The names are those of the one grammar of axes
    (:func:`upspu_pin.description.axes.resolve_axis`): ``x``, ``y``, ``z``
    for the prismatic joints, ``px`` ... ``rz`` for the joint codes,
    ``theta_x`` ... for the revolute ones, and the paper's ``theta2``,
    ``theta3`` for ``passive_rx``, ``passive_ry``.

    Raises:
        UnknownNameError: ``name`` is neither; the error lists the valid names.
        ParameterError: An alias that two joints answer to.
    """
    return resolve_axis(robot, name)


def stiffness_map(
    robot: Robot,
    *,
    x: AxisSpec | MapAxis,
    y: AxisSpec | MapAxis,
    fixed: Mapping[str, float] | None = None,
    quantity: str = "sigma_min",
    k: float | None = None,
    c: float | None = None,
    request: SweepRequest | None = None,
) -> StiffnessMap:
    """Evaluate ``quantity`` over a grid of two passive coordinates.

    Args:
        robot: The robot.
        x: The x axis: ``(joint, lower, upper, samples)`` [m or rad] or a :class:`MapAxis`.
        y: The y axis, likewise; another joint than ``x``.
        fixed: Values of the other passive coordinates, ``{joint or alias:
            value}`` [m or rad]. Coordinates not given take the variant's
            ``home`` value (registered variants only).
        quantity: One of :data:`MAP_QUANTITIES`, for example ``"sigma_min"``
            or ``"kcm_C_diag:theta_x"``; any registered model's
            (``"ksm_C_trace"``, :mod:`upspu_pin.stiffness.registry`).
        k: Actuator stiffness [N/m] (None: the request's, by default 1000).
        c: Actuator compliance of the KCM [m/N] (None: the request's, by default 0.001).
        request: The sweep's options and the models' parameters (passive leg,
            links, load); None for the defaults.

    Raises:
        UnknownNameError: An unknown joint, alias, quantity or axis.
        ParameterError: Bad axis (fewer than 2 samples, same joint twice, not
            increasing), a fixed value for an axis joint, or a missing fixed
            value on a robot that is not a registered variant.
    """
    ax_x, ax_y = _axis(robot, x, "x"), _axis(robot, y, "y")
    if ax_x.joint == ax_y.joint:
        raise ParameterError("y", ax_y.joint, f"a joint other than the x axis's {ax_x.joint}")
    key, column, label, unit = _quantity(robot, quantity)
    base = _fixed(robot, fixed or {}, (ax_x.joint, ax_y.joint))
    X, Y = np.meshgrid(ax_x.values, ax_y.values)
    joints = list(robot.passive_joints)
    Q = np.tile(base, (X.size, 1))
    Q[:, joints.index(ax_x.joint)] = X.ravel()
    Q[:, joints.index(ax_y.joint)] = Y.ravel()
    given = {name: value for name, value in (("k", k), ("c", c)) if value is not None}
    model = registry.quantity_model(key)
    req = request_of(request, given | ({"models": (model.name,)} if model is not None else {}))
    arrays = sweep(robot, Q, req).as_arrays()  # or, for the paper's three, evaluate_poses(robot, Q, k=k, c=c)
    shape = X.shape
    unreachable = (arrays["outside_joint_limits"] | arrays["outside_strokes"]
                   | arrays["outside_u_limits"]).reshape(shape)
    singular = arrays["singular"].reshape(shape) & ~unreachable
    values = arrays[key] if column is None else arrays[key][:, column]
    values = np.where(unreachable | singular, np.nan, values.reshape(shape))
    if key in ("sigma_min", "condition"):
        values = np.where(singular, arrays[key].reshape(shape), values)

    def kept(name: str) -> np.ndarray:
        return np.where(unreachable, np.nan, arrays[name].reshape(shape))

    return StiffnessMap(
        robot_name=robot.name, x=ax_x, y=ax_y,
        fixed={j: float(v) for j, v in zip(joints, base.tolist()) if j not in (ax_x.joint, ax_y.joint)},
        quantity=quantity, label=label, unit=unit,
        values=values, sigma_min=kept("sigma_min"), condition=kept("condition"),
        unreachable=unreachable, singular=singular,
        k=_scalar("k", req.k), c=_scalar("c", req.c),
        units=dict(zip(robot.passive_joints, robot.passive.units)),
        paper_names={j: a for a, j in axis_aliases(robot).items() if a in ("theta2", "theta3")},
    )


def evaluate_poses(robot: Robot, q: np.ndarray, *, k: float, c: float) -> dict[str, np.ndarray]:
    """The three models at each row of ``q`` (N, n), as arrays; bad poses flagged.

    The keys are those of ``upspu_pin.batch.sweep(...).as_arrays()``:
    ``tsm_C_diag`` (N, n), ``dsm_C_diag`` (N, n), ``kcm_C_diag`` (N, 6) in
    ``TWIST_AXES`` order, ``tsm_C_trace``, ``kcm_C_trace``, ``dsm_C_trace``,
    ``sigma_min``, ``condition`` (N,), and the masks ``valid``, ``singular``,
    ``outside_joint_limits``, ``outside_strokes``, ``outside_u_limits`` (N,).
    This is the per-pose path (one :func:`stiffness_models` call per pose);
    a leg that cannot reach a pose counts as ``outside_strokes`` when its
    length leaves the stroke and as ``outside_u_limits`` when its U cannot.
    """
    N, n = q.shape
    out: dict[str, np.ndarray] = {name: np.full((N, n), np.nan) for name in ("tsm_C_diag", "dsm_C_diag")}
    out["kcm_C_diag"] = np.full((N, 6), np.nan)
    for name in _SCALARS:
        out[name] = np.full(N, np.nan)
    masks: dict[str, np.ndarray] = {name: np.zeros(N, dtype=bool)
             for name in ("singular", "outside_joint_limits", "outside_strokes", "outside_u_limits")}
    for i, qi in enumerate(q):
        try:
            m = stiffness_models(robot, qi, k=k, c=c)
        except JointLimitError:
            masks["outside_joint_limits"][i] = True
            continue
        except UnreachablePoseError as exc:
            masks["outside_strokes" if exc.quantity.startswith("length") else "outside_u_limits"][i] = True
            continue
        except SingularConfigurationError as exc:
            masks["singular"][i] = True
            out["sigma_min"][i] = exc.sigma_min
            out["condition"][i] = exc.sigma_max / exc.sigma_min if exc.sigma_min > 0 else np.inf
            continue
        out["tsm_C_diag"][i], out["dsm_C_diag"][i] = np.diag(m.tsm.C), np.diag(m.dsm.C)
        out["kcm_C_diag"][i] = np.diag(m.kcm.C)
        out["tsm_C_trace"][i], out["kcm_C_trace"][i] = np.trace(m.tsm.C), np.trace(m.kcm.C)
        out["dsm_C_trace"][i] = np.trace(m.dsm.C)
        out["sigma_min"][i], out["condition"][i] = m.sigma_min, m.condition
    out.update(masks)
    out["valid"] = ~(masks["singular"] | masks["outside_joint_limits"] | masks["outside_strokes"]
                     | masks["outside_u_limits"])
    return out


#: Samples per map axis at most (a 2000 x 2000 map is 4e6 poses, about a second of sweep).
MAX_SAMPLES_PER_AXIS = 2000


def _axis(robot: Robot, spec: AxisSpec | MapAxis, which: str) -> MapAxis:
    if isinstance(spec, MapAxis):
        joint, values = resolve_joint(robot, spec.joint), np.asarray(spec.values, dtype=float)
    else:
        if len(spec) != 4:
            raise ParameterError(which, spec, "(joint, lower, upper, samples)")
        name, lo, hi, count = spec
        if not 2 <= int(count) <= MAX_SAMPLES_PER_AXIS:
            raise ParameterError(which, spec, f"between 2 and {MAX_SAMPLES_PER_AXIS} samples")
        if not (np.isfinite(float(lo)) and np.isfinite(float(hi))):
            raise ParameterError(which, spec, "finite bounds")
        joint, values = resolve_joint(robot, name), np.linspace(float(lo), float(hi), int(count))
    if values.ndim != 1 or not 2 <= values.size <= MAX_SAMPLES_PER_AXIS or not np.all(np.diff(values) > 0):
        raise ParameterError(which, spec, "at least 2 increasing, finite values")
    if not np.all(np.isfinite(values)):
        raise ParameterError(which, spec, "finite values")
    unit = robot.passive.units[robot.passive_joints.index(joint)]
    return MapAxis(joint, values, unit)


def _fixed(robot: Robot, fixed: Mapping[str, float], axes: Sequence[str]) -> np.ndarray:
    joints = list(robot.passive_joints)
    home = home_pose(robot)  # the one rule for axes left unset (description/axes.py)
    base = np.array([home[j] for j in joints] if home is not None else [np.nan] * robot.n, dtype=float)
    for name, value in fixed.items():
        joint = resolve_joint(robot, name)
        if joint in axes:
            raise ParameterError(f"fixed {name}", value, "a joint that is not a map axis")
        base[joints.index(joint)] = float(value)
    missing = [j for j, v in zip(joints, base.tolist()) if j not in axes and not np.isfinite(v)]
    if missing:
        raise ParameterError("fixed", dict(fixed), "values for " + ", ".join(missing))
    return base


def _scalar(name: str, value: float | Sequence[float]) -> float:
    """A map's one actuator value (a map of per-leg values is not drawn with one number)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    raise ParameterError(name, value, "one number for a map (per-leg values: sweep the poses instead)")


def _quantity(robot: Robot, quantity: str) -> tuple[str, int | None, str, str]:
    """``(key, column, label, unit)`` of a quantity name (the models from the registry)."""
    models = registry.models()
    scalars = ("sigma_min", "condition", *(f"{m.name}_C_trace" for m in models))
    choices = (*scalars, *(f"{m.name}_C_diag:{a}" for m in models for a in m.axes(robot.passive_joints)))
    if not isinstance(quantity, str):
        raise UnknownNameError("map quantity", str(quantity), choices)
    key, sep, axis = quantity.partition(":")
    if key in scalars and not sep:
        labels = {
            "sigma_min": ("σmin of J_rigid", "1 or m/rad"),
            "condition": ("condition number κ of J_rigid", "1"),
            "dsm_C_trace": ("DSM compliance sum trace(C')", "mixed"),
        }
        name = key.removesuffix("_C_trace").upper()
        return (key, None, *labels.get(key, (f"{name} compliance sum trace(C)", "mixed")))
    spec = registry.quantity_model(key)
    if spec is None or key != f"{spec.name}_C_diag" or not sep:
        raise UnknownNameError("map quantity", quantity, choices)
    model = spec.name.upper()
    if spec.space == "cartesian":
        if axis not in TWIST_AXES:
            raise UnknownNameError(f"{model} axis", axis, TWIST_AXES)
        col = TWIST_AXES.index(axis)
        unit = "m/N" if col < 3 else "rad/(N·m)"
        return key, col, f"{model} compliance {axis} (world-aligned)", unit
    joint = resolve_joint(robot, axis)
    col = robot.passive_joints.index(joint)
    unit = "m/N" if robot.passive.units[col] == "m" else "rad/(N·m)"
    return key, col, f"{model} compliance C[{joint}, {joint}]", unit
