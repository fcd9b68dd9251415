"""Sweeps of many designs that differ only in where their legs attach, in few kernel calls.

A design of the fast route (:mod:`upspu_pin.design.builder`) is its template
robot with each leg's U centre, S centre and U frame moved. Its sweep reads
nothing else of the design: the passive chain, the limits, the strokes and the
U axes, limits and safe cones are the template's. So the poses of many designs
are tiled into one chunk, the numpy kernel takes each pose's attachment points
(:class:`~upspu_pin.batch.geometry.Attachments`, in step 3 of
:mod:`upspu_pin.batch.kernel_numpy`), part 3 of the validity rule each pose's
U frames, and each design's result is the view of its rows.

Each design's numbers are those of :func:`upspu_pin.sweep` of its own robot,
bit for bit: the numpy kernel computes every pose by the same operations in the
same order whatever else its chunk holds (from two poses on, and a lone pose
is computed as two), and ``tests/test_design_batch.py`` compares every key of
every design. Where that would not hold, the design's result is None and the
caller sweeps the design's robot (:func:`sweep_attached`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from upspu_pin.batch import budget
from upspu_pin.batch.geometry import Attachments
from upspu_pin.batch.poses import NUMPY_CHUNK, assemble, check_finite, pose_array, prepare
from upspu_pin.batch.request import SweepRequest
from upspu_pin.batch.result import SweepResult
from upspu_pin.description.robot import Robot, u_zero_directions


def sweep_attached(robot: Robot, q: np.ndarray, attachments: Sequence[Attachments],
                   request: SweepRequest) -> list[SweepResult | None]:
    """For each of ``attachments``, ``sweep`` of ``robot`` with its legs attached there, over the poses ``q``.

    Args:
        robot: The template robot.
        q: (N, n) passive coordinates [m, rad], the same for every design.
        attachments: Per design, its legs' (m, 3) base points, (m, 3) socket
            points and (m, 3, 3) U frames (as
            :func:`~upspu_pin.description.robot.with_moved_attachments` reads them).
        request: The sweep's options.

    Returns:
        Per design, its :class:`SweepResult` (views of arrays the designs share), or None
        where this route could differ from the design's own sweep: when that
        sweep would not run the numpy kernel (numba from a million poses), when
        a model is computed per pose, when the template's U zero directions are
        not all one coordinate axis (the screen's dot products could then be
        computed differently at different chunk sizes), or for a design whose
        U zero directions differ from the template's (the screen reads the template's).

    Raises:
        The errors of :func:`upspu_pin.sweep` of these poses, which it would raise for every design alike.
    """
    given = pose_array(robot, q)
    count = given.shape[0]
    budget.check_poses(count, n=robot.n, m=robot.m, full=request.full, max_poses=request.max_poses)
    pipe, _ = prepare(robot, count, request)
    results: list[SweepResult | None] = [None] * len(attachments)
    geometry = robot.geometry
    if count == 0 or pipe.kernel != "numpy" or pipe.per_pose is not None or int(geometry.u_common_axis) < 0:
        return results
    qa = np.array(given, dtype=float, order="C")
    check_finite(robot, qa)
    zero_axes = geometry.u_axes[:, 2]
    same = [i for i, at in enumerate(attachments)
            if np.array_equal(u_zero_directions(at.u_frames, zero_axes), geometry.u_zero_directions)]
    per_chunk = max(1, NUMPY_CHUNK // count)
    for start in range(0, len(same), per_chunk):
        rows = same[start:start + per_chunk]
        tiled = np.tile(qa, (len(rows), 1))
        per_pose = Attachments(*(np.repeat(np.stack([attachments[i][f] for i in rows]), count, axis=0)
                                 for f in range(len(Attachments._fields))))
        buffers = pipe.allocate(len(tiled))
        pipe.fill(tiled, buffers, attachments=per_pose)
        for j, i in enumerate(rows):
            span = slice(j * count, (j + 1) * count)
            results[i] = assemble(robot, pipe, tiled[span], buffers.rows(span.start, span.stop))
    return results
