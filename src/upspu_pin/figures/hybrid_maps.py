r"""Stiffness maps of a hybrid machine: a tool-tip quantity over two of its coordinates.

A hybrid map samples two of the machine's coordinates (``hybrid.coordinates``:
the parallel module's passive joints, then the arm's joints) on a grid, holds
the others fixed, and evaluates the tool-tip compliance at every grid pose
with :func:`upspu_pin.hybrid.sweep.hybrid_sweep` (one call for the whole grid;
nothing is recomputed here). Which quantity it holds
(:data:`HYBRID_MAP_QUANTITIES`), [linear; angular] ``LOCAL_WORLD_ALIGNED`` at
the tool tip, ``<axis>`` one of ``TWIST_AXES`` (x, y, z, theta_x, theta_y, theta_z):

* ``C_diag:<axis>``: a diagonal entry of the tool compliance C [m/N or rad/(N·m)];
  ``C_parallel_diag:<axis>``, ``C_arm_diag:<axis>``: of its parallel module's
  part and of its arm's part (the arm alone's compliance);
* ``C_trace_linear`` [m/N], ``C_trace_angular`` [rad/(N·m)]: traces of C's
  blocks; ``C_trace``: their sum (mixed units, like the parallel maps' sums);
* ``stiffness_ratio``: the arm alone's work over the hybrid's under a tool load
  (``force``/``moment``, required), in [0, 1]; NaN at a valid pose where the
  load does no work.

**Coordinates not on an axis.** Passive coordinates not in ``fixed`` take the
parallel module's home pose (:func:`upspu_pin.description.axes.home_pose`,
the one rule of every command); a robot with no home pose must give them.
Arm joints have no default: each one not on an axis must be in ``fixed``. The
middle of the limits is not used, because the arm's pose dominates the tool
compliance and a continuous joint has no middle.

**Names.** An axis or a ``fixed`` key is a passive joint name or alias (``z``,
``theta2`` ...: :func:`upspu_pin.description.axes.resolve_axis`) or an arm
joint name (case-insensitive). A name that means both a passive alias and an
arm joint is refused; the joint names always work.

**Flags.** A grid pose that cannot be evaluated is flagged, and its value is
NaN: ``unreachable`` (a passive coordinate outside its limits, a leg outside
its stroke or U limits, or an arm joint outside its limits) or ``singular``
(the parallel module is singular). Arrays are indexed ``[iy, ix]``, as in
:mod:`upspu_pin.figures.maps`; drawing is :func:`plot_hybrid_map`.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from upspu_pin.batch.request import SweepRequest, request_of
from upspu_pin.description.axes import axis_names, home_pose
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.figures.maps import MAX_SAMPLES_PER_AXIS, AxisSpec, GridMap, MapAxis, StiffnessMap
from upspu_pin.hybrid.kinematics import TOOL_FRAME, resolve_coordinate
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.sweep import HybridSweepResult, hybrid_sweep
from upspu_pin.kinematics.jacobians import TWIST_AXES

#: The quantities a hybrid map can hold; ``<axis>`` is one of ``TWIST_AXES``.
HYBRID_MAP_QUANTITIES = (
    "C_trace_linear", "C_trace_angular", "C_trace", "C_diag:<axis>",
    "C_parallel_diag:<axis>", "C_arm_diag:<axis>", "stiffness_ratio",
)
_TRACES = {"C_trace_linear": ("tool compliance trace, linear block", "m/N"),
           "C_trace_angular": ("tool compliance trace, angular block", "rad/(N·m)"),
           "C_trace": ("tool compliance trace(C)", "mixed")}
_DIAGONALS = {"C_diag": "tool compliance", "C_parallel_diag": "parallel module's part of",
              "C_arm_diag": "arm's part of"}


@dataclass(frozen=True)
class HybridStiffnessMap(GridMap):
    """A tool-tip quantity over a 2-D slice of a hybrid machine's coordinates; arrays ``[iy, ix]``.

    Attributes:
        machine: The hybrid machine's name, for example ``"3ups_pu+asr_twodof"``.
        x: The x axis (``joint`` a passive or an arm joint).
        y: The y axis.
        fixed: Every other coordinate, ``{name: value}`` [m or rad], in ``hybrid.coordinates`` order.
        from_home: The passive coordinates of ``fixed`` taken from the home pose.
        quantity: The quantity's name, for example ``"C_diag:theta_x"``.
        label: A readable name for it, for plots.
        unit: Its unit.
        values: (ny, nx) the quantity; NaN where ``unreachable`` or ``singular``.
        tool_position: (ny, nx, 3) the tool tip in the world [m]; NaN where not valid.
        unreachable: (ny, nx) a passive coordinate outside its limits, a leg outside
            its stroke or U limits, or an arm joint outside its limits.
        singular: (ny, nx) the parallel module is singular (and nothing above).
        frame: The frame of the Cartesian quantities (``LOCAL_WORLD_ALIGNED`` at the tool tip).
        k: Actuator stiffness per leg [N/m].
        joint_stiffness: Arm joint stiffness [N·m/rad or N/m].
        wrench: The tool load [F; M] [N, N·m] of ``stiffness_ratio``, or None.
        units: The unit of every coordinate, ``{name: "m" or "rad"}``.
        paper_names: The paper's names of the passive joints that have one.
        sweep: The :class:`HybridSweepResult` of the grid, poses in row-major ``[iy, ix]`` order.
    """

    machine: str
    x: MapAxis
    y: MapAxis
    fixed: Mapping[str, float]
    from_home: tuple[str, ...]
    quantity: str
    label: str
    unit: str
    values: np.ndarray
    tool_position: np.ndarray
    unreachable: np.ndarray
    singular: np.ndarray
    frame: str
    k: np.ndarray
    joint_stiffness: np.ndarray
    wrench: np.ndarray | None
    units: Mapping[str, str] = field(default_factory=dict)
    paper_names: Mapping[str, str] = field(default_factory=dict)
    sweep: HybridSweepResult | None = field(default=None, repr=False)



def hybrid_stiffness_map(
    hybrid: HybridRobot,
    *,
    x: AxisSpec | MapAxis,
    y: AxisSpec | MapAxis,
    fixed: Mapping[str, float] | None = None,
    quantity: str = "C_trace_linear",
    request: SweepRequest | None = None,
    **options: Any,
) -> HybridStiffnessMap:
    """Evaluate a tool-tip ``quantity`` over a grid of two coordinates of ``hybrid``.

    Args:
        hybrid: The machine.
        x: The x axis: ``(name, lower, upper, samples)`` [m or rad] or a :class:`MapAxis`;
            a passive joint or alias, or an arm joint.
        y: The y axis, likewise; another coordinate than ``x``.
        fixed: Values of other coordinates, ``{name: value}`` [m or rad]. Every
            arm joint not on an axis must be given; passive ones not given take
            the home pose.
        quantity: One of :data:`HYBRID_MAP_QUANTITIES`, for example ``"C_diag:z"``.
        request: The sweep's options (:func:`upspu_pin.hybrid.sweep.hybrid_sweep`): ``k``
            [N/m], one value or one per leg; the tool-tip ``force`` [N] and ``moment``
            [N·m], world axes (``stiffness_ratio`` only); ``workers``, threads.
        **options: Fields of the request to set or replace, by name.

    Raises:
        UnknownNameError: An unknown coordinate, quantity or axis.
        ParameterError: A bad axis (fewer than 2 samples, not increasing, the
            same coordinate twice), a fixed value for an axis, a coordinate
            given twice, a missing value, a load without ``stiffness_ratio``
            or ``stiffness_ratio`` without a load.
    """
    ax_x, ax_y = _axis(hybrid, x, "x"), _axis(hybrid, y, "y")
    if ax_x.joint == ax_y.joint:
        raise ParameterError("y", ax_y.joint, f"a coordinate other than the x axis's {ax_x.joint}")
    req = request_of(request, options)
    loaded = any(req.force) or any(req.moment)
    key, column, label, unit = _quantity(quantity, loaded=loaded)
    base, from_home = _fixed(hybrid, fixed or {}, (ax_x.joint, ax_y.joint))
    X, Y = np.meshgrid(ax_x.values, ax_y.values)
    names = list(hybrid.coordinates)
    Q = np.tile(base, (X.size, 1))
    Q[:, names.index(ax_x.joint)] = X.ravel()
    Q[:, names.index(ax_y.joint)] = Y.ravel()
    n_p = hybrid.parallel.n
    result = hybrid_sweep(hybrid, Q[:, :n_p], Q[:, n_p:], req)
    shape = X.shape
    unreachable = (result.outside_joint_limits | result.outside_strokes | result.outside_u_limits
                   | result.outside_arm_limits).reshape(shape)
    singular = result.singular.reshape(shape) & ~unreachable
    if key == "stiffness_ratio":
        assert result.stiffness_ratio is not None  # a load was checked above
        raw = result.stiffness_ratio
    elif key == "C_trace":
        raw = result.C_trace_linear + result.C_trace_angular
    else:
        raw = getattr(result, key) if column is None else getattr(result, key)[:, column]
    values = np.where(unreachable | singular, np.nan, raw.reshape(shape))
    return HybridStiffnessMap(
        machine=hybrid.name, x=ax_x, y=ax_y,
        fixed={n: float(v) for n, v in zip(names, base.tolist()) if n not in (ax_x.joint, ax_y.joint)},
        from_home=from_home, quantity=quantity, label=label, unit=unit, values=values,
        tool_position=result.tool_position.reshape((*shape, 3)), unreachable=unreachable,
        singular=singular, frame=TOOL_FRAME, k=result.k, joint_stiffness=result.joint_stiffness,
        wrench=result.wrench, units=dict(zip(names, hybrid.units)),
        paper_names={j: a for a, j in axis_names(hybrid.parallel).items() if a in ("theta2", "theta3")},
        sweep=result,
    )


def plot_hybrid_map(result: HybridStiffnessMap, *, ax: Any = None, log: bool | None = None,
                    cmap: str = "viridis") -> Any:
    """Draw ``result`` as the parallel maps are drawn, and return the matplotlib figure.

    The heat map, the hatching of unreachable (grey, ``//``) and singular
    (dark red, ``xx``) poses, the axes and the title are those of
    :func:`upspu_pin.figures.map_plot.plot_stiffness_map`; there are no
    condition-number contours (they belong to the parallel module alone).

    Args:
        result: From :func:`hybrid_stiffness_map`.
        ax: Axes to draw into; default a new figure.
        log: Logarithmic colour scale; default: when the values span more than two decades.
        cmap: A matplotlib colour map name.

    Raises:
        OutputError: matplotlib is not installed.
    """
    from upspu_pin.figures.map_plot import plot_stiffness_map

    return plot_stiffness_map(_drawable(result), ax=ax, log=log, condition_levels=(), cmap=cmap)


def save_hybrid_map(result: HybridStiffnessMap, path: str | os.PathLike[str], **options: Any) -> None:
    """Draw ``result`` (options as :func:`plot_hybrid_map`) and write a PNG atomically.

    Raises:
        OutputError: The folder cannot be written, or matplotlib is missing.
    """
    from upspu_pin.figures.style import save_png

    save_png(plot_hybrid_map(result, **options), path)


def _drawable(result: HybridStiffnessMap) -> StiffnessMap:
    """The view of ``result`` that the parallel maps' drawing reads (no condition number: NaN)."""
    nan = np.full(result.values.shape, np.nan)
    w = result.wrench
    load = "" if w is None else (" under F = ({:g}, {:g}, {:g}) N, M = ({:g}, {:g}, {:g}) N·m".format(*w))
    return StiffnessMap(
        robot_name=result.machine, x=result.x, y=result.y, fixed=result.fixed,
        quantity=result.quantity + load, label=result.label, unit=result.unit, values=result.values,
        sigma_min=nan, condition=nan,
        unreachable=result.unreachable, singular=result.singular, k=float(np.mean(result.k)),
        c=float("nan"), units=result.units, paper_names=result.paper_names,
    )


def _axis(hybrid: HybridRobot, spec: AxisSpec | MapAxis, which: str) -> MapAxis:
    if isinstance(spec, MapAxis):
        name, values = spec.joint, np.asarray(spec.values, dtype=float)
    else:
        if len(spec) != 4:
            raise ParameterError(which, spec, "(coordinate, lower, upper, samples)")
        name, lo, hi, count = spec
        if not 2 <= int(count) <= MAX_SAMPLES_PER_AXIS:
            raise ParameterError(which, spec, f"between 2 and {MAX_SAMPLES_PER_AXIS} samples")
        if not (np.isfinite(float(lo)) and np.isfinite(float(hi))):
            raise ParameterError(which, spec, "finite bounds")
        values = np.linspace(float(lo), float(hi), int(count))
    joint = resolve_coordinate(hybrid, name)
    if values.ndim != 1 or not 2 <= values.size <= MAX_SAMPLES_PER_AXIS or not np.all(np.isfinite(values)) \
            or not np.all(np.diff(values) > 0):
        raise ParameterError(which, spec, "at least 2 increasing, finite values")
    return MapAxis(joint, values, hybrid.units[hybrid.coordinates.index(joint)])


def _fixed(hybrid: HybridRobot, fixed: Mapping[str, float], axes: Sequence[str]
           ) -> tuple[np.ndarray, tuple[str, ...]]:
    """The base pose (all coordinates) and the passive coordinates taken from home."""
    names = list(hybrid.coordinates)
    base = np.full(len(names), np.nan)
    given: dict[str, str] = {}
    for name, value in fixed.items():
        coordinate = resolve_coordinate(hybrid, name)
        if coordinate in axes:
            raise ParameterError(f"fixed {name}", value, "a coordinate that is not a map axis")
        if coordinate in given:
            raise ParameterError("fixed", dict(fixed), f"each coordinate once ({coordinate} is given "
                                 f"as {given[coordinate]} and {name})")
        if not np.isfinite(float(value)):
            raise ParameterError(f"fixed {name}", value, "a finite value")
        given[coordinate] = name
        base[names.index(coordinate)] = float(value)
    home = home_pose(hybrid.parallel) or {}  # the one rule for passive axes left unset
    from_home = tuple(j for j in hybrid.parallel.passive_joints if j not in axes and j not in given
                      and j in home)
    for joint in from_home:
        base[names.index(joint)] = home[joint]
    missing = [j for j, v in zip(names, base.tolist()) if j not in axes and not np.isfinite(v)]
    if missing:
        arm = [j for j in missing if j in hybrid.arm_joints]
        listing = ", ".join(
            f"{j} [{hybrid.units[names.index(j)]}] in [{hybrid.arm_lower[hybrid.arm_joints.index(j)]:g}, "
            f"{hybrid.arm_upper[hybrid.arm_joints.index(j)]:g}]" if j in arm else j for j in missing)
        why = " (arm joints have no default pose)" if arm else f" ({hybrid.parallel.name} has no home pose)"
        raise ParameterError("fixed", dict(fixed), f"values for {listing}{why}")
    return base, from_home


def _quantity(quantity: str, *, loaded: bool) -> tuple[str, int | None, str, str]:
    """``(key, column, label, unit)`` of a quantity name; a load only with ``stiffness_ratio``."""
    choices = (*_TRACES, *(f"{d}:{a}" for d in _DIAGONALS for a in TWIST_AXES), "stiffness_ratio")
    if not isinstance(quantity, str):
        raise UnknownNameError("hybrid map quantity", str(quantity), choices)
    key, sep, axis = quantity.partition(":")
    if key == "stiffness_ratio" and not sep:
        if not loaded:
            raise ParameterError("quantity", quantity, "a tool load (force and/or moment) for the "
                                 "stiffness ratio")
        return key, None, "stiffness ratio, arm alone / hybrid", "1"
    if loaded:
        raise ParameterError("force/moment", quantity, "a load only with quantity stiffness_ratio")
    if key in _TRACES and not sep:
        return (key, None, *_TRACES[key])
    if key not in _DIAGONALS or not sep:
        raise UnknownNameError("hybrid map quantity", quantity, choices)
    if axis not in TWIST_AXES:
        raise UnknownNameError("tool axis", axis, TWIST_AXES)
    col = TWIST_AXES.index(axis)
    return key, col, f"{_DIAGONALS[key]} C[{axis}, {axis}] at the tool tip", "m/N" if col < 3 else "rad/(N·m)"
