r"""Leg lengths of the closed chain, with their first and second derivatives.

For chain coordinates ``x`` (see :mod:`upspu_pin.description.chains`), with the
socket points :math:`P_i(x)`, the base points :math:`B_i`,
:math:`d_i = P_i - B_i`, :math:`\rho_i = \lVert d_i\rVert`,
:math:`u_i = d_i/\rho_i` and the socket Jacobians
:math:`J_{P_i} = \partial P_i / \partial x` (linear rows of Pinocchio's
``LOCAL_WORLD_ALIGNED`` frame Jacobian):

.. math::
    \frac{\partial \rho_i}{\partial x} = u_i^T J_{P_i}, \qquad
    \frac{\partial^2 \rho_i}{\partial x\,\partial x} =
      \frac{1}{\rho_i} J_{P_i}^T (I - u_i u_i^T) J_{P_i}
      + \sum_c u_{i,c}\, \frac{\partial^2 P_{i,c}}{\partial x\,\partial x},

the last term from Pinocchio's kinematic Hessians
(:func:`pinocchio.computeJointKinematicHessians`,
:func:`pinocchio.getFrameKinematicHessian` in ``LOCAL_WORLD_ALIGNED``: the
derivative of the frame Jacobian, whose linear block is the plain second
derivative of the frame origin). The tests check every derivative against
finite differences.

Pinocchio 4.1's Python binding returns the (6, nv, nv) Eigen tensor as a
C-ordered array over Eigen's column-major memory; :func:`kinematic_hessian`
undoes that, so that ``T[c, a, b]`` = d J[c, a] / d q_b.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.chains import Chain

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class ChainKinematics:
    """Platform and leg kinematics at chain coordinates ``x``.

    Attributes:
        x: The chain coordinates [m, rad].
        position: Platform centre P [m], world frame.
        rotation: Platform rotation Q (3, 3), platform to world.
        Js: (6, N) platform Jacobian, ``LOCAL_WORLD_ALIGNED`` at P, [linear; angular].
        Js_dx: (6, N, N) its derivative: ``Js_dx[:, a, b]`` = d Js[:, a] / d x_b.
        lengths: (m,) leg lengths rho_i [m].
        vectors: (m, 3) leg vectors d_i = P_i - B_i [m], world frame.
        J: (m, N) d rho / d x.
        H: (m, N, N) second derivatives of rho_i.
    """

    x: np.ndarray
    position: np.ndarray
    rotation: np.ndarray
    Js: np.ndarray
    Js_dx: np.ndarray
    lengths: np.ndarray
    vectors: np.ndarray
    J: np.ndarray
    H: np.ndarray


def chain_kinematics(chain: Chain, x: np.ndarray, *, hessians: bool = True) -> ChainKinematics:
    """Evaluate the chain at ``x``.

    Args:
        chain: The passive chain.
        x: Chain coordinates [m, rad], ``chain.coordinates`` order.
        hessians: Also compute the second derivatives (``Js_dx`` and ``H``;
            zeros otherwise).
    """
    with chain.scratch() as data:
        return _evaluate(chain, chain.model, data, np.array(x, dtype=float), hessians)


def _evaluate(
    chain: Chain, model: pin.Model, data: pin.Data, x: np.ndarray, hessians: bool
) -> ChainKinematics:
    N = chain.size
    pin.computeJointJacobians(model, data, x)
    pin.updateFramePlacements(model, data)
    if hessians:
        pin.computeJointKinematicHessians(model, data, x)
    pf = chain.platform_frame
    Js = pin.getFrameJacobian(model, data, pf, _LWA)
    Js_dx = kinematic_hessian(model, data, pf) if hessians else np.zeros((6, N, N))
    sockets = chain.socket_frames
    m = len(sockets)
    vectors = np.array([data.oMf[fid].translation for fid in sockets]) - chain.base_points
    # np.linalg.norm's numbers (the square root of d . d), leg by leg
    lengths = np.array([math.sqrt(d.dot(d)) for d in vectors]).reshape(m)
    u = vectors / lengths[:, None]
    Jp = np.array([pin.getFrameJacobian(model, data, fid, _LWA)[:3] for fid in sockets]).reshape(m, 3, N)
    J = np.matmul(u[:, None, :], Jp)[:, 0]  # u_i @ Jp_i, each leg's vector-matrix product
    if hessians:
        Hp = np.array([kinematic_hessian(model, data, fid)[:3] for fid in sockets]).reshape(m, 3, N * N)
        transverse = Jp - u[:, :, None] * J[:, None, :]  # np.outer's products
        H = (np.matmul(transverse.transpose(0, 2, 1), transverse) / lengths[:, None, None]
             + np.matmul(u[:, None, :], Hp).reshape(m, N, N))
    else:
        H = np.zeros((m, N, N))
    return ChainKinematics(
        x=x,
        position=data.oMf[pf].translation.copy(),
        rotation=data.oMf[pf].rotation.copy(),
        Js=Js.copy(),
        Js_dx=Js_dx,
        lengths=lengths,
        vectors=vectors,
        J=J,
        H=H,
    )


def kinematic_hessian(model: pin.Model, data: pin.Data, frame: int) -> np.ndarray:
    """The frame's kinematic Hessian, ``LOCAL_WORLD_ALIGNED``, as ``T[c, a, b] = dJ[c, a]/dq_b``.

    Needs :func:`pinocchio.computeJointKinematicHessians` and the frame
    placements at the current configuration.

    Returns:
        (6, nv, nv) [linear; angular] rows of the frame Jacobian, differentiated.
    """
    raw = np.asarray(pin.getFrameKinematicHessian(model, data, frame, _LWA))
    return raw.ravel(order="C").reshape(raw.shape, order="F")
