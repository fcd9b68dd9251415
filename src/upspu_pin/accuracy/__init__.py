"""From prediction to accuracy: calibrate the stiffness from measurements, plan them, compensate.

* :func:`calibrate` identifies stiffness parameters from a :class:`Measurements`
  table (:func:`measurement_table`, :func:`read_measurements`) by weighted
  nonlinear least squares on the statics, with standard errors, intervals, a
  chi-square test and an identifiability report (:class:`Calibration`);
* :func:`plan_measurements` chooses where to measure (:class:`MeasurementPlan`)
  from a :func:`candidate_table`;
* :func:`simulate_measurements`: what a machine of known stiffness would show (synthetic data).
"""

from upspu_pin.accuracy.calibration import Calibration, Identifiability, calibrate
from upspu_pin.accuracy.csv_table import read_measurements, write_measurements, write_plan
from upspu_pin.accuracy.measurements import Measurements, measurement_table
from upspu_pin.accuracy.plan import MeasurementPlan, candidate_table, plan_measurements
from upspu_pin.accuracy.synthetic import simulate_measurements

__all__ = [
    "Calibration",
    "Identifiability",
    "MeasurementPlan",
    "Measurements",
    "calibrate",
    "candidate_table",
    "measurement_table",
    "plan_measurements",
    "read_measurements",
    "simulate_measurements",
    "write_measurements",
    "write_plan",
]
