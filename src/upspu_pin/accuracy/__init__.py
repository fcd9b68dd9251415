"""From prediction to accuracy: calibrate the stiffness from measurements, plan them, compensate.

* :func:`calibrate` identifies stiffness parameters from a :class:`Measurements`
  table (:func:`measurement_table`, :func:`read_measurements`) by weighted
  nonlinear least squares on the statics, with standard errors, intervals, a
  chi-square test and an identifiability report (:class:`Calibration`);
* :func:`plan_measurements` chooses where to measure (:class:`MeasurementPlan`)
  from a :func:`candidate_table`;
* :func:`simulate_measurements`: what a machine of known stiffness would show (synthetic data);
* compensation (:mod:`~upspu_pin.accuracy.compensation`): the commands that make
  the loaded machine land on a path's targets; placement
  (:mod:`~upspu_pin.accuracy.placement`): where to put the path so that it
  deflects least; path tables (:mod:`~upspu_pin.accuracy.paths`).
"""

from upspu_pin.accuracy.calibration import Calibration, Identifiability, calibrate
from upspu_pin.accuracy.compensation import Compensation, compensate
from upspu_pin.accuracy.csv_table import read_measurements, write_measurements, write_plan
from upspu_pin.accuracy.measurements import Measurements, measurement_table
from upspu_pin.accuracy.placement import Placement, PlacementSearch, place_path
from upspu_pin.accuracy.plan import MeasurementPlan, candidate_table, plan_measurements
from upspu_pin.accuracy.synthetic import simulate_measurements

__all__ = [
    "Calibration",
    "Compensation",
    "Identifiability",
    "MeasurementPlan",
    "Measurements",
    "Placement",
    "PlacementSearch",
    "calibrate",
    "candidate_table",
    "compensate",
    "measurement_table",
    "place_path",
    "plan_measurements",
    "read_measurements",
    "simulate_measurements",
    "write_measurements",
    "write_plan",
]
