r"""Sweeps and maps of the hybrid machine over passive × arm coordinates.

:func:`hybrid_sweep` evaluates the tool-tip compliance
(:func:`~upspu_pin.hybrid.stiffness.tool_compliance`) and, under a load, the
comparison with the arm alone (:func:`~upspu_pin.hybrid.comparison.compare_compliance`)
at N poses ``(q_passive, arm_q)``, through those public per-pose functions,
so a sweep gives at each valid pose exactly what the per-pose route gives.
A bad pose does not stop it: it is flagged in a mask (the validity rule of
the parallel module, :mod:`upspu_pin.kinematics.validity`, and the arm's
joint limits) and its values are NaN. :func:`hybrid_grid` builds the poses of
a Cartesian grid.

Every per-pose function is thread-safe (each thread borrows its own scratch
space), so ``workers > 1`` splits the poses over threads; the results are the
serial ones bit for bit, in order. Whether threads pay depends on how much of
the per-pose time releases the GIL (``benchmarks/bench_hybrid.py`` measures it).

Tool-tip quantities are [linear; angular], ``LOCAL_WORLD_ALIGNED`` at the tool tip.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from upspu_pin.batch.budget import Estimate, check_count, sweep_estimate
from upspu_pin.batch.pipeline import resolve_workers
from upspu_pin.batch.request import SweepRequest, request_of
from upspu_pin.errors import (
    ConfigurationError,
    JointLimitError,
    ParameterError,
    SingularConfigurationError,
    UnknownNameError,
    UnreachablePoseError,
)
from upspu_pin.hybrid.comparison import compare_compliance
from upspu_pin.hybrid.kinematics import TOOL_FRAME
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.stiffness import tool_compliance
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.kinematics.validity import outside
from upspu_pin.mechanics.actuators import per_leg
from upspu_pin.mechanics.loads import applied_wrench

#: Rough cost of one pose on one core [s]: 3,000-7,000 poses/s measured (docs/hybrid.md, Speed).
SECONDS_PER_POSE = 3e-4
#: Default pose limit of a hybrid sweep or grid (about five minutes by
#: :data:`SECONDS_PER_POSE`), unless ``max_poses`` or ``UPSPU_MAX_POSES`` sets
#: one on purpose: the sweeps' 10,000,000 would be about 50 minutes here.
MAX_POSES = 1_000_000
#: The masks of a hybrid sweep, in order.
MASK_KEYS = ("valid", "outside_joint_limits", "outside_strokes", "outside_u_limits",
             "outside_arm_limits", "singular")


@dataclass(frozen=True)
class HybridSweepResult:
    """The tool-tip compliance at N poses of a hybrid machine.

    Attributes:
        q_passive: (N, n_passive) passive coordinates [m, rad].
        arm_q: (N, n_arm) arm joint values [rad or m].
        tool_position: (N, 3) the tool tip in the world [m] (NaN where the pose is invalid).
        C_diag: (N, 6) diagonal of the tool compliance C [m/N, rad/(N·m)], ``axes``.
        C_parallel_diag: (N, 6) of its parallel module's part.
        C_arm_diag: (N, 6) of its arm's part (= the arm alone's compliance).
        C_trace_linear: (N,) trace of C's linear block [m/N].
        C_trace_angular: (N,) trace of C's angular block [rad/(N·m)].
        stiffness_ratio: (N,) the arm alone's work over the hybrid's under
            ``wrench`` (in [0, 1]), or None without a load.
        C: (N, 6, 6) the full tool compliance with ``full``, else None.
        valid: (N,) no flag below is set.
        outside_joint_limits: (N,) a passive coordinate outside its limits.
        outside_strokes: (N,) a leg outside its stroke.
        outside_u_limits: (N,) a leg's U cannot reach within its limits.
        outside_arm_limits: (N,) an arm joint outside its limits.
        singular: (N,) the parallel module is singular.
        coordinates: Names of the columns of ``q_passive`` then ``arm_q``.
        units: Their units.
        axes: Labels of the Cartesian columns, [linear; angular].
        frame: Their frame.
        k: Actuator stiffness per leg [N/m].
        joint_stiffness: Arm joint stiffness [N·m/rad or N/m].
        wrench: The load [F; M] [N, N·m] of ``stiffness_ratio``, or None.
        workers: Threads used.

    The four flags of the parallel module are the first part of its validity
    rule that fails (in the rule's order, as the per-pose route's error
    says), so at most one is set per pose; ``outside_arm_limits`` is set
    wherever an arm joint is outside its limits, whatever the parallel module.
    """

    q_passive: np.ndarray
    arm_q: np.ndarray
    tool_position: np.ndarray
    C_diag: np.ndarray
    C_parallel_diag: np.ndarray
    C_arm_diag: np.ndarray
    C_trace_linear: np.ndarray
    C_trace_angular: np.ndarray
    stiffness_ratio: np.ndarray | None
    C: np.ndarray | None
    valid: np.ndarray
    outside_joint_limits: np.ndarray
    outside_strokes: np.ndarray
    outside_u_limits: np.ndarray
    outside_arm_limits: np.ndarray
    singular: np.ndarray
    coordinates: tuple[str, ...]
    units: tuple[str, ...]
    axes: tuple[str, ...]
    frame: str
    k: np.ndarray
    joint_stiffness: np.ndarray
    wrench: np.ndarray | None
    workers: int

    def __len__(self) -> int:
        return int(self.valid.shape[0])

    def to_xarray(self) -> Any:
        """The sweep as an ``xarray.Dataset`` with one ``pose`` dimension (the ``xarray`` extra).

        See :func:`upspu_pin.hybrid.export.hybrid_dataset` for its dimensions and units.

        Raises:
            MissingDependencyError: xarray is not installed.
        """
        from upspu_pin.hybrid.export import hybrid_dataset

        return hybrid_dataset(self)

    def as_arrays(self) -> dict[str, np.ndarray]:
        """Every per-pose array by name (None entries left out)."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray) and value.ndim >= 1 and value.shape[0] == len(self) \
                    and f.name not in ("k", "joint_stiffness", "wrench"):
                out[f.name] = value
        return out


