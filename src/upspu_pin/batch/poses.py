r"""The batch API: TSM, KCM and DSM figures at many poses at once.

:func:`sweep` computes, at N poses, what :func:`upspu_pin.stiffness_models`
computes at one: leg lengths, the diagonals and traces of the three
compliances, :math:`\sigma_{min}` and the condition number of
:math:`J_{rigid}`, optionally the full matrices. The geometry is the robot's
own (:attr:`~upspu_pin.description.robot.Robot.geometry`, packed by
:mod:`upspu_pin.batch.geometry`), the poses are processed in chunks so that
working memory stays bounded whatever N is, and a bad pose is flagged in a
mask instead of stopping the sweep. The masks are the one validity rule of
:mod:`upspu_pin.kinematics.validity`, applied chunk by chunk to what the
kernel computed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from upspu_pin.batch import budget
from upspu_pin.batch.fallback import PerPoseModels
from upspu_pin.batch.geometry import kernel_geometry
from upspu_pin.batch.grid import PoseGrid, check_grid
from upspu_pin.batch.kernels import actuators, select_kernel
from upspu_pin.batch.outputs import empty
from upspu_pin.batch.pipeline import (
    Buffers,
    Pipeline,
    chunk_bounds,
    even_bounds,
    ordered_map,
    resolve_workers,
)
from upspu_pin.batch.request import SweepRequest, request_of
from upspu_pin.batch.result import SweepResult, full_matrices
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError
from upspu_pin.kinematics.coordinates import real_array
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES
from upspu_pin.mechanics.actuators import per_leg
from upspu_pin.stiffness import registry

#: Poses per chunk of the numpy kernel: its temporaries take about 20 kB a
#: pose at n = m = 6 with full matrices, so a chunk stays under 200 MB.
NUMPY_CHUNK = 8192
#: Poses per chunk of the numba kernel. It has no per-pose temporaries; the chunk bounds the
#: leg-vector buffer and keeps it and the mask temporaries in cache (16384: 3-4 % faster
#: than 65536, measured), and sets how often progress is reported.
NUMBA_CHUNK = 1 << 14
#: Poses per chunk at most when models are computed per pose (:mod:`upspu_pin.batch.fallback`,
#: 0.1-1 ms a pose): chunks small enough to spread over the threads and to report progress.
PER_POSE_CHUNK = 256


def default_chunk(kernel: str) -> int:
    """The default poses per chunk with ``kernel``: :data:`NUMBA_CHUNK` or :data:`NUMPY_CHUNK`.

    A sweep smaller than two chunks runs in one thread: splitting it further
    was measured slower (each chunk costs about 0.1 ms of Python and numpy
    calls, and the masks' numpy calls hold the GIL).
    """
    return NUMBA_CHUNK if kernel == "numba" else NUMPY_CHUNK

def sweep(
    robot: Robot,
    q: PoseGrid | Sequence[Sequence[float]] | np.ndarray,
    request: SweepRequest | None = None,
    /,
    **options: Any,
) -> SweepResult:
    r"""TSM, KCM and DSM figures (and any other registered model asked for) at N poses.

    At every valid pose the values equal those of
    :func:`upspu_pin.stiffness_models` (to about 1e-12 relative to each
    matrix's largest entry). The KCM is expressed in ``LOCAL_WORLD_ALIGNED``
    at the platform centre, axes (x, y, z, theta_x, theta_y, theta_z). A model
    that no batch kernel computes (``models=("ksm",)``, see
    :mod:`upspu_pin.stiffness.registry`) is computed per pose, by its own
    function (:mod:`upspu_pin.batch.fallback`): the per-pose numbers exactly.

    Bad poses do not stop the sweep; they are flagged, and their model values
    (``tsm_*``, ``kcm_*``, ``dsm_*``, full matrices) are NaN. The flags are
    the validity rule of :mod:`upspu_pin.kinematics.validity`, the same that
    the per-pose route enforces (:func:`upspu_pin.stiffness_models` raises
    the error of the first part that fails):

    * ``outside_joint_limits``: a passive coordinate outside its limits
      (inclusive; :class:`~upspu_pin.errors.JointLimitError` per pose);
    * ``outside_strokes``: a leg length outside its stroke
      (:class:`~upspu_pin.errors.UnreachablePoseError`, quantity ``length``);
    * ``outside_u_limits``: a leg's U cannot point the leg at its socket
      with both U angles within their limits
      (:class:`~upspu_pin.errors.UnreachablePoseError`, quantity a U angle
      or ``U reach``);
    * ``singular``: :math:`\sigma_{min} \le 10^{-6} \sigma_{max}` of
      :math:`J_{rigid}` (:data:`~upspu_pin.kinematics.validity.SINGULAR_RTOL`),
      or NaN (:class:`~upspu_pin.errors.SingularConfigurationError`).

    Every flag is computed at every pose. ``valid`` is the complement of
    their union; with ``limits=False`` the three limit flags are reported but
    do not mask (only ``singular`` does).

    The chunks run on ``workers`` threads (the kernels release the GIL); the
    chunk boundaries depend on ``chunk_size`` only, never on ``workers``, so neither do the results,
    bit for bit.

    Args:
        robot: The robot.
        q: (N, n) passive coordinates [m, rad], columns ``robot.passive_joints``, or a
            :class:`~upspu_pin.batch.grid.PoseGrid` (its poses, the last axis fastest; the
            result keeps the grid, and :meth:`SweepResult.to_xarray` gives one dimension per axis).
        request: The options (:class:`~upspu_pin.batch.request.SweepRequest`:
            models, k, c, full, kernel, limits, chunk_size, workers,
            max_poses, progress, notify, ...); None for the defaults.
        **options: Fields of the request to set or replace, by name.

    Returns:
        The arrays, masks, axis labels and units.

    Raises:
        ConfigurationError: ``q`` is not an (N, n) array of finite numbers (the
            shape is checked first; the values chunk by chunk, as each chunk copies
            its poses, and the error names the first bad pose).
        ParameterError: Bad ``k``, ``c``, ``chunk_size`` or ``workers``.
        UnknownNameError: Unknown kernel, model or option.
        MissingDependencyError: ``kernel="numba"`` without numba installed.
        SizeLimitError: More poses than the limit, or than memory allows.
    """
    req = request_of(request, options)
    grid = q if isinstance(q, PoseGrid) else None
    if isinstance(q, PoseGrid):
        check_grid(robot, q)
        count = q.size
    else:
        given = pose_array(robot, q)
        count = given.shape[0]
    budget.check_poses(count, n=robot.n, m=robot.m, full=req.full, max_poses=req.max_poses)
    if grid is not None:
        given = grid.q  # materialised once the size is known to fit
    pipe, step = prepare(robot, count, req)
    # Chunks of the size asked for; by default as many, of even sizes (a better split over threads).
    bounds = chunk_bounds(count, step) if req.chunk_size is not None else even_bounds(count, step)
    # One chunk runs in the caller's thread whatever ``workers`` says (the request checked it).
    threads = 1 if len(bounds) <= 1 else min(resolve_workers(req.workers), len(bounds))
    out = pipe.allocate(count)
    qa = empty((count, robot.n))  # the result's own copy, written chunk by chunk

    def run(span: tuple[int, int]) -> int:
        # Each chunk copies its poses and checks them while they are in cache (one pass over
        # the caller's array, not three), then computes from its copy: the result's q is what
        # its numbers were computed from. A non-finite pose stops the sweep at its chunk; the
        # chunks are consumed in order, so the error names the first such pose.
        start, stop = span
        rows = qa[start:stop]
        rows[...] = given[start:stop]
        check_finite(robot, rows, first=start)
        pipe.fill(rows, out.rows(start, stop))
        return stop

    for stop in ordered_map(run, bounds, workers=threads):
        if req.progress is not None:
            req.progress(stop, count)
    return assemble(robot, pipe, qa, out, grid=grid)


def prepare(robot: Robot, count: int, request: SweepRequest) -> tuple[Pipeline, int]:
    """The checked options of a sweep of ``count`` poses: its pipeline and chunk size.

    Raises:
        ParameterError: Bad ``k`` or ``c``.
        MissingDependencyError: ``kernel="numba"`` without numba installed.
    """
    kq = np.array(per_leg("k", request.k, robot.m), dtype=float)
    cq = np.array(per_leg("c", request.c, robot.m), dtype=float)
    name, evaluate = select_kernel(request.kernel, count=count, geom=kernel_geometry(robot.geometry),
                                   notify=request.notify, full=request.full)
    step = request.chunk_size if request.chunk_size is not None else default_chunk(name)
    if request.models and request.chunk_size is None:
        step = min(step, PER_POSE_CHUNK)
    per_pose = (PerPoseModels(robot, tuple(registry.get(m) for m in request.models), request.parameters,
                              request.full) if request.models else None)
    pipe = Pipeline.create(robot.geometry, actuators(kq, cq), name, evaluate, full=request.full,
                           limits=request.limits, per_pose=per_pose)
    return pipe, step


def assemble(robot: Robot, pipe: Pipeline, q: np.ndarray, buffers: Buffers, *,
             grid: PoseGrid | None = None) -> SweepResult:
    """The :class:`SweepResult` of poses ``q`` whose chunks ``pipe`` filled in (``grid``'s, if given)."""
    out = buffers.out
    return SweepResult(
        q=q,
        leg_lengths=out.leg_lengths,
        tsm_C_diag=out.tsm_C_diag,
        kcm_C_diag=out.kcm_C_diag,
        tsm_C_trace=out.tsm_C_trace,
        kcm_C_trace=out.kcm_C_trace,
        sigma_min=out.sigma_min,
        condition=out.condition,
        sigma_sq_sum=out.sigma_sq_sum,
        singular=out.singular,
        outside_joint_limits=out.outside_joint_limits,
        outside_strokes=out.outside_strokes,
        outside_u_limits=out.outside_u_limits,
        passive_joints=robot.passive_joints,
        units=robot.passive.units,
        kcm_axes=TWIST_AXES,
        frame=CARTESIAN_FRAME,
        k=pipe.actuators.k,
        c=pipe.actuators.c,
        limits=pipe.limits,
        kernel=pipe.kernel,
        full=full_matrices(out.tsm_K, out.tsm_C, out.kcm_C, out.sigma_sq_sum) if pipe.full else None,
        extra=buffers.extra,
        models=(*registry.kernel_models(), *(m.name for m in pipe.per_pose.models)) if pipe.per_pose
        else registry.kernel_models(),
        grid=grid,
    )


def checked_poses(robot: Robot, q: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """``q`` as a new C-contiguous (N, n) float array, checked.

    Raises:
        ConfigurationError: Not (N, n) numbers, or one is NaN or infinite
            (the error shows the first bad row).
    """
    qa = _as_poses(robot, q, copy=True)
    check_finite(robot, qa)
    return qa


def pose_array(robot: Robot, q: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """``q`` as an (N, n) float array, its shape checked, but not its values (:func:`check_finite`).

    A float array is returned as it is, in any layout (not copied).

    Raises:
        ConfigurationError: Not (N, n) numbers.
    """
    return _as_poses(robot, q, copy=False)


def check_finite(robot: Robot, q: np.ndarray, *, first: int = 0) -> None:
    """Check that the poses ``q`` (rows ``first``, ``first + 1``, ... of a sweep's) are finite.

    Raises:
        ConfigurationError: One is NaN or infinite (the error shows the first
            bad row, numbered from ``first``).
    """
    if not np.isfinite(q).all():
        row = int(np.argmin(np.isfinite(q).all(axis=1)))
        raise ConfigurationError(q[row].tolist(), f"finite values (pose {first + row}); {_expected(robot)}")


def _expected(robot: Robot) -> str:
    names = ", ".join(f"{j} [{u}]" for j, u in zip(robot.passive.joints, robot.passive.units))
    return f"an (N, {robot.n}) array of real numbers (no booleans or complex), columns {names}"


def _as_poses(robot: Robot, q: Sequence[Sequence[float]] | np.ndarray, *, copy: bool) -> np.ndarray:
    try:
        qa = real_array(q, ndim=2, copy=copy)
    except (TypeError, ValueError, OverflowError):
        shape = f"array of shape {np.shape(q)}" if isinstance(q, np.ndarray) and q.ndim != 2 else q
        raise ConfigurationError(shape, _expected(robot)) from None
    if qa.shape[1] != robot.n:
        raise ConfigurationError(f"array of shape {qa.shape}", _expected(robot))
    return np.ascontiguousarray(qa) if copy else qa
