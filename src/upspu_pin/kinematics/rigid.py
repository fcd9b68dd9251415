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


@dataclass(frozen=True)
class _Layout:
    r"""What the fast path reads from the model once per robot.

    With :math:`g = \mathrm{vec}(H)` the 16 entries of the platform's
    homogeneous placement (rotation Q, centre P, and the constant row
    [0 0 0 1]), every quantity the paper's A and B need is a quadratic form in
    g: :math:`d_i = Q r'_i + P - B_i`, :math:`(Q r'_i) \times d_i` and
    :math:`\rho_i^2 = d_i \cdot d_i`. ``forms`` stacks them, 7 rows per leg,
    as a (7m, 256) matrix acting on :math:`\mathrm{vec}(g g^T)`, so a pose
    costs one small product.
    """

    q: np.ndarray
    idx_q: slice | np.ndarray
    idx_v: slice | np.ndarray
    frame: int
    m: int
    forms: np.ndarray


def _quadratic_forms(sockets: np.ndarray, bases: np.ndarray) -> np.ndarray:
    """The (7m, 256) forms: rows d_i (3), (Q r'_i) x d_i (3), rho_i^2 (1) per leg."""
    m = len(sockets)
    one = np.zeros(16)
    one[15] = 1.0  # g[15] = H[3, 3] = 1
    forms = np.zeros((7 * m, 256))
    for i in range(m):
        rotated = np.zeros((3, 16))  # Q r'_i = rotated @ g
        placed = np.zeros((3, 16))  # d_i = placed @ g
        for a in range(3):
            for k in range(3):
                rotated[a, 4 * a + k] = sockets[i, k]
            placed[a] = rotated[a]
            placed[a, 4 * a + 3] = 1.0  # + P_a
            placed[a, 15] = -bases[i, a]  # - B_ia
        rows = [np.outer(placed[a], one) for a in range(3)]
        for a in range(3):
            b, c = (a + 1) % 3, (a + 2) % 3
            rows.append(np.outer(rotated[b], placed[c]) - np.outer(rotated[c], placed[b]))
        rows.append(placed.T @ placed)
        forms[7 * i : 7 * i + 7] = np.array([f.ravel() for f in rows])
    return forms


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
    sockets = np.array([leg.socket_point for leg in robot.legs])
    bases = np.array([leg.base_point for leg in robot.legs])
    lay = _Layout(
        q=pin.neutral(robot.model),
        idx_q=_index(robot.passive.idx_q),
        idx_v=_index(robot.passive.idx_v),
        frame=robot.passive.platform_frame,
        m=robot.m,
        forms=_quadratic_forms(sockets, bases),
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
    g = pin.updateFramePlacement(model, data, lay.frame).homogeneous.ravel()
    values = (lay.forms @ np.multiply.outer(g, g).ravel()).reshape(lay.m, 7)
    lengths = np.sqrt(values[:, 6])
    J = (values[:, :6] @ Js) / lengths[:, None]  # B^-1 A Js, eqs. 5 and 7
    return J, Js, lengths
