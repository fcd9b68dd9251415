r"""Natural frequencies and mode shapes of the closed chain at a pose.

Small free vibrations about an unloaded equilibrium obey
:math:`M_{red}\,\ddot{\delta q} + K\,\delta q = 0` in passive coordinates,
with :math:`M_{red} = G^T M G` (:mod:`upspu_pin.dynamics.mass`) and K the
stiffness of the TSM (:math:`J^T K_q J`: rigid links, the Hessian of the
actuators' elastic energy at zero load) or of the VJM (flexible links). The
circular frequencies :math:`\omega_j` and mode shapes :math:`\phi_j` solve the
generalised symmetric eigenproblem

.. math:: K \phi_j = \omega_j^2 M_{red} \phi_j, \qquad
    \Phi^T M_{red} \Phi = I, \quad \Phi^T K \Phi = \mathrm{diag}(\omega_j^2),

and :math:`f_j = \omega_j / 2\pi`. The links' masses are those of the URDF,
rigid (with the VJM, the links' flexibility enters K only: their own
vibration modes, far higher, are not modelled). Gravity and other preloads
are left out (their geometric stiffness is not in K).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.dynamics.mass import reduced_mass_matrix
from upspu_pin.errors import SingularMassError, UnknownNameError
from upspu_pin.mechanics.actuators import DEFAULT_K
from upspu_pin.stiffness.tsm import traditional_stiffness
from upspu_pin.stiffness.vjm import LinkStiffness, virtual_joint_stiffness

#: Stiffness models the frequencies can use.
FREQUENCY_STIFFNESS = ("TSM", "VJM")
#: The reduced mass matrix counts as singular when its smallest eigenvalue is at
#: most this times its largest (its Cholesky factor would lose every digit).
MASS_RTOL = 1e-12


@dataclass(frozen=True)
class NaturalFrequencies:
    """Natural frequencies and mode shapes at one pose, lowest first.

    Attributes:
        frequencies: (n,) natural frequencies f_j [Hz], ascending.
        omega: (n,) circular frequencies 2 pi f_j [rad/s].
        modes: (n, n) mode shapes, one per column (column j for
            ``frequencies[j]``), rows ``axes``; mass-normalised
            (``modes.T @ M @ modes = I``), so column entries are
            [m or rad] per unit of modal coordinate [√kg·m]; sign fixed so
            that the largest entry of each column is positive.
        K: (n, n) the stiffness used [N/m, N, N·m/rad].
        M: (n, n) the reduced mass matrix [kg, kg·m, kg·m²].
        q: Passive coordinates [m, rad].
        axes: The passive coordinates' names (rows of ``modes``, K, M).
        units: Their units (``"m"`` or ``"rad"``).
        stiffness: ``"TSM"`` or ``"VJM"``.
        k: Actuator stiffness per leg [N/m].
    """

    frequencies: np.ndarray
    omega: np.ndarray
    modes: np.ndarray
    K: np.ndarray
    M: np.ndarray
    q: np.ndarray
    axes: tuple[str, ...]
    units: tuple[str, ...]
    stiffness: str
    k: np.ndarray

    @property
    def lowest(self) -> float:
        """The lowest natural frequency [Hz]."""
        return float(self.frequencies[0])

    def mode(self, j: int) -> dict[str, float]:
        """Mode shape j by axis name, scaled so that its largest entry is 1 [1]."""
        phi = self.modes[:, j] / float(np.max(np.abs(self.modes[:, j])))
        return dict(zip(self.axes, phi.tolist()))

    def as_dict(self) -> dict[str, object]:
        """JSON-ready data."""
        return {
            "frequencies_hz": self.frequencies.tolist(), "omega_rad_s": self.omega.tolist(),
            "modes": self.modes.tolist(), "axes": list(self.axes), "units": list(self.units),
            "K": self.K.tolist(), "M": self.M.tolist(), "q": self.q.tolist(),
            "stiffness": self.stiffness, "k": self.k.tolist(),
        }


def check_mass(M: np.ndarray, axes: Sequence[str]) -> None:
    """M is positive definite to rounding: its smallest eigenvalue exceeds MASS_RTOL times its largest.

    Raises:
        SingularMassError: It is not (zero masses, or a motion without inertia).
    """
    eig = np.linalg.eigvalsh(M)
    threshold = MASS_RTOL * float(eig[-1]) if np.isfinite(eig).all() else float("nan")
    if not (eig[-1] > 0 and eig[0] > threshold):
        raise SingularMassError(float(eig[0]), float(eig[-1]), max(threshold, 0.0), axes)


def generalized_eigh(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r"""Solve :math:`K \phi = \lambda M \phi` for symmetric K and positive definite M.

    With :math:`M = L L^T` (Cholesky), :math:`L^{-1} K L^{-T} y = \lambda y`
    and :math:`\phi = L^{-T} y`, so that :math:`\Phi^T M \Phi = I`.

    Returns:
        ``(eigenvalues, modes)``: ascending eigenvalues (clipped at 0, as K is
        positive semi-definite up to rounding) and the modes as columns.
    """
    L = np.linalg.cholesky(M)
    A = np.linalg.solve(L, np.linalg.solve(L, K).T)  # L^-1 K L^-T (K symmetric)
    eig, y = np.linalg.eigh((A + A.T) / 2)
    modes: np.ndarray = np.linalg.solve(L.T, y)
    return np.maximum(eig, 0.0), modes


def natural_frequencies(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    k: float | Sequence[float] = DEFAULT_K,
    stiffness: str = "TSM",
    links: LinkStiffness | None = None,
) -> NaturalFrequencies:
    """Natural frequencies and mode shapes at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        k: Actuator stiffness [N/m], one value or one per leg.
        stiffness: ``"TSM"`` (rigid links) or ``"VJM"`` (flexible links).
        links: The links' material and section for the VJM (default: steel
            bars of the design's leg radius, :class:`LinkStiffness`).

    Raises:
        UnknownNameError: ``stiffness`` is not one of :data:`FREQUENCY_STIFFNESS`.
        JointLimitError, UnreachablePoseError: ``q`` is not a reachable pose.
        SingularConfigurationError: J_rigid loses rank; carries sigma_min.
        SingularMassError: The reduced mass matrix is singular (massless
            bodies); carries its smallest eigenvalue.
    """
    name = stiffness.upper() if isinstance(stiffness, str) else stiffness
    if name not in FREQUENCY_STIFFNESS:
        raise UnknownNameError("stiffness model", str(stiffness), FREQUENCY_STIFFNESS)
    if name == "TSM":
        model = traditional_stiffness(robot, q, k=k)
        K, kq = model.K, model.k
    else:
        vjm = virtual_joint_stiffness(robot, q, k=k, links=links if links is not None else LinkStiffness())
        K, kq = vjm.K, vjm.k
    mass = reduced_mass_matrix(robot, q)
    check_mass(mass.M, mass.axes)
    eig, modes = generalized_eigh(K, mass.M)
    signs = np.sign(modes[np.argmax(np.abs(modes), axis=0), np.arange(modes.shape[1])])
    modes = modes * signs
    omega = np.sqrt(eig)
    return NaturalFrequencies(
        frequencies=omega / (2 * math.pi), omega=omega, modes=modes, K=K, M=mass.M,
        q=mass.q_passive, axes=robot.passive_joints, units=robot.passive.units,
        stiffness=str(name), k=np.array(kq),
    )
