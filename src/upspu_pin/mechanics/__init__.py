"""What the stiffness models and the statics both need: actuators, springs, loads, small linear algebra.

This layer sits below :mod:`upspu_pin.stiffness` and :mod:`upspu_pin.statics`
and above :mod:`upspu_pin.description` and :mod:`upspu_pin.kinematics`; it
imports neither of the two layers above it.
"""
