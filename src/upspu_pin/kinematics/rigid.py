r"""J_rigid on the fast path: one Pinocchio frame Jacobian and small-array numpy.

This computes the same :math:`J_{rigid} = B^{-1} A J_s` as
:func:`upspu_pin.kinematics.jacobians.parallel_jacobians`, with the fewest
numpy calls: the geometry (socket points in the platform frame, base points)
is read from the model once per robot, and a pose costs one Pinocchio frame
Jacobian, one frame placement and a handful of small products. The tests
check that both routes agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from upspu_pin.description.robot import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
# Levi-Civita symbol as a (9, 3) matrix: (a x b) = vec(a b^T) @ _EPS.
_EPS = np.zeros((9, 3))
for _i, _j, _k, _s in ((0, 1, 2, 1), (1, 2, 0, 1), (2, 0, 1, 1), (0, 2, 1, -1), (2, 1, 0, -1), (1, 0, 2, -1)):
    _EPS[3 * _j + _k, _i] = _s
_ONES = np.ones(3)


@dataclass(frozen=True)
class _Layout:
    """What the fast path reads from the model once per robot.

    ``points`` stacks, for the m legs, the homogeneous socket points
    ``[r'_i; 0]`` (rotated only) and ``[r'_i; 1]`` (placed), so that one
    product with the platform placement gives both ``Q r'_i`` and ``P_i``;
    ``subtract`` removes the base points ``B_i`` from the second half.
    """

    q: np.ndarray
    idx_q: slice | np.ndarray
    idx_v: slice | np.ndarray
    frame: int
    m: int
    points: np.ndarray
    subtract: np.ndarray


def _index(indices: tuple[int, ...]) -> slice | np.ndarray:
    first = indices[0]
    if list(indices) == list(range(first, first + len(indices))):
        return slice(first, first + len(indices))
    return np.array(indices)


def layout(robot: Robot) -> _Layout:
    """The robot's cached fast-path layout."""
    cached = robot._cache.get("rigid_layout")
    if isinstance(cached, _Layout):
        return cached
    m = robot.m
    sockets = np.array([leg.socket_point for leg in robot.legs])
    bases = np.array([leg.base_point for leg in robot.legs])
    points = np.zeros((2 * m, 4))
    points[:m, :3] = sockets
    points[m:, :3] = sockets
    points[m:, 3] = 1.0
    subtract = np.zeros((2 * m, 4))
    subtract[m:, :3] = bases
    lay = _Layout(
        q=pin.neutral(robot.model),
        idx_q=_index(robot.passive.idx_q),
        idx_v=_index(robot.passive.idx_v),
        frame=robot.passive.platform_frame,
        m=m,
        points=points,
        subtract=subtract,
    )
    robot._cache["rigid_layout"] = lay
    return lay


def rigid_jacobian(robot: Robot, q_passive: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """J_rigid, J_s and the leg lengths at checked passive coordinates.

    Args:
        robot: The robot.
        q_passive: Passive coordinates [m, rad], already checked.

    Returns:
        ``(J, Js, lengths)``: J_rigid (m, n); J_s (6, n) in
        ``LOCAL_WORLD_ALIGNED`` at the platform centre, [linear; angular];
        leg lengths (m,) [m].
    """
    lay = layout(robot)
    q = lay.q
    q[lay.idx_q] = q_passive
    model, data = robot.model, robot.data
    Js = pin.computeFrameJacobian(model, data, q, lay.frame, _LWA)[:, lay.idx_v]
    H = pin.updateFramePlacement(model, data, lay.frame).homogeneous
    Z = lay.points @ H.T
    Z -= lay.subtract
    r, d = Z[: lay.m, :3], Z[lay.m :, :3]
    lengths = np.sqrt((d * d) @ _ONES)
    rd = (r[:, :, None] * d[:, None, :]).reshape(-1, 9) @ _EPS  # rows (Q r'_i) x d_i
    A = np.concatenate((d, rd), axis=1)  # the paper's A, eq. 4
    J = (A @ Js) / lengths[:, None]  # B^-1 A Js, eqs. 5 and 7
    return J, Js, lengths