def check_size(hybrid: HybridRobot, count: int, *, max_poses: int | None = None) -> None:
    """Refuse a hybrid sweep (or grid) of ``count`` poses over the sweeps' pose limit.

    The one rule of :func:`upspu_pin.batch.budget.check_count` (``max_poses``,
    ``UPSPU_MAX_POSES``, the memory available), with the hybrid's sizes: n
    coordinates, m legs, and the full (N, 6, 6) compliance it always holds.
    Without a limit set on purpose, :data:`MAX_POSES` lowers the sweeps' default.

    The time in the message is the hybrid's (:data:`SECONDS_PER_POSE`), not
    the parallel sweep's.

    Raises:
        SizeLimitError: Over the limit.
    """
    memory = sweep_estimate(count, n=hybrid.n, m=hybrid.parallel.m, full=True).memory
    check_count("hybrid poses", count, keyword="max_poses", given=max_poses,
                estimate=Estimate(memory, float(count) * SECONDS_PER_POSE),
                cap=("hybrid_sweep", MAX_POSES))


def hybrid_grid(
    hybrid: HybridRobot,
    values: Mapping[str, Sequence[float] | np.ndarray],
    *,
    max_poses: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The poses of a Cartesian grid: every combination of the given coordinate values.

    Args:
        hybrid: The machine.
        values: Values per coordinate name (``hybrid.coordinates``: passive
            joints and arm joints), every coordinate given; the first varies slowest.
        max_poses: The largest grid; None: ``UPSPU_MAX_POSES`` or the default
            limit of :mod:`upspu_pin.batch.budget` (the sweep's own limit).

    Returns:
        ``(q_passive, arm_q)``: (N, n_passive) and (N, n_arm), rows paired.

    Raises:
        UnknownNameError: A name that is not a coordinate.
        ParameterError: A coordinate missing, empty or not finite.
        SizeLimitError: Too many poses (:func:`check_size`), before any is built.
    """
    names = hybrid.coordinates
    for name in values:
        if name not in names:
            raise UnknownNameError("hybrid coordinate", name, names)
    missing = [n for n in names if n not in values]
    if missing:
        raise ParameterError("values", ", ".join(missing), "values for every coordinate: " + ", ".join(names))
    axes = [np.atleast_1d(np.asarray(values[n], dtype=float)) for n in names]
    for name, axis in zip(names, axes):
        if axis.ndim != 1 or axis.size == 0 or not np.isfinite(axis).all():
            raise ParameterError(name, axis.tolist(), "one or more finite values")
    size = math.prod(a.size for a in axes)
    check_size(hybrid, size, max_poses=max_poses)
    grid = np.array(list(itertools.product(*axes)), dtype=float).reshape(size, len(names))
    n_p = hybrid.parallel.n
    return grid[:, :n_p].copy(), grid[:, n_p:].copy()


def hybrid_sweep(
    hybrid: HybridRobot,
    q_passive: Sequence[Sequence[float]] | np.ndarray,
    arm_q: Sequence[Sequence[float]] | np.ndarray,
    request: SweepRequest | None = None,
    /,
    **options: Any,
) -> HybridSweepResult:
    """The tool-tip compliance at N poses (and the stiffness ratio under a load).

    Args:
        hybrid: The machine.
        q_passive: (N, n_passive) passive coordinates [m, rad].
        arm_q: (N, n_arm) arm joint values [rad or m], rows paired with ``q_passive``.
        request: The sweep's options (:class:`~upspu_pin.batch.request.SweepRequest`): ``k``
            [N/m], one value or one per leg; ``force`` [N] and ``moment`` [N·m] at the tool
            tip, world axes, the load of ``stiffness_ratio`` (zero: no ratio); ``full``,
            also the full (N, 6, 6) compliance; ``workers``, threads (None: every core;
            the results are the same bits whatever it is); ``max_poses``, the largest N
            (None: ``UPSPU_MAX_POSES`` or the hybrid default, :func:`check_size`).
            The tool-tip compliance is the only model: ``models`` is refused.
        **options: Fields of the request to set or replace, by name.

    Raises:
        ConfigurationError: The arrays are not (N, n_passive) and (N, n_arm) finite numbers.
        ParameterError: Bad ``k``, load or ``workers``.
        SizeLimitError: N over the limit, before anything is computed.
    """
    req = request_of(request, options)
    if req.models:
        raise ParameterError("models", req.models, "none: a hybrid sweep computes the tool-tip compliance")
    k, full, max_poses = req.k, req.full, req.max_poses
    workers = resolve_workers(req.workers)
    try:  # before anything is copied or allocated
        rows: int | None = len(q_passive)
    except TypeError:
        rows = None
    if rows is not None:
        check_size(hybrid, rows, max_poses=max_poses)
    qp = _poses(q_passive, hybrid.parallel.n, "q_passive", hybrid.parallel.passive_joints)
    if rows is None:
        check_size(hybrid, qp.shape[0], max_poses=max_poses)
    qa = _poses(arm_q, hybrid.n_arm, "arm_q", hybrid.arm_joints)
    if qp.shape[0] != qa.shape[0]:
        raise ConfigurationError(f"{qp.shape[0]} and {qa.shape[0]} rows",
                                 "q_passive and arm_q with as many rows")
    kq = per_leg("k", k, hybrid.parallel.m)
    load = applied_wrench(req.force, req.moment)
    wrench = load if load.any() else None
    count = qp.shape[0]
    C = np.full((count, 6, 6), np.nan)
    C_par, C_arm = np.full((count, 6), np.nan), np.full((count, 6), np.nan)
    tool, ratio = np.full((count, 3), np.nan), np.full(count, np.nan)
    flags: dict[str, np.ndarray] = {key: np.zeros(count, dtype=bool) for key in MASK_KEYS[1:]}

    def run(rows: range) -> None:
        for i in rows:
            try:
                tc = tool_compliance(hybrid, qp[i], qa[i], k=kq.tolist())
            except JointLimitError as exc:  # an arm joint's is flagged below, for every pose
                if exc.joint not in hybrid.arm_joints:
                    flags["outside_joint_limits"][i] = True
                continue
            except UnreachablePoseError as exc:
                stroke = exc.quantity.startswith("length")
                flags["outside_strokes" if stroke else "outside_u_limits"][i] = True
                continue
            except SingularConfigurationError:
                flags["singular"][i] = True
                continue
            C[i], C_par[i], C_arm[i] = tc.C, np.diag(tc.C_parallel), np.diag(tc.C_arm)
            tool[i] = tc.tool_position
            if wrench is not None:
                with contextlib.suppress(ParameterError):  # the load does no work here: no ratio
                    ratio[i] = compare_compliance(tc, wrench).stiffness_ratio

    chunks = [range(s, min(count, s + max(1, -(-count // workers)))) for s in
              range(0, count, max(1, -(-count // workers)))]
    if workers == 1 or count < 2:
        run(range(count))
    else:
        with ThreadPoolExecutor(max_workers=workers) as pool:
            for future in [pool.submit(run, rows) for rows in chunks]:
                future.result()
    arm_out: np.ndarray = np.asarray(outside(qa, hybrid.arm_lower, hybrid.arm_upper), dtype=bool)
    flags["outside_arm_limits"] = np.any(arm_out, axis=1, keepdims=False).astype(bool)
    valid = ~np.any(np.stack(list(flags.values())), axis=0)
    diag = np.diagonal(C, axis1=1, axis2=2).copy()
    return HybridSweepResult(
        q_passive=qp, arm_q=qa, tool_position=tool, C_diag=diag, C_parallel_diag=C_par, C_arm_diag=C_arm,
        C_trace_linear=diag[:, :3].sum(axis=1), C_trace_angular=diag[:, 3:].sum(axis=1),
        stiffness_ratio=ratio if wrench is not None else None, C=C if full else None, valid=valid,
        **flags, coordinates=hybrid.coordinates, units=hybrid.units, axes=TWIST_AXES, frame=TOOL_FRAME,
        k=kq, joint_stiffness=hybrid.joint_stiffness.copy(), wrench=wrench, workers=workers,
    )


def _poses(values: object, n: int, name: str, columns: Sequence[str]) -> np.ndarray:
    expected = f"an (N, {n}) array of finite numbers, columns {', '.join(columns)}"
    try:
        arr = np.array(values, dtype=float, order="C")
    except (TypeError, ValueError):
        raise ConfigurationError(values, f"{name}: {expected}") from None
    if arr.ndim != 2 or arr.shape[1] != n or arr.shape[0] < 1:
        raise ConfigurationError(f"array of shape {arr.shape}", f"{name}: {expected}")
    if not np.isfinite(arr).all():
        row = int(np.argmin(np.isfinite(arr).all(axis=1)))
        raise ConfigurationError(arr[row].tolist(), f"{name}: finite values (pose {row}); {expected}")
    return arr
