"""The optimiser's bound-aware repair (imported only by the optimiser, pymoo needed).

A module-level class, so that a checkpoint (a pickled pymoo algorithm holding
it) can be read back. See :mod:`upspu_pin.design.polish` for why.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from pymoo.core.repair import Repair  # type: ignore[import-untyped]

from upspu_pin.design.polish import SNAP


class BoundRepair(Repair):  # type: ignore[misc]
    """Puts each continuous parameter within :data:`~upspu_pin.design.polish.SNAP` of its range on the bound.

    Applied by pymoo to every design it creates (the first population and each
    generation's offspring) before it is evaluated; categorical parameters
    are left alone. A design within the snap distance of both bounds (a range
    narrower than twice it) goes to the nearer one.
    """

    def _do(self, problem: Any, X: np.ndarray, **kwargs: Any) -> np.ndarray:
        X = np.array(X, dtype=float)
        lower, upper = np.asarray(problem.xl, dtype=float), np.asarray(problem.xu, dtype=float)
        continuous = np.array([not p.categorical for p in problem.design_problem.parameters])
        reach = SNAP * (upper - lower)
        to_lower = (X - lower <= reach) & (X - lower <= upper - X) & continuous
        to_upper = (upper - X <= reach) & ~to_lower & continuous
        out: np.ndarray = np.where(to_lower, lower, np.where(to_upper, upper, X))
        return out
