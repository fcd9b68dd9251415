"""Dynamics of the closed chain: mass matrix, natural frequencies, self-weight.

* :mod:`~upspu_pin.dynamics.mass`: the reduced mass matrix
  :math:`M_{red} = G^T M G` in passive coordinates (:func:`reduced_mass_matrix`);
* :mod:`~upspu_pin.dynamics.frequencies`: natural frequencies and mode
  shapes with the TSM or VJM stiffness (:func:`natural_frequencies`);
* :mod:`~upspu_pin.dynamics.gravity`: gravity from the URDF's inertias on the
  passive coordinates (:func:`gravity_load`);
* :mod:`~upspu_pin.dynamics.self_weight`: the deflection under self-weight and
  payload, linear (CCT) and exact (:func:`self_weight_deflection`);
* :mod:`~upspu_pin.dynamics.maps`: both over a workspace, pose by pose
  (:func:`frequency_map`, :func:`self_weight_map`).

Ranked with the batch sweeps (above the stiffness models and the statics).
"""

from upspu_pin.dynamics.frequencies import FREQUENCY_STIFFNESS, NaturalFrequencies, natural_frequencies
from upspu_pin.dynamics.gravity import GravityLoad, gravity_load
from upspu_pin.dynamics.maps import FrequencyMap, SelfWeightMap, frequency_map, self_weight_map
from upspu_pin.dynamics.mass import ReducedMass, reduced_mass_matrix
from upspu_pin.dynamics.self_weight import SelfWeightDeflection, self_weight_deflection

__all__ = [
    "FREQUENCY_STIFFNESS",
    "FrequencyMap",
    "GravityLoad",
    "NaturalFrequencies",
    "ReducedMass",
    "SelfWeightDeflection",
    "SelfWeightMap",
    "frequency_map",
    "gravity_load",
    "natural_frequencies",
    "reduced_mass_matrix",
    "self_weight_deflection",
    "self_weight_map",
]
