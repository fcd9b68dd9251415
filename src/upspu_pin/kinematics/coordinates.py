"""Checking passive coordinates before anything is computed from them."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, JointLimitError, UnreachablePoseError


def check_passive(robot: Robot, q: Sequence[float] | np.ndarray, *, limits: bool = True) -> np.ndarray:
    """Return ``q`` as a float array after checking its length, finiteness and limits.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad], in ``robot.passive_joints`` order.
        limits: Also check the passive joint limits.

    Raises:
        ConfigurationError: Wrong number of values, or a NaN or infinity.
        JointLimitError: A value lies outside its joint's limits.
    """
    try:
        arr = np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(q, _expected(robot)) from None
    if arr.shape != (robot.n,):
        raise ConfigurationError(q, _expected(robot))
    values = arr.tolist()
    if limits:
        for i, (value, lower, upper) in enumerate(zip(values, *_bounds(robot))):
            if not lower <= value <= upper:  # False for NaN too
                if not math.isfinite(value):
                    raise ConfigurationError(q, _expected(robot) + ", all finite")
                raise JointLimitError(robot.passive.joints[i], value, lower, upper)
    elif not all(math.isfinite(v) for v in values):
        raise ConfigurationError(q, _expected(robot) + ", all finite")
    return arr


def _bounds(robot: Robot) -> tuple[list[float], list[float]]:
    cached = robot._cache.get("passive_bounds")
    if cached is None:
        cached = (robot.passive.lower.tolist(), robot.passive.upper.tolist())
        robot._cache["passive_bounds"] = cached
    return cached  # type: ignore[return-value]


def _expected(robot: Robot) -> str:
    names = ", ".join(f"{j} [{u}]" for j, u in zip(robot.passive.joints, robot.passive.units))
    return f"{robot.n} values ({names})"


def check_leg_lengths(robot: Robot, lengths: np.ndarray) -> None:
    """Raise if a leg length leaves its actuator's stroke.

    Args:
        robot: The robot.
        lengths: Leg lengths [m], in leg order.

    Raises:
        UnreachablePoseError: A length is outside the leg's limits (or NaN).
    """
    for leg, rho in zip(robot.legs, lengths.tolist()):
        lo, hi = leg.length_limits
        if not lo <= rho <= hi:  # False for NaN too
            raise UnreachablePoseError(leg.name, "length [m]", rho, lo, hi)
