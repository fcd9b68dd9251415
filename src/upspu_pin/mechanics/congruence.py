r"""What the congruence transformation (CCT) of the parallel module and of a hybrid machine share.

Both take, unless given, the actuator forces of a load applied to the
unloaded structure, :math:`\tau = K_q J (J^T K_q J)^{-1} g`, and both hold
:math:`K_{CCT}` to one stability rule: positive definite, its smallest
eigenvalue above :data:`STABLE_RTOL` times the magnitude of its largest.
"""

from __future__ import annotations

import numpy as np

from upspu_pin.errors import LoadCapacityError

#: K_CCT is stable when its smallest eigenvalue exceeds this fraction of its largest (in magnitude).
STABLE_RTOL = 1e-12


def load_distribution(J: np.ndarray, k: np.ndarray, load: np.ndarray) -> np.ndarray:
    r"""The actuator forces [N] that carry ``load`` on the unloaded structure.

    :math:`\tau = K_q J (J^T K_q J)^{-1} g`. With m = n legs they are the
    only forces with :math:`J^T \tau = g`; with m > n, the ones a load
    applied to the unloaded structure takes.

    Args:
        J: (m, n) leg rate per coordinate rate.
        k: (m,) actuator stiffness per leg [N/m].
        load: (n,) the generalised load :math:`g` [N, N·m].
    """
    tau: np.ndarray = k * (J @ np.linalg.solve(J.T @ (k[:, None] * J), load))
    return tau


def check_stable(K: np.ndarray) -> None:
    """Raise unless the symmetric K_CCT is positive definite (see :data:`STABLE_RTOL`).

    Raises:
        LoadCapacityError: ``reason="unstable"``: the load buckles the structure;
            ``value`` is the smallest eigenvalue.
    """
    eig = np.linalg.eigvalsh(K)
    if not eig[0] > STABLE_RTOL * abs(eig[-1]):  # negative or zero
        raise LoadCapacityError(
            "unstable", load_fraction=float("nan"), residual=float("nan"), iterations=0,
            joint="smallest eigenvalue of K_CCT", value=float(eig[0]),
        )
