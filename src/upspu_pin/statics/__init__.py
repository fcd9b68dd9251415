"""Nonlinear statics of the elastic closed chain: the ground truth for the linear models.

* :mod:`~upspu_pin.statics.chain`: the passive leg as a small Pinocchio chain,
  rigid or with virtual compliant joints (:class:`PassiveLegStiffness`);
* :mod:`~upspu_pin.statics.hessians`: leg lengths with Pinocchio Jacobians and
  kinematic Hessians;
* :mod:`~upspu_pin.statics.energy`: potential energy, residual, tangent
  stiffness, and the definition of the (dead) load;
* :mod:`~upspu_pin.statics.equilibrium`: :func:`loaded_equilibrium`, Newton's
  method with load continuation;
* :mod:`~upspu_pin.statics.curve`: deflection against load magnitude, and its plot.
"""

from upspu_pin.statics.chain import PassiveLegStiffness, passive_chain
from upspu_pin.statics.equilibrium import LOAD_DEFINITION, Equilibrium, loaded_equilibrium

__all__ = ["LOAD_DEFINITION", "Equilibrium", "PassiveLegStiffness", "loaded_equilibrium", "passive_chain"]
