r"""The closed chain's mass matrix in passive coordinates, from Pinocchio's CRBA.

The open tree (passive chain and every leg, loop closures cut) has the
joint-space inertia :math:`M(q)` (``pin.crba``, nv × nv). The closures tie
every joint velocity to the passive rates: with :math:`\Gamma` the Jacobian of
the point-anchor closures (3m × nv), split into its passive columns
:math:`\Gamma_p` and leg columns :math:`\Gamma_l` (square, one 3 × 3 block per
leg: the U's two axes and the prismatic joint),

.. math::
    \Gamma_p \dot q_p + \Gamma_l \dot q_l = 0 \;\Rightarrow\;
    \dot q = G \dot q_p, \quad
    G = \begin{bmatrix} I \\ -\Gamma_l^{-1} \Gamma_p \end{bmatrix}
    \ (\text{rows in Pinocchio's velocity order}),

as :func:`upspu_pin.kinematics.jacobians.constraint_jacobian` does. The
kinetic energy of the closed chain is
:math:`T = \tfrac12 \dot q_p^T M_{red} \dot q_p` with

.. math:: M_{red} = G^T M G \quad (n \times n).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot, Scratch
from upspu_pin.errors import ConventionError, SingularConfigurationError
from upspu_pin.kinematics.inverse import inverse_kinematics
from upspu_pin.kinematics.validity import SINGULAR_RTOL


@dataclass(frozen=True)
class ReducedMass:
    """The closed chain's mass matrix in passive coordinates at one pose.

    Attributes:
        M: (n, n) reduced mass matrix G^T M G, rows and columns ``axes``
            [kg, kg·m, kg·m²] (by the units of the two coordinates).
        G: (nv, n) joint velocity per passive rate, rows in Pinocchio's
            velocity order [1, m/rad, rad/m].
        q_passive: Passive coordinates [m, rad].
        q: The full Pinocchio configuration (legs closed).
        axes: The passive coordinates' names.
        units: Their units (``"m"`` or ``"rad"``).
    """

    M: np.ndarray
    G: np.ndarray
    q_passive: np.ndarray
    q: np.ndarray
    axes: tuple[str, ...]
    units: tuple[str, ...]


def velocity_map(robot: Robot, ws: Scratch, q: np.ndarray) -> np.ndarray:
    r"""G (nv × n) at the full configuration ``q``: :math:`\dot q = G \dot q_p`.

    Leaves the joint Jacobians of ``q`` in ``ws.data``.

    Args:
        robot: The robot.
        ws: The caller's scratch space (its data is overwritten).
        q: A full configuration with every loop closed (from inverse kinematics).

    Raises:
        ConventionError: Some joint is neither passive nor a leg's.
        SingularConfigurationError: The legs' closure block loses rank (a leg
            cannot follow the platform); carries its smallest singular value.
    """
    model = ws.model
    passive_v = list(robot.passive.idx_v)
    leg_v = [i for leg in robot.legs for i in leg.idx_v]
    if len(passive_v) + len(leg_v) != model.nv:
        raise ConventionError(
            f"{robot.name}: {model.nv} joint velocities, but only {len(passive_v) + len(leg_v)} "
            "belong to the passive chain or a leg",
            [str(name) for name in model.names[1:]],
        )
    pin.computeJointJacobians(model, ws.data, q)
    blocks = []
    for cm, cd in zip(ws.constraint_models, ws.constraint_datas):
        cm.calc(model, ws.data, cd)
        blocks.append(np.array(cm.jacobian(model, ws.data, cd)))
    gamma = np.vstack(blocks)
    gamma_l = gamma[:, leg_v]
    sigma = np.linalg.svd(gamma_l, compute_uv=False)
    if not sigma[-1] > SINGULAR_RTOL * sigma[0]:
        raise SingularConfigurationError(float(sigma[-1]), float(sigma[0]), SINGULAR_RTOL * float(sigma[0]))
    G = np.zeros((model.nv, len(passive_v)))
    G[passive_v] = np.eye(len(passive_v))
    G[leg_v] = -np.linalg.solve(gamma_l, gamma[:, passive_v])
    return G


def joint_space_inertia(ws: Scratch, q: np.ndarray) -> np.ndarray:
    """The open tree's joint-space inertia M(q) (nv × nv), symmetric [kg, kg·m, kg·m²]."""
    M = np.array(pin.crba(ws.model, ws.data, q))  # pin >= 3 returns both triangles
    out: np.ndarray = (M + M.T) / 2
    return out


def reduced_mass_matrix(robot: Robot, q: Sequence[float] | np.ndarray) -> ReducedMass:
    """M_red = G^T M G at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].

    Raises:
        JointLimitError, UnreachablePoseError: ``q`` is not a reachable pose.
        SingularConfigurationError: The legs cannot follow the platform.
    """
    pose = inverse_kinematics(robot, q)
    with robot.scratch() as ws:
        G = velocity_map(robot, ws, pose.q)
        M = joint_space_inertia(ws, pose.q)
    M_red = G.T @ M @ G
    return ReducedMass(
        M=(M_red + M_red.T) / 2, G=G, q_passive=pose.q_passive, q=pose.q,
        axes=robot.passive_joints, units=robot.passive.units,
    )
