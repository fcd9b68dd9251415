"""Nonlinear statics of the elastic closed chain: the ground truth for the linear models.

* :mod:`~upspu_pin.statics.energy`: potential energy, residual, tangent
  stiffness, and the definition of the (dead) load;
* :mod:`~upspu_pin.statics.equilibrium`: :func:`loaded_equilibrium`, Newton's
  method with load continuation.

What the statics shares with the stiffness models lives below both: the
passive leg as a small Pinocchio chain in :mod:`upspu_pin.description.chains`,
its springs (:class:`PassiveLegStiffness`), the chain kinematics and the loads
in :mod:`upspu_pin.mechanics`. The deflection curve, which compares the
statics with the linear models, is in :mod:`upspu_pin.figures.deflection`.
"""

from upspu_pin.mechanics.passive_leg import PassiveLegStiffness
from upspu_pin.statics.equilibrium import LOAD_DEFINITION, Equilibrium, loaded_equilibrium

__all__ = ["LOAD_DEFINITION", "Equilibrium", "PassiveLegStiffness", "loaded_equilibrium"]
