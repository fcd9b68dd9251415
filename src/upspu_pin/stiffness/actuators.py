"""Actuator stiffness and compliance: checked scalars or one value per leg."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence

import numpy as np

from upspu_pin.errors import ParameterError

#: Default actuator stiffness of the paper [N/m].
DEFAULT_K = 1000.0
#: Default actuator compliance of the paper [m/N].
DEFAULT_C = 1e-3


@functools.lru_cache(maxsize=64)
def _uniform(value: float, m: int) -> np.ndarray:
    arr = np.full(m, value)
    arr.flags.writeable = False  # shared between calls
    return arr


def per_leg(name: str, value: float | Sequence[float] | np.ndarray, m: int) -> np.ndarray:
    """Return ``value`` as one positive finite number per leg.

    Args:
        name: The option's name, for the error (``"k"`` or ``"c"``).
        value: A scalar, or m values.
        m: The number of legs.

    Raises:
        ParameterError: Not a positive finite scalar or m such values.
    """
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if math.isfinite(value) and value > 0:
            return _uniform(float(value), m)
        raise ParameterError(name, value, f"a positive finite number or {m} of them (one per leg)")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, f"a positive number or {m} positive numbers") from None
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,) or not np.isfinite(arr).all() or (arr <= 0).any():
        raise ParameterError(name, value, f"a positive finite number or {m} of them (one per leg)")
    return arr
