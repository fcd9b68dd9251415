r"""Pose grids over named passive axes: ``z=0.2:1.2:101 theta2=10deg theta3=0``.

Names, values, ranges and the rule for axes left unset (they stay at the
home pose) are those of :mod:`upspu_pin.description.axes`, the one grammar of
poses and axes. The grid is the Cartesian product of the axes, the last
passive joint varying fastest (``numpy.meshgrid(..., indexing="ij")`` in
joint order).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.batch.budget import check_poses
from upspu_pin.description.axes import (
    AxisValues,
    axis_names,
    axis_unit,
    fill_unset,
    parse_assignments,
    parse_values,
    resolve_axis,
)
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, ParameterError


@dataclass(frozen=True)
class PoseGrid:
    """A Cartesian grid of passive coordinates.

    Attributes:
        axes: The passive joint names, in joint order.
        values: The values along each axis [m or rad].
        units: ``"m"`` or ``"rad"`` for each axis.
    """

    axes: tuple[str, ...]
    values: tuple[np.ndarray, ...]
    units: tuple[str, ...]

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values along each axis."""
        return tuple(len(v) for v in self.values)

    @property
    def size(self) -> int:
        """Number of poses."""
        return math.prod(self.shape)

    @property
    def q(self) -> np.ndarray:
        """(size, n) poses, the last axis varying fastest."""
        mesh = np.meshgrid(*self.values, indexing="ij")
        return np.stack([m.reshape(-1) for m in mesh], axis=1)

    def row_buffer(self, start: int, stop: int, out: np.ndarray | None = None) -> np.ndarray:
        """The (count, n) array that the poses ``start:stop`` (within the grid) are written into.

        Args:
            start: The first pose.
            stop: One past the last (the grid's size at most).
            out: An array to take the first rows of, or None for a new one.

        Raises:
            ParameterError: ``out`` has too few rows, or not n columns of floats.
        """
        count = min(max(stop, start), self.size) - start
        if out is None:
            return np.empty((count, len(self.values)))
        if out.ndim != 2 or out.shape[0] < count or out.shape[1] != len(self.values) or out.dtype != float:
            raise ParameterError("out", f"a {out.dtype} array of shape {out.shape}",
                                 f"a float array of at least {count} rows and {len(self.values)} columns")
        return out[:count]

    def rows(self, start: int, stop: int, *, out: np.ndarray | None = None) -> np.ndarray:
        """``q[start:stop]`` without materialising the grid: (stop - start, n) poses.

        Args:
            start: The first pose.
            stop: One past the last.
            out: An (at least stop - start, n) float array to write them into (its first
                rows are returned), or None for a new one.

        Raises:
            ParameterError: ``out`` has too few rows, or not n columns of floats.
        """
        out = self.row_buffer(start, stop, out)
        stop = min(max(stop, start), self.size)
        count = stop - start
        if count == 0:
            return out
        stride = 1  # poses per step of axis j: the product of the later axes' lengths
        for j in range(len(self.values) - 1, -1, -1):
            values = self.values[j]
            # The steps of axis j that the rows span, and how many of the rows each covers
            # (O(count) memory: a step of an early axis covers up to a whole chunk, not its stride).
            index = np.arange(start // stride, (stop - 1) // stride + 1)
            steps = values[index % len(values)]
            if stride == 1:
                out[:, j] = steps
            else:
                covered = np.minimum(stop, (index + 1) * stride) - np.maximum(start, index * stride)
                out[:, j] = np.repeat(steps, covered)
            stride *= len(values)
        return out


@dataclass(frozen=True)
class GridBlocks:
    """A grid cut into blocks of whole rows: runs of consecutive poses that are boxes of the grid.

    Each block holds one value of each axis before ``axis``, ``length`` values
    (fewer in the last block of a row) of ``axis``, and every value of the
    axes after it. In pose order (the last axis fastest) a block is a run of
    consecutive poses, so a stream can compute it as one chunk, and a
    labelled store (one dimension per axis) can take it as one chunk of
    shape :attr:`chunks`: no two blocks share a chunk.

    Attributes:
        shape: The grid's shape.
        axis: The axis that blocks cut (those before it take one value a block).
        length: Values of ``axis`` a block holds.
    """

    shape: tuple[int, ...]
    axis: int
    length: int

    @classmethod
    def of(cls, shape: tuple[int, ...], target: int) -> GridBlocks:
        """Blocks of at most ``target`` poses (at least one), as large as whole rows allow."""
        strides = [math.prod(shape[j + 1:]) for j in range(len(shape))]
        axis = next(j for j, stride in enumerate(strides) if stride <= max(1, target))
        most = min(shape[axis], max(1, target // strides[axis]))
        parts = -(-shape[axis] // most)  # as many blocks a row as needed, of even lengths
        return cls(shape, axis, -(-shape[axis] // parts))

    @property
    def stride(self) -> int:
        """Poses per value of :attr:`axis` in a block."""
        return math.prod(self.shape[self.axis + 1:])

    @property
    def chunks(self) -> tuple[int, ...]:
        """The shape of a (whole) block."""
        return (1,) * self.axis + (self.length, *self.shape[self.axis + 1:])

    def bounds(self) -> list[tuple[int, int]]:
        """``(start, stop)`` of every block, in pose order; together they cover the grid."""
        rows, size, stride = math.prod(self.shape[:self.axis]), self.shape[self.axis], self.stride
        return [((row * size + first) * stride, (row * size + min(size, first + self.length)) * stride)
                for row in range(rows) for first in range(0, size, self.length)]

    def region(self, start: int, stop: int) -> tuple[slice, ...]:
        """The box of the grid that the poses ``start:stop`` (a block of :meth:`bounds`) fill.

        Raises:
            ValueError: ``start:stop`` is not one block (a bug of the caller).
        """
        stride, size = self.stride, self.shape[self.axis]
        row, first = divmod(start // stride, size)
        count = (stop - start) // stride
        if start % stride or (stop - start) % stride or first % self.length or not (
                0 < count <= min(self.length, size - first)):
            raise ValueError(f"poses {start}:{stop} are not a block of the grid {self.shape}")
        lead = np.unravel_index(row, self.shape[:self.axis]) if self.axis else ()
        return (*(slice(int(i), int(i) + 1) for i in lead), slice(first, first + count),
                *(slice(0, n) for n in self.shape[self.axis + 1:]))


def check_grid(robot: Robot, grid: PoseGrid) -> None:
    """Refuse a grid over other axes than ``robot``'s passive joints (in joint order).

    Raises:
        ConfigurationError: The grid's axes are not the robot's.
    """
    if tuple(grid.axes) != robot.passive_joints or len(grid.values) != robot.n:
        raise ConfigurationError(f"a grid over {', '.join(grid.axes)}",
                                 f"a grid over {', '.join(robot.passive_joints)}")


def axis_aliases(robot: Robot) -> dict[str, str]:
    """Every accepted axis name (lower case: joint names and aliases) to its joint name.

    The names are those of :mod:`upspu_pin.description.axes`, the one grammar of axes.
    """
    return axis_names(robot)


def parse_grid(robot: Robot, specs: Iterable[str], *, max_poses: int | None = None) -> PoseGrid:
    """A grid from ``AXIS=VALUES`` strings; axes not given stay at the home pose.

    Args:
        robot: The robot.
        specs: For example ``["z=0.2:1.2:101", "theta2=10deg", "theta3=0"]``
            (the grammar of :mod:`upspu_pin.description.axes`).
        max_poses: The pose limit; None takes ``UPSPU_MAX_POSES`` or the
            default (:mod:`upspu_pin.batch.budget`).

    Raises:
        UnknownNameError: An unknown axis; lists the valid names.
        ParameterError: A malformed item, an axis given twice, or an axis
            missing on a robot without a home pose.
        SizeLimitError: The grid has more poses than the limit.
    """
    return pose_grid(robot, parse_assignments(robot, specs, option="grid"), max_poses=max_poses)


def pose_grid(
    robot: Robot,
    axes: Mapping[str, AxisValues | str | float | Sequence[float] | np.ndarray],
    *,
    defaults: Mapping[str, float] | None = None,
    max_poses: int | None = None,
    stored: bool = True,
) -> PoseGrid:
    """A grid from axis names (or aliases) to values.

    Args:
        robot: The robot.
        axes: Axis name to a string (as in :func:`parse_grid`), a number,
            a sequence of numbers [m, rad] or parsed :class:`AxisValues`.
        defaults: Values for the axes not in ``axes``, by joint name; None
            (the default) takes them from the home pose
            (:func:`upspu_pin.description.axes.home_pose`), ``{}`` requires
            every axis.
        max_poses: The pose limit; None takes ``UPSPU_MAX_POSES`` or the
            default (:mod:`upspu_pin.batch.budget`).
        stored: Whether the sweep will hold all its results (False: streamed
            to disk or reduced chunk by chunk; the memory estimate is then bounded).

    Raises:
        UnknownNameError: An unknown axis; lists the valid names.
        ParameterError: An axis given twice (under two names), an empty or
            non-finite value, or an axis missing.
        SizeLimitError: The grid has more poses than the limit (checked
            before any axis is materialised).
    """
    chosen: dict[str, AxisValues | np.ndarray] = {}
    for name, raw in axes.items():
        joint = resolve_axis(robot, name)
        if joint in chosen:
            raise ParameterError(name, raw, f"each axis once ({joint} is given twice)")
        if isinstance(raw, AxisValues):
            chosen[joint] = raw
        elif isinstance(raw, str):
            chosen[joint] = parse_values(raw, axis=name, unit=axis_unit(robot, joint))
        else:
            values = np.atleast_1d(np.asarray(raw, dtype=float)).reshape(-1)
            if values.size == 0 or not np.isfinite(values).all():
                raise ParameterError(name, raw, "one or more finite values")
            chosen[joint] = values
    if defaults is None:
        chosen |= {j: np.array([v]) for j, v in fill_unset(robot, chosen, option="grid").items()}
    missing = [j for j in robot.passive.joints if j not in chosen]
    for joint in list(missing):
        if defaults is not None and joint in defaults:
            chosen[joint] = np.array([float(defaults[joint])])
            missing.remove(joint)
    if missing:
        raise ParameterError(
            "grid", ", ".join(missing),
            "a value for every passive axis; missing: " + ", ".join(missing)
            + "; valid names: " + ", ".join(axis_names(robot)),
        )
    # Every count is known here, before any axis is materialised.
    ordered = [chosen[j] for j in robot.passive.joints]
    check_poses(math.prod(v.count if isinstance(v, AxisValues) else len(v) for v in ordered),
                n=robot.n, m=robot.m, max_poses=max_poses, stored=stored)
    return PoseGrid(
        axes=robot.passive.joints,
        values=tuple(v.values if isinstance(v, AxisValues) else v for v in ordered),
        units=robot.passive.units,
    )
