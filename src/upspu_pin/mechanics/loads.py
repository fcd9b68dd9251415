"""Loads applied at the platform centre: a force and a (dead) moment, in world axes."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from upspu_pin.errors import ParameterError


def vector3(name: str, value: Sequence[float] | np.ndarray) -> np.ndarray:
    """``value`` as 3 finite numbers.

    Raises:
        ParameterError: It is not 3 finite numbers.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, "3 finite numbers (world x, y, z)") from None
    if arr.shape != (3,) or not np.isfinite(arr).all():
        raise ParameterError(name, value, "3 finite numbers (world x, y, z)")
    return arr


def applied_wrench(
    force: Sequence[float] | np.ndarray, moment: Sequence[float] | np.ndarray
) -> np.ndarray:
    """The wrench [F; M] [N, N·m], world axes, from a force and a moment.

    Raises:
        ParameterError: ``force`` or ``moment`` is not 3 finite numbers.
    """
    return np.concatenate([vector3("force", force), vector3("moment", moment)])
