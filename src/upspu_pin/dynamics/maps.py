r"""The lowest natural frequency and the self-weight deflection over a workspace, pose by pose.

Each pose is evaluated by the per-pose functions
(:func:`~upspu_pin.dynamics.frequencies.natural_frequencies`,
:func:`~upspu_pin.dynamics.self_weight.self_weight_deflection`), so the values
are theirs exactly. A pose that the validity rule rejects (outside a limit,
a stroke or a U's limits, or singular) or whose load buckles the structure
is not an error here: its values are NaN and ``valid`` is False, as in
:class:`upspu_pin.SweepResult`. About 0.75 ms per pose for the frequencies
and 20 ms for the deflection (which solves the exact equilibrium too; 3ups_pu,
one core).

**Size.** A map over more poses than its limit is refused before any pose is
evaluated, with :class:`~upspu_pin.errors.SizeLimitError` and the
estimate of its time and memory. The limits are those of the sweeps
(:mod:`upspu_pin.batch.budget`: ``max_poses=``, ``UPSPU_MAX_POSES``), but
without one raised on purpose a map takes at most the poses of about ten
minutes (:data:`MAP_POSES`): a pose costs it 750 (frequencies) to 20,000
(self-weight) times what it costs a sweep.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.batch.budget import Estimate, check_count
from upspu_pin.batch.poses import checked_poses
from upspu_pin.description.robot import Robot
from upspu_pin.dynamics.frequencies import FREQUENCY_STIFFNESS, natural_frequencies
from upspu_pin.dynamics.self_weight import self_weight_deflection
from upspu_pin.errors import (
    JointLimitError,
    LoadCapacityError,
    ParameterError,
    SingularConfigurationError,
    UnknownNameError,
    UnreachablePoseError,
)
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.stiffness.vjm import LinkStiffness

#: The errors that make a pose invalid in a map (not a bad argument).
_POSE_ERRORS = (JointLimitError, UnreachablePoseError, SingularConfigurationError, LoadCapacityError)
#: Time per pose of each map on one core [s] (3ups_pu: 0.75 ms and 20 ms measured; rounded up).
SECONDS_PER_POSE = {"frequency_map": 1e-3, "self_weight_map": 25e-3}
#: Default pose limit of each map (about ten minutes), unless ``max_poses`` or
#: ``UPSPU_MAX_POSES`` sets one on purpose.
MAP_POSES = {"frequency_map": 600_000, "self_weight_map": 25_000}


@dataclass(frozen=True)
class FrequencyMap:
    """Natural frequencies at N poses.

    Attributes:
        q: (N, n) passive coordinates [m, rad].
        frequencies: (N, n) natural frequencies per pose, ascending [Hz]; NaN where not valid.
        valid: (N,) the pose is reachable and regular.
        stiffness: ``"TSM"`` or ``"VJM"``.
    """

    q: np.ndarray
    frequencies: np.ndarray
    valid: np.ndarray
    stiffness: str

    @property
    def lowest(self) -> np.ndarray:
        """(N,) the lowest natural frequency per pose [Hz] (NaN where not valid)."""
        out: np.ndarray = self.frequencies[:, 0]
        return out

    @property
    def lowest_over_workspace(self) -> float:
        """The lowest frequency over the valid poses [Hz].

        Raises:
            ParameterError: No pose is valid (the minimum is undefined).
        """
        if not self.valid.any():
            raise ParameterError("q", f"{len(self.q)} poses",
                                 "a workspace with at least one reachable, regular pose")
        return float(np.min(self.lowest[self.valid]))


@dataclass(frozen=True)
class SelfWeightMap:
    """Self-weight (and payload) deflection at N poses.

    Attributes:
        q: (N, n) passive coordinates [m, rad].
        deflection: (N, n) passive-coordinate deflection [m, rad]; NaN where not valid.
        platform_deflection: (N, 6) platform deflection [m, rad], [linear;
            angular], ``LOCAL_WORLD_ALIGNED`` at P; NaN where not valid.
        valid: (N,) reachable, regular, and the weight does not buckle the structure.
    """

    q: np.ndarray
    deflection: np.ndarray
    platform_deflection: np.ndarray
    valid: np.ndarray


def _check_size(robot: Robot, q: object, *, kind: str, max_poses: int | None) -> None:
    """Refuse a map over more poses than its limit, before ``q`` is even converted.

    Raises:
        SizeLimitError: Over the limit, or (no limit set on purpose) more
            memory than the system has available.
        ParameterError: ``max_poses`` is not a whole number >= 1.
    """
    try:
        count = len(q)  # type: ignore[arg-type]
    except TypeError:
        return  # not a sequence: _poses says what is wrong
    memory = float(count) * 8 * (3 * robot.n + 7)  # q, its copy, the outputs
    check_count("poses", count, keyword="max_poses", given=max_poses,
                estimate=Estimate(memory, float(count) * SECONDS_PER_POSE[kind]),
                cap=(kind, MAP_POSES[kind]))


def frequency_map(
    robot: Robot,
    q: Sequence[Sequence[float]] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
    stiffness: str = "TSM",
    links: LinkStiffness | None = None,
    max_poses: int | None = None,
) -> FrequencyMap:
    """Natural frequencies at every pose of ``q`` (see the module).

    Args:
        robot: The robot.
        q: (N, n) passive coordinates [m, rad].
        k: Actuator stiffness [N/m], one value or one per leg.
        stiffness: ``"TSM"`` or ``"VJM"``.
        links: The links for the VJM.
        max_poses: The pose limit (default: ``UPSPU_MAX_POSES``, else
            :data:`MAP_POSES`); see the module.

    Raises:
        SizeLimitError: More poses than the limit (before any pose).
        ConfigurationError: ``q`` is not (N, n) finite coordinates.
        UnknownNameError, ParameterError: A bad ``stiffness`` or ``k`` (before any pose).
    """
    _check_size(robot, q, kind="frequency_map", max_poses=max_poses)
    poses = checked_poses(robot, q)
    name = stiffness.upper() if isinstance(stiffness, str) else stiffness
    if name not in FREQUENCY_STIFFNESS:
        raise UnknownNameError("stiffness model", str(stiffness), FREQUENCY_STIFFNESS)
    per_leg("k", k, robot.m)
    out = np.full(poses.shape, np.nan)
    valid = np.zeros(len(poses), dtype=bool)
    for i, pose in enumerate(poses):
        try:
            out[i] = natural_frequencies(robot, pose, k=k, stiffness=str(name), links=links).frequencies
        except _POSE_ERRORS:
            continue
        valid[i] = True
    return FrequencyMap(q=poses, frequencies=out, valid=valid, stiffness=str(name))


def self_weight_map(
    robot: Robot,
    q: Sequence[Sequence[float]] | np.ndarray,
    *,
    payload_mass: float = 0.0,
    payload_com: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    k: float | Sequence[float] = DEFAULT_K,
    nonlinear: bool = False,
    max_poses: int | None = None,
) -> SelfWeightMap:
    """Self-weight deflection at every pose of ``q`` (see the module).

    Args:
        robot: The robot.
        q: (N, n) unloaded passive coordinates [m, rad].
        payload_mass: A payload's mass [kg].
        payload_com: Its centre of mass in the platform frame [m].
        k: Actuator stiffness [N/m], one value or one per leg.
        nonlinear: The exact deflection rather than the linear one (see
            :func:`~upspu_pin.dynamics.self_weight.self_weight_deflection`).
        max_poses: The pose limit (default: ``UPSPU_MAX_POSES``, else
            :data:`MAP_POSES`); see the module.

    Raises:
        SizeLimitError: More poses than the limit (before any pose).
        ConfigurationError: ``q`` is not (N, n) finite coordinates.
        ParameterError: A bad payload, ``k`` or ``nonlinear`` (before any pose).
    """
    _check_size(robot, q, kind="self_weight_map", max_poses=max_poses)
    poses = checked_poses(robot, q)
    per_leg("k", k, robot.m)
    if not isinstance(nonlinear, bool):
        raise ParameterError("nonlinear", nonlinear, "True or False")
    deflection = np.full(poses.shape, np.nan)
    platform = np.full((len(poses), 6), np.nan)
    valid = np.zeros(len(poses), dtype=bool)
    for i, pose in enumerate(poses):
        try:
            result = self_weight_deflection(robot, pose, payload_mass=payload_mass,
                                            payload_com=payload_com, k=k, nonlinear=nonlinear)
        except _POSE_ERRORS:
            continue
        deflection[i], platform[i], valid[i] = result.deflection, result.platform_deflection, True
    return SelfWeightMap(q=poses, deflection=deflection, platform_deflection=platform, valid=valid)
