r"""A table of elastostatic measurements: poses, applied wrenches, measured displacements.

One row is one measurement: the machine is commanded to an unloaded pose
(passive coordinates, then arm joints for a hybrid machine), a known wrench is
applied, and the displacement is measured.

===========================  ==========  =====================================================
columns                      units       meaning
===========================  ==========  =====================================================
pose (``z, theta2, ...``)    m, rad      the commanded, unloaded pose: the robot's passive
                                         coordinates (joint names or their aliases, see
                                         :mod:`upspu_pin.description.axes`), then the arm's
                                         joints of a hybrid machine
``fx, fy, fz``               N           the force, world axes, at the platform centre P (or
                                         at the tool tip of a hybrid machine)
``mx, my, mz``               N·m         the moment, world axes, a dead-load couple
``dx, dy, dz``               m           measured displacement of P (or of the tool tip)
``rx, ry, rz``               rad         measured rotation: log3(R R0^T), world axes
``sigma_m``, ``sigma_rad``   m, rad      optional standard deviations of that row's
                                         displacement and rotation components
===========================  ==========  =====================================================

Every displacement column is optional and a cell may be empty: a row measures
the components it has (position only, or a subset of the axes). The wrench
and the displacement are those of :func:`upspu_pin.statics.loaded_equilibrium`
(``Equilibrium.deflection``) and :func:`upspu_pin.hybrid.hybrid_equilibrium`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import MeasurementError, ParameterError
from upspu_pin.hybrid.mount import HybridRobot

#: The wrench columns, [F; M] [N, N·m], world axes.
WRENCH_COLUMNS = ("fx", "fy", "fz", "mx", "my", "mz")
#: The displacement columns, [linear; angular] [m, rad], world axes.
DISPLACEMENT_COLUMNS = ("dx", "dy", "dz", "rx", "ry", "rz")
#: The optional per-row standard deviations [m, rad].
SIGMA_COLUMNS = ("sigma_m", "sigma_rad")
#: The unit of each displacement column.
DISPLACEMENT_UNITS = ("m", "m", "m", "rad", "rad", "rad")

Machine = Robot | HybridRobot


@dataclass(frozen=True)
class Measurements:
    """Measurements of one machine: one row per measurement.

    Attributes:
        coordinates: The pose columns' coordinates (the robot's passive
            joints, then a hybrid machine's arm joints).
        pose: (N, n) unloaded poses [m, rad], ``coordinates`` order (read-only).
        wrench: (N, 6) applied wrenches [N, N·m], [F; M], world axes (read-only).
        displacement: (N, 6) measured displacements [m, rad], [linear; angular],
            world axes, ``DISPLACEMENT_COLUMNS``; 0 where not measured (read-only).
        measured: (N, 6) True where a component was measured (read-only).
        sigma: (N, 2) per-row standard deviations [m, rad] of the position and
            rotation components; NaN where the row gives none (read-only).
        source: Where the table came from, for errors.
    """

    coordinates: tuple[str, ...]
    pose: np.ndarray
    wrench: np.ndarray
    displacement: np.ndarray
    measured: np.ndarray
    sigma: np.ndarray
    source: str = "measurements"

    @property
    def size(self) -> int:
        """The number of rows."""
        return int(self.pose.shape[0])

    def rows(self, index: Sequence[int] | np.ndarray) -> Measurements:
        """The table of the rows ``index`` (in that order)."""
        i = np.asarray(index, dtype=int)
        return Measurements(
            self.coordinates,
            _frozen(self.pose[i]),
            _frozen(self.wrench[i]),
            _frozen(self.displacement[i]),
            _frozen(self.measured[i]),
            _frozen(self.sigma[i]),
            self.source,
        )

    def with_displacement(self, displacement: np.ndarray) -> Measurements:
        """The same rows and weights with other displacements (N, 6) [m, rad]; measured components only."""
        raw = np.asarray(displacement, dtype=float)
        if raw.shape != self.displacement.shape:
            raise ParameterError("displacement", f"shape {raw.shape}", f"{self.displacement.shape} numbers")
        d = np.where(self.measured, raw, 0.0)
        if not np.isfinite(d).all():
            raise ParameterError("displacement", displacement, "finite numbers where measured")
        return Measurements(
            self.coordinates, self.pose, self.wrench, _frozen(d), self.measured, self.sigma, self.source
        )


def machine_coordinates(machine: Machine) -> tuple[str, ...]:
    """The pose columns of ``machine``: passive joints, then a hybrid machine's arm joints."""
    return machine.coordinates if isinstance(machine, HybridRobot) else machine.passive_joints


