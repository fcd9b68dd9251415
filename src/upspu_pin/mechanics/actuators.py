"""Actuator stiffness and compliance: checked scalars or one value per leg."""

from __future__ import annotations

import functools
import numbers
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


#: Actuator stiffness [N/m] and compliance [m/N] must lie in this range. Far
#: wider than any machine, it keeps every product of the models (k sigma^2,
#: 1/(k sigma^2) with sigma_min > 1e-6 sigma_max) far from floating-point
#: overflow, so that no model returns inf.
ACTUATOR_RANGE = (1e-100, 1e100)

#: One value per leg may differ from the others by at most this factor. The
#: models invert J^T Kq J; a wider spread would make its condition number, not
#: the geometry's, decide the accuracy (and could overflow), while the
#: singularity test looks at J alone.
MAX_SPREAD = 1e3


def per_leg(name: str, value: float | Sequence[float] | np.ndarray, m: int) -> np.ndarray:
    """Return ``value`` as one number per leg, each in :data:`ACTUATOR_RANGE`.

    Args:
        name: The option's name, for the error (``"k"`` or ``"c"``).
        value: A scalar, or m values.
        m: The number of legs.

    Raises:
        ParameterError: Not a number in the range, or not m of them.
    """
    lo, hi = ACTUATOR_RANGE
    expected = f"a number in [{lo:g}, {hi:g}], or {m} of them (one per leg)"
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if lo <= value <= hi:  # False for NaN
            return _uniform(float(value), m)
        raise ParameterError(name, value, expected)
    if isinstance(value, np.ndarray):
        if isinstance(value, np.ma.MaskedArray) or value.dtype.kind not in "iuf":
            raise ParameterError(name, value, expected)
    elif isinstance(value, (str, bytes, bool, np.bool_)) or not (
        isinstance(value, (Sequence, numbers.Real))
        and all(isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))
                for v in (value if isinstance(value, Sequence) else [value]))
    ):
        raise ParameterError(name, value, expected)  # no booleans, strings or complex numbers
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, expected) from None
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    if arr.shape != (m,) or not ((arr >= lo) & (arr <= hi)).all():
        raise ParameterError(name, value, expected)
    if arr.max() > MAX_SPREAD * arr.min():
        raise ParameterError(
            name, value, f"values per leg within a factor {MAX_SPREAD:g} of each other"
        )
    return arr
