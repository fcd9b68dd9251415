r"""Self-weight and payload: gravity from the URDF's inertias on the passive coordinates.

**The load.** Pinocchio's :math:`g(q)` (``computeGeneralizedGravity``) is the
gradient of the open tree's potential energy in all joint coordinates. With
the velocity map G of :mod:`upspu_pin.dynamics.mass` (virtual displacements
of the closed chain :math:`\delta q = G\,\delta q_p`), the generalised force
of gravity on the passive coordinates is

.. math:: Q = -G^T g(q) + J_s^T w_{payload}, \qquad
    w_{payload} = [m g;\ (c - P) \times m g],

the second term for a payload of mass m at the point c fixed to the platform
(P the platform centre, :math:`J_s` the passive leg's Jacobian at P,
``LOCAL_WORLD_ALIGNED``, [linear; angular]). Every moving body counts: the
passive chain, the platform and every leg's links (the base does not move).
The gravity vector is the Pinocchio model's, (0, 0, -9.81) m/s² in world axes.

**A platform wrench with the same effect.** :math:`w_{eq}`, the wrench at P of
least Euclidean norm with :math:`J_s^T w_{eq} = Q`; applied as a dead load
(``up.loaded_equilibrium(force=w[:3], moment=w[3:])``) it does the same
virtual work as the weights on every link, at the unloaded pose.

**The deflection** it causes: :mod:`upspu_pin.dynamics.self_weight`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot
from upspu_pin.dynamics.mass import velocity_map
from upspu_pin.errors import ParameterError
from upspu_pin.kinematics.inverse import inverse_kinematics
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES
from upspu_pin.mechanics.loads import vector3

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class GravityLoad:
    """The weight of every moving body (and a payload) at one pose.

    Attributes:
        generalized_force: (n,) Q, gravity's generalised force on the passive
            coordinates [N or N·m], ``axes`` order (positive: it pushes the
            coordinate up).
        wrench: (6,) the least-norm platform wrench [F; M] [N, N·m] with
            ``Js.T @ wrench == generalized_force``, world axes, at P.
        payload_wrench: (6,) the payload's own weight as a wrench at P [N, N·m].
        moving_mass: Mass of every moving body plus the payload [kg].
        gravity: The gravity vector, world axes [m/s²].
        q: Passive coordinates [m, rad].
        axes: The passive coordinates' names.
        units: Their units.
        wrench_axes: Labels of the wrench's components, [linear; angular].
        frame: The frame of the wrenches.
    """

    generalized_force: np.ndarray
    wrench: np.ndarray
    payload_wrench: np.ndarray
    moving_mass: float
    gravity: np.ndarray
    q: np.ndarray
    axes: tuple[str, ...]
    units: tuple[str, ...]
    wrench_axes: tuple[str, ...] = TWIST_AXES
    frame: str = CARTESIAN_FRAME


def gravity_load(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    payload_mass: float = 0.0,
    payload_com: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
) -> GravityLoad:
    """Gravity's generalised force on the passive coordinates, and its platform wrench.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        payload_mass: A payload's mass [kg] (0: self-weight only).
        payload_com: Its centre of mass in the platform frame [m].

    Raises:
        ParameterError: ``payload_mass`` is negative or not finite, or
            ``payload_com`` is not 3 finite numbers.
        JointLimitError, UnreachablePoseError: ``q`` is not a reachable pose.
        SingularConfigurationError: The legs cannot follow the platform.
    """
    if not (isinstance(payload_mass, (int, float)) and not isinstance(payload_mass, bool)
            and 0.0 <= payload_mass < float("inf")):
        raise ParameterError("payload_mass", payload_mass, "a finite mass >= 0 [kg]")
    com = vector3("payload_com", payload_com)
    pose = inverse_kinematics(robot, q)
    frame = robot.passive.platform_frame
    with robot.scratch() as ws:
        G = velocity_map(robot, ws, pose.q)  # runs the forward kinematics of pose.q
        Js = np.array(pin.getFrameJacobian(ws.model, ws.data, frame, _LWA))[:, list(robot.passive.idx_v)]
        g = np.array(pin.computeGeneralizedGravity(ws.model, ws.data, pose.q))
        placement = pin.updateFramePlacement(ws.model, ws.data, frame)
        gravity = np.array(ws.model.gravity.linear)
        bodies = float(sum(inertia.mass for inertia in ws.model.inertias[1:]))
    weight = float(payload_mass) * gravity
    arm = placement.rotation @ com
    payload = np.concatenate([weight, np.cross(arm, weight)])
    Q = -G.T @ g + Js.T @ payload
    wrench = Js @ np.linalg.solve(Js.T @ Js, Q)
    return GravityLoad(
        generalized_force=Q, wrench=wrench, payload_wrench=payload,
        moving_mass=bodies + float(payload_mass), gravity=gravity, q=pose.q_passive,
        axes=robot.passive_joints, units=robot.passive.units,
    )

