"""Paths in the viewer: the target path, the deflected path (scaled up) and the commanded one.

Plain numpy: :func:`compensation_lines` reads a compensation result by its
attributes (duck-typed, :class:`CompensationLike`; the viewer does not import
:mod:`upspu_pin.accuracy`, which sits above it) and gives the three
polylines drawn by :meth:`upspu_pin.viewer.Viewer.show_paths`, in the world
frame [m]:

* ``target`` (blue): the targets' points (P, or the tool tip T), which is
  also where the compensated machine lands under its load (to 1e-10 m);
* ``deflected`` (red): where the uncompensated machine lands,
  ``target + scale * deflection``;
* ``commanded`` (green): the unloaded machine at the compensated commands,
  ``target + scale * (command - target)``: the path pre-deflected against the load.

Deflections are millimetres to centimetres against a robot of a metre, so
both are drawn ``scale`` times larger (one scale for both; the legend gives it).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from upspu_pin.errors import ParameterError

#: The colour of each line (0xRRGGBB).
PATH_COLORS: dict[str, int] = {"target": 0x1F5FBF, "deflected": 0xD62728, "commanded": 0x2CA02C}
#: With ``scale=None``, the largest scaled deflection is drawn this long [m].
AUTO_DEFLECTION = 0.15


class CompensationLike(Protocol):
    """What :func:`compensation_lines` reads (an ``upspu_pin.accuracy.Compensation``)."""

    @property
    def targets(self) -> np.ndarray:
        """(N, n) the targets' coordinates [m, rad]."""

    @property
    def target_points(self) -> np.ndarray:
        """(N, 3) the point at each target [m], world frame."""

    @property
    def command_points(self) -> np.ndarray:
        """(N, 3) the point of the unloaded machine at the commands [m]."""

    @property
    def uncompensated(self) -> np.ndarray | None:
        """(N, 6) the uncompensated pose error [m, rad], or None."""

    @property
    def point(self) -> str:
        """Which point the path is of."""


@dataclass(frozen=True)
class PathLines:
    """The polylines of a compensated path.

    Attributes:
        lines: Name (``target``, ``deflected``, ``commanded``) to (N, 3) points [m], world frame.
        scale: How many times the deflections are enlarged [1].
        point: Which point the path is of (``"platform centre P"``, ``"tool tip T"``).
        largest: The largest deflection drawn, unscaled [m].
    """

    lines: dict[str, np.ndarray]
    scale: float
    point: str
    largest: float

    def legend_lines(self) -> list[str]:
        """The legend's lines for the paths."""
        return [f"paths of the {self.point}: blue = target (where the compensated machine lands), "
                f"red = uncompensated under the load, green = commanded (unloaded), "
                f"deflections drawn {self.scale:.3g} x (largest {1000 * self.largest:.3g} mm)"]


def compensation_lines(result: CompensationLike, *, scale: float | None = None) -> PathLines:
    """The target, deflected and commanded paths of ``result``.

    Args:
        result: A compensation result (see :class:`CompensationLike`).
        scale: How many times to enlarge the deflections [1], > 0; None: the
            largest one drawn :data:`AUTO_DEFLECTION` long (never less than 1 x).

    Raises:
        ParameterError: A bad scale, or points that are not finite (N, 3).
    """
    target = np.asarray(result.target_points, dtype=float)
    command = np.asarray(result.command_points, dtype=float)
    if target.ndim != 2 or target.shape[1] != 3 or command.shape != target.shape or len(target) < 1:
        raise ParameterError("result", f"points of shape {target.shape}", "(N, 3) target and command points")
    offsets = {"commanded": command - target}
    if result.uncompensated is not None:
        offsets["deflected"] = np.asarray(result.uncompensated, dtype=float)[:, :3]
    if not all(np.isfinite(v).all() for v in (target, *offsets.values())):
        raise ParameterError("result", "points that are not finite", "finite points [m]")
    largest = max(float(np.linalg.norm(v, axis=1).max()) for v in offsets.values())
    if scale is None:
        scale = max(1.0, AUTO_DEFLECTION / largest) if largest > 0 else 1.0
    elif isinstance(scale, bool) or not isinstance(scale, (int, float)) or not 0 < scale < 1e9:
        raise ParameterError("scale", scale, "a factor in (0, 1e9) by which deflections are enlarged")
    lines = {"target": target} | {name: target + scale * v for name, v in offsets.items()}
    return PathLines(lines, float(scale), result.point, largest)
