"""From prediction to accuracy: calibration, measurement plans, compensation and path placement.

Compensation (:mod:`~upspu_pin.accuracy.compensation`): the commands that make
the loaded machine land on a path's targets; placement
(:mod:`~upspu_pin.accuracy.placement`): where to put the path so that it
deflects least; path tables (:mod:`~upspu_pin.accuracy.paths`).
"""

from upspu_pin.accuracy.compensation import Compensation as Compensation
from upspu_pin.accuracy.compensation import compensate as compensate
from upspu_pin.accuracy.placement import Placement as Placement
from upspu_pin.accuracy.placement import PlacementSearch as PlacementSearch
from upspu_pin.accuracy.placement import place_path as place_path
