"""Checking passive coordinates before anything is computed from them."""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable, Sequence

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, JointLimitError, ParameterError
from upspu_pin.kinematics.validity import check_passive_limits


def check_passive(robot: Robot, q: Sequence[float] | np.ndarray, *, limits: bool = True) -> np.ndarray:
    """Return ``q`` as a new float array after checking its type, length, finiteness and limits.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad], in ``robot.passive_joints`` order:
            real numbers (not booleans, complex numbers, strings or masked arrays).
        limits: Also check the passive joint limits (the validity rule's part 1).

    Raises:
        ConfigurationError: Not n real numbers, or a NaN or infinity.
        JointLimitError: A value lies outside its joint's limits.
    """
    if not isinstance(robot, Robot):
        raise ParameterError("robot", robot, "a Robot, from upspu_pin.load(...)")
    arr = real_vector(q, robot.n, lambda: _expected(robot))
    if limits:
        try:
            check_passive_limits(robot, arr)  # NaN and infinities are outside too
        except JointLimitError:
            if not np.isfinite(arr).all():
                raise ConfigurationError(q, _expected(robot) + ", all finite") from None
            raise
    elif not all(map(math.isfinite, arr.tolist())):
        raise ConfigurationError(q, _expected(robot) + ", all finite")
    return arr


def real_vector(values: object, size: int, expected: str | Callable[[], str]) -> np.ndarray:
    """``values`` as a new float array of ``size`` real numbers, or ConfigurationError.

    Booleans, complex numbers, strings, masked arrays and other objects are
    refused rather than converted (numpy would silently turn ``True`` into
    1.0, drop an imaginary part or ignore a mask). ``expected`` (or what it
    returns, built only on error) says what a valid value looks like.
    """
    try:
        return _real_vector(values, size)
    except (ValueError, TypeError, OverflowError):
        raise ConfigurationError(values, expected if isinstance(expected, str) else expected()) from None


def _real_vector(values: object, size: int) -> np.ndarray:
    arr = real_array(values, ndim=1)
    if arr.shape != (size,):
        raise ValueError
    return arr


def real_array(values: object, *, ndim: int, copy: bool = True) -> np.ndarray:
    """``values`` as a float array of ``ndim`` dimensions of real numbers, or ValueError.

    The one rule of what counts as real numbers, for one pose
    (:func:`real_vector`) and for many (a sweep's (N, n) poses): an integer or
    float array, or nested sequences of real numbers. Booleans, complex
    numbers, strings, masked arrays and other objects are refused rather than
    converted. A float array is returned as it is when ``copy`` is False.
    """
    if isinstance(values, np.ndarray):
        if isinstance(values, np.ma.MaskedArray) or values.dtype.kind not in "iuf":
            raise ValueError
        arr = np.array(values, dtype=float) if copy else np.asarray(values, dtype=float)
    else:
        _check_reals(values, ndim)
        arr = np.array(values, dtype=float)
    if arr.ndim != ndim:
        raise ValueError
    return arr


def _check_reals(values: object, depth: int) -> None:
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence):
        raise ValueError
    for v in values:
        if depth > 1:
            if isinstance(v, np.ndarray):
                if v.dtype.kind not in "iuf" or isinstance(v, np.ma.MaskedArray):
                    raise ValueError
            else:
                _check_reals(v, depth - 1)
        elif isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise ValueError


def _expected(robot: Robot) -> str:
    names = ", ".join(f"{j} [{u}]" for j, u in zip(robot.passive.joints, robot.passive.units))
    return f"{robot.n} real values ({names})"
