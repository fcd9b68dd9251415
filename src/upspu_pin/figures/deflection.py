"""Deflection against load magnitude: where the linear models stop holding."""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from typing import IO

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import LoadCapacityError, MissingDependencyError, ParameterError
from upspu_pin.io.atomic import atomic_write_with
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness
from upspu_pin.statics.equilibrium import loaded_equilibrium
from upspu_pin.stiffness.ksm import DEFAULT_PASSIVE, kinetostatic_stiffness
from upspu_pin.stiffness.models import stiffness_models


@dataclass(frozen=True)
class DeflectionCurve:
    """Deflection along the load's direction, per load magnitude, for each model.

    Attributes:
        direction: Unit wrench direction (6,), [F; M], world axes.
        magnitudes: Load magnitudes [N or N·m].
        curves: Model name to deflections along the direction (len(magnitudes),)
            [m for a force, rad for a moment]; NaN where the nonlinear statics
            found no equilibrium.
        quantity: ``"force"`` or ``"moment"``.
        capacity: The largest magnitude carried by the nonlinear statics
            (rigid passive leg), or None if all were.
    """

    direction: np.ndarray
    magnitudes: np.ndarray
    curves: dict[str, np.ndarray]
    quantity: str
    capacity: float | None


def deflection_curve(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    direction: Sequence[float] | np.ndarray,
    magnitudes: Sequence[float] | np.ndarray,
    k: float = DEFAULT_K,
    passive: PassiveLegStiffness = DEFAULT_PASSIVE,
) -> DeflectionCurve:
    """Linear (KCM = TSM, KSM) against nonlinear (rigid and compliant leg) deflections.

    Args:
        robot: The robot.
        q: Unloaded passive coordinates [m, rad].
        direction: Wrench direction (6,), [F; M] in world axes: a pure force or a pure moment.
        magnitudes: Load magnitudes [N or N·m], increasing.
        k: Actuator stiffness [N/m].
        passive: Passive leg stiffness for KSM and the compliant statics.

    Raises:
        ParameterError: ``direction`` mixes force and moment, or is zero.
    """
    d = np.asarray(direction, dtype=float)
    if d.shape != (6,) or not np.any(d) or (np.any(d[:3]) and np.any(d[3:])):
        raise ParameterError("direction", direction, "6 numbers: a pure force or a pure moment")
    d = d / np.linalg.norm(d)
    part = slice(0, 3) if np.any(d[:3]) else slice(3, 6)
    unit = d[part]
    mags = np.asarray(magnitudes, dtype=float)
    kcm = stiffness_models(robot, q, k=k, c=1.0 / k).kcm.C
    ksm = kinetostatic_stiffness(robot, q, k=k, passive=passive).C
    curves: dict[str, np.ndarray] = {
        "KCM = TSM (linear, rigid passive leg)": mags * float(unit @ (kcm @ d)[part]),
        "KSM (linear, compliant passive leg)": mags * float(unit @ (ksm @ d)[part]),
    }
    capacity = None
    for label, leg in (("nonlinear statics, rigid passive leg", None),
                       ("nonlinear statics, compliant passive leg", passive)):
        values = np.full(len(mags), np.nan)
        for j, mag in enumerate(mags):
            w = mag * d
            try:
                eq = loaded_equilibrium(robot, q, force=w[:3], moment=w[3:], k=k, passive=leg)
            except LoadCapacityError:
                if leg is None:
                    capacity = float(mags[j - 1]) if j else 0.0
                break
            values[j] = float(unit @ eq.deflection[part])
        curves[label] = values
    return DeflectionCurve(d, mags, curves, "force" if part.start == 0 else "moment", capacity)


def plot_deflection_curve(curve: DeflectionCurve, path: str | os.PathLike[str]) -> None:
    """Write the curve as a PNG (matplotlib, Agg), atomically.

    Raises:
        MissingDependencyError: matplotlib is not installed.
        OutputError: The file cannot be written.
    """
    try:
        import matplotlib
    except ImportError as exc:
        raise MissingDependencyError("matplotlib", "plots", "the deflection plot") from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 4.3), dpi=110)
    unit_load, unit_def = ("N", "m") if curve.quantity == "force" else ("N·m", "rad")
    for (label, values), style in zip(curve.curves.items(), ("-", "--", "o", "x")):
        ax.plot(curve.magnitudes, values, style, label=label, markersize=4)
    if curve.capacity is not None:
        ax.axvline(curve.capacity, color="grey", linewidth=0.8, label="capacity (rigid leg)")
    ax.set_xlabel(f"{curve.quantity} magnitude [{unit_load}]")
    ax.set_ylabel(f"deflection along the load [{unit_def}]")
    ax.set_title("Where the linear models stop holding")
    ax.legend(fontsize=7)
    fig.tight_layout()

    def write(handle: IO[bytes]) -> None:
        fig.savefig(handle, format="png")

    try:
        atomic_write_with(path, write)
    finally:
        plt.close(fig)
