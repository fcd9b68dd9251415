"""The size guard: refuse a batch job that would not fit, before any memory is taken.

A sweep keeps a few hundred bytes per pose (its grid, outputs and masks), a
design sweep loads one URDF per design, an animation keeps every frame in
the scene it sends. Each has a limit here, with a clear error that gives the
estimate (memory and time) and the limit. A user can raise a limit on
purpose, in Python with the keyword (``max_poses=``...), on the command line
with the option (``--max-poses``...), or for every call with the environment
variable (``UPSPU_MAX_POSES``...).

=========================  ============  ========================================
what                       default       raised with
=========================  ============  ========================================
poses of one sweep         10,000,000    ``max_poses``, ``UPSPU_MAX_POSES``
designs of a design sweep  10,000        ``max_designs``, ``UPSPU_MAX_DESIGNS``
frames of an animation     2,000         ``max_frames``, ``UPSPU_MAX_FRAMES``
=========================  ============  ========================================

Without a raised limit, a sweep is also refused when its estimated memory
exceeds the memory the system has available (``MemAvailable``); a limit
raised on purpose skips that check. A streamed sweep (written to disk or
reduced chunk by chunk, :mod:`upspu_pin.batch.stream`) holds no results:
its estimate (``stored=False``) is that of :data:`STREAMED_POSES` poses
whatever the count, while the pose limit still applies.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from upspu_pin.errors import ParameterError, SizeLimitError, format_bytes, limit_variable

#: Default limits, by the name of their keyword.
DEFAULT_LIMITS = {"max_poses": 10_000_000, "max_designs": 10_000, "max_frames": 2_000}
#: Environment variables that raise (or lower) each limit.
ENV_VARS = {keyword: limit_variable(keyword) for keyword in DEFAULT_LIMITS}
#: Rough cost of one pose on one core, per kernel, divided by n * m (degrees of freedom times
#: legs) [s]. Measured (issue 23) as CPU time of one-thread streamed sweeps of 2e5 (numpy) and
#: 5e5 (numba, loaded from its cache) poses of 3ups_pu, and 1e5 (numpy) of 6ups_ppps, on the
#: shared 2-core test machine, and extrapolated linearly: numpy took 2.0-2.7 us a pose on
#: 3ups_pu (n * m = 9) and 12-13.5 us on 6ups_ppps (36), numba 0.17-0.22 us on 3ups_pu (numba on
#: 6ups_ppps is scaled, not measured). With 8 other jobs on the 2 cores, wall time was 3.5-4x
#: the CPU time.
SECONDS_PER_POSE_NM = {"numpy": 0.3e-6, "numba": 0.022e-6}
#: Rough cost of writing one pose, per output format [s] (streamed writers, 3ups_pu, CPU time
#: measured as above, less the kernel's): CSV 13-16 us, NPZ 0.7-1.5 us, Zarr (zstd) 3.6-7.3 us
#: (12 us on 6ups_ppps).
SECONDS_PER_POSE_WRITTEN = {"csv": 15e-6, "npz": 1e-6, "zarr": 8e-6}
#: A pose of the numpy kernel on a 6 x 6 robot, for the design sweep's rough estimate [s].
SECONDS_PER_POSE = SECONDS_PER_POSE_NM["numpy"] * 36
SECONDS_PER_DESIGN = 0.3
SECONDS_PER_FRAME = 5e-3
#: Poses whose results a streamed sweep (results written chunk by chunk, or reduced) holds
#: at most at once: a few chunks in flight per worker, and the writers' buffers.
STREAMED_POSES = 1 << 20
#: Bytes per frame of an animation (transforms of every shape, as sent) [B].
BYTES_PER_FRAME = 4_200


@dataclass(frozen=True)
class Estimate:
    """What a job is expected to take.

    Attributes:
        memory: [bytes].
        seconds: [s].
    """

    memory: float
    seconds: float


def limit(keyword: str, given: int | None = None) -> tuple[int, bool]:
    """The limit in force for ``keyword`` and whether it was set on purpose.

    ``given`` (the keyword's value) wins, then the environment variable, then
    :data:`DEFAULT_LIMITS`.

    Raises:
        ParameterError: ``given`` or the environment variable is not a whole number >= 1.
    """
    if given is not None:
        if isinstance(given, bool) or not isinstance(given, int) or given < 1:
            raise ParameterError(keyword, given, "a whole number >= 1")
        return given, True
    text = os.environ.get(ENV_VARS[keyword], "").strip()
    if text:
        if not (text.isascii() and text.isdigit()) or int(text) < 1:
            raise ParameterError(ENV_VARS[keyword], text, "a whole number >= 1 (ASCII digits)")
        return int(text), True
    return DEFAULT_LIMITS[keyword], False


def sweep_kernel(kernel: str, count: int) -> str:
    """The kernel a sweep of ``count`` poses runs: ``kernel``, or for ``"auto"`` the one it picks.

    ``"auto"`` is resolved by :func:`upspu_pin.batch.kernels.auto_kernel`, the
    rule the sweep itself follows.
    """
    if kernel != "auto":
        return kernel
    from upspu_pin.batch.kernels import auto_kernel

    return auto_kernel(count)


def seconds_per_pose(kernel: str, *, n: int, m: int, output: str | None = None) -> float:
    """The rough time of one pose on one core [s]: kernel ``"numpy"`` or ``"numba"``, plus the writer.

    Args:
        kernel: The kernel that runs (``"auto"`` counts as numpy).
        n: Degrees of freedom.
        m: Legs.
        output: ``"csv"``, ``"npz"``, ``"zarr"`` or None (nothing written).
    """
    compute = SECONDS_PER_POSE_NM.get(kernel, SECONDS_PER_POSE_NM["numpy"]) * n * m
    return compute + (SECONDS_PER_POSE_WRITTEN.get(output, 0.0) if output else 0.0)


def sweep_estimate(
    count: int, *, n: int = 6, m: int = 6, full: bool = False, stored: bool = True,
    kernel: str = "auto", output: str | None = None,
) -> Estimate:
    """Memory and time of a sweep of ``count`` poses (grid, outputs, masks, temporaries).

    ``stored=False``: the results are streamed (written or reduced chunk by
    chunk), so at most :data:`STREAMED_POSES` poses are held at once. The time
    is that of one core with the kernel the sweep runs (:func:`sweep_kernel`)
    and, with ``output`` (``"csv"``, ``"npz"`` or ``"zarr"``), its writer
    (:func:`seconds_per_pose`).
    """
    # q, leg lengths, diagonals, traces, sigma_min, condition, sigma_sq_sum, masks, temporaries
    per_pose = 8 * (4 * n + m + 13) + 8 + (8 * (4 * n * n + 36) if full else 0)
    held = count if stored else min(count, STREAMED_POSES)
    seconds = seconds_per_pose(sweep_kernel(kernel, count), n=n, m=m, output=output)
    return Estimate(float(held) * per_pose, float(count) * seconds)


def check_poses(
    count: int, *, n: int = 6, m: int = 6, full: bool = False, max_poses: int | None = None,
    stored: bool = True, kernel: str = "auto", output: str | None = None,
) -> Estimate:
    """Refuse a sweep of ``count`` poses over the limit; return its estimate.

    Call it before allocating anything that grows with ``count`` (a grid, the
    outputs).

    Args:
        count: Poses (an exact integer; may be astronomically large).
        n: Degrees of freedom.
        m: Legs.
        full: Whether full matrices are kept.
        max_poses: The limit; None takes ``UPSPU_MAX_POSES`` or the default.
        stored: Whether all results are held in memory (False: streamed to
            disk or reduced; the memory estimate does not grow with ``count``).
        kernel: The ``kernel=`` of the sweep, for the time (``"auto"``: the one it picks).
        output: The format written (``"csv"``, ``"npz"``, ``"zarr"``), for the time.

    Raises:
        SizeLimitError: Over the limit, or (limit not raised) more memory than available.
    """
    estimate = sweep_estimate(count, n=n, m=m, full=full, stored=stored, kernel=kernel, output=output)
    return check_count("poses", count, keyword="max_poses", given=max_poses, estimate=estimate)


def check_designs(count: int, *, poses: int, max_designs: int | None = None) -> Estimate:
    """Refuse a design sweep of ``count`` designs (``poses`` poses in all) over the limit."""
    estimate = Estimate(float(poses) * 8 * 40, count * SECONDS_PER_DESIGN + poses * SECONDS_PER_POSE)
    return check_count("designs", count, keyword="max_designs", given=max_designs, estimate=estimate)


def check_frames(count: int, *, max_frames: int | None = None) -> Estimate:
    """Refuse an animation of ``count`` frames over the limit; return its estimate."""
    estimate = Estimate(float(count) * BYTES_PER_FRAME, float(count) * SECONDS_PER_FRAME)
    return check_count("frames", count, keyword="max_frames", given=max_frames, estimate=estimate)


def check_count(
    what: str, count: int, *, keyword: str, given: int | None, estimate: Estimate,
    cap: tuple[str, int] | None = None,
) -> Estimate:
    """The one size rule of every batch job: refuse ``count`` items over the limit in force.

    The limit is :func:`limit` of ``keyword`` and ``given``; without one set on
    purpose, ``cap`` (a job's own ``(name, default)``, for example
    ``("frequency_map", 600_000)``) lowers it, and an ``estimate`` of more
    memory than the system has available is refused too.

    Returns:
        ``estimate``.

    Raises:
        SizeLimitError: Over the limit, or more memory than available.
        ParameterError: ``given`` or the environment variable is not a whole number >= 1.
    """
    limit_in_force, on_purpose = limit(keyword, given)
    reason = ""
    if cap is not None and not on_purpose and cap[1] < limit_in_force:
        limit_in_force, reason = cap[1], f"the limit of {cap[0]} is {cap[1]:,} {what}"
    if count > limit_in_force:
        raise SizeLimitError(what, count, limit_in_force, keyword=keyword, memory=estimate.memory,
                             seconds=estimate.seconds, reason=reason)
    available = available_memory()
    if not on_purpose and available is not None and estimate.memory > available:
        raise SizeLimitError(what, count, limit_in_force, keyword=keyword, memory=estimate.memory,
                             seconds=estimate.seconds,
                             reason=f"this system has {format_bytes(available)} available")
    return estimate


#: Where :func:`available_memory` reads ``MemAvailable`` (Linux).
MEMINFO = "/proc/meminfo"


def available_memory() -> int | None:
    """``MemAvailable`` from ``/proc/meminfo`` [bytes], or None where unknown.

    One ``read`` of the file (procfs gives its 1-2 kB at once), without a text
    file object: every sweep asks, and the small ones of a design's evaluation
    felt the 0.1 ms that ``open`` and a line loop took.
    """
    try:
        fd = os.open(MEMINFO, os.O_RDONLY)
        try:
            data = os.read(fd, 1 << 16)
        finally:
            os.close(fd)
        start = data.index(b"MemAvailable:") + len(b"MemAvailable:")
        end = data.find(b"\n", start)
        return int(data[start:end if end >= 0 else len(data)].split()[0]) * 1024
    except (OSError, ValueError, IndexError):
        return None