def measurement_table(
    machine: Machine,
    *,
    pose: Sequence[Sequence[float]] | np.ndarray,
    wrench: Sequence[Sequence[float]] | np.ndarray,
    displacement: Sequence[Sequence[float]] | np.ndarray | None = None,
    sigma: Sequence[Sequence[float]] | np.ndarray | None = None,
    source: str = "measurements",
) -> Measurements:
    """A table of measurements from arrays.

    Args:
        machine: The robot (or hybrid machine) measured.
        pose: (N, n) unloaded poses [m, rad], :func:`machine_coordinates` order.
        wrench: (N, 6) applied wrenches [F; M] [N, N·m], world axes.
        displacement: (N, 6) measured displacements [m, rad]; NaN where a
            component was not measured. None: nothing measured yet (a
            candidate set for :func:`upspu_pin.accuracy.plan_measurements`,
            which measures every component).
        sigma: (N, 2) per-row standard deviations [m, rad]; NaN where not given.
        source: A name for errors.

    Raises:
        MeasurementError: A value is missing, not finite or of the wrong shape;
            a row measures nothing; a standard deviation is not > 0.
    """
    names = machine_coordinates(machine)
    q = _array(pose, (len(names),), "pose", source)
    n_rows = q.shape[0]
    w = _array(wrench, (6,), "wrench", source, rows=n_rows)
    if displacement is None:
        d = np.zeros((n_rows, 6))
        measured = np.ones((n_rows, 6), dtype=bool)
    else:
        raw = _array(displacement, (6,), "displacement", source, rows=n_rows, allow_nan=True)
        measured = ~np.isnan(raw)
        d = np.where(measured, raw, 0.0)
    s = (
        np.full((n_rows, 2), np.nan)
        if sigma is None
        else _array(sigma, (2,), "sigma", source, rows=n_rows, allow_nan=True)
    )
    for i in range(n_rows):
        if not measured[i].any():
            raise MeasurementError(source, i + 1, "dx..rz", "nothing", "at least one measured component")
        for j, column in enumerate(SIGMA_COLUMNS):
            if not (np.isnan(s[i, j]) or s[i, j] > 0):
                raise MeasurementError(source, i + 1, column, s[i, j], "a standard deviation > 0")
    return Measurements(names, _frozen(q), _frozen(w), _frozen(d), _frozen(measured), _frozen(s), source)


def _array(
    value: object,
    shape: tuple[int],
    what: str,
    source: str,
    *,
    rows: int | None = None,
    allow_nan: bool = False,
) -> np.ndarray:
    expected = f"{'N' if rows is None else rows} rows of {shape[0]} numbers"
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise MeasurementError(source, 0, what, value, expected) from None
    if arr.ndim != 2 or arr.shape[1:] != shape or (rows is not None and arr.shape[0] != rows) or not arr.size:
        raise MeasurementError(source, 0, what, f"shape {arr.shape}", expected)
    bad = ~np.isfinite(arr)
    if allow_nan:
        bad &= ~np.isnan(arr)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        raise MeasurementError(source, i + 1, f"{what}[{j}]", float(arr[i, j]), "a finite number")
    return arr


def _frozen(arr: np.ndarray) -> np.ndarray:
    out = np.array(arr)
    out.flags.writeable = False
    return out
