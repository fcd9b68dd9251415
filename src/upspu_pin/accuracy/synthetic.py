"""Synthetic measurements: what a machine with known stiffness would show, with seeded noise.

For tests, benchmarks and notebooks: the displacements come from the same
nonlinear statics as the calibration's forward model
(:func:`~upspu_pin.statics.loaded_equilibrium`, or
:func:`~upspu_pin.hybrid.hybrid_equilibrium` at the tool tip; a hybrid
machine's arm joint stiffness is its own ``joint_stiffness``).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from upspu_pin.accuracy.calibration import component_sigma
from upspu_pin.accuracy.identification import identification_model, predict
from upspu_pin.accuracy.measurements import Machine, Measurements
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness


def simulate_measurements(
    machine: Machine,
    table: Measurements,
    *,
    k: float | Sequence[float] = DEFAULT_K,
    passive: PassiveLegStiffness | None = None,
    sigma: tuple[float | None, float | None] | None = None,
    seed: int | None = None,
) -> Measurements:
    """The rows of ``table`` (poses, loads, measured components) with the displacements of a 'true' machine.

    Args:
        machine: The true machine (a hybrid machine carries its true arm joint stiffness).
        table: The rows to simulate (:func:`~upspu_pin.accuracy.plan.candidate_table`, a plan's table).
        k: The true actuator stiffness [N/m], one value or one per leg.
        passive: The true passive leg's springs; None: rigid.
        sigma: (sigma_m, sigma_rad) [m, rad] of the added Gaussian noise, for rows without their
            own; None with no per-row sigma: no noise.
        seed: Seed of the noise (``numpy.random.default_rng``).

    Raises:
        MeasurementError: A row whose pose or load the statics cannot hold.
        MissingOptionError: ``sigma`` covers some measured components and not others.
    """
    model = identification_model(machine, fit=("k",), k=k, passive=passive)
    pred = predict(model, table, model.parameters.start)
    assert pred is not None
    d = pred.displacement
    if sigma is not None or not np.isnan(table.sigma).all():
        sd = component_sigma(table, sigma)
        noise = np.random.default_rng(seed).normal(size=d.shape)
        d = d + np.where(table.measured, np.nan_to_num(sd) * noise, 0.0)
    return table.with_displacement(d)
