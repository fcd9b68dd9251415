"""Named results of the stiffness models, carrying their axes, frames and units.

The result classes are frozen dataclasses with a hand-written ``__init__``
(a dataclass keeps an ``__init__`` its class defines): it fills the
instance's ``__dict__`` directly, where the one generated for a frozen
dataclass calls ``object.__setattr__`` once per field, about 0.6 µs more per
object on the per-pose path. Its parameters are the fields, in order, with
their defaults (tested).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class _ComplianceFigures:
    """The paper's two figures of a compliance ``C`` (its diagonal and its trace)."""

    C: np.ndarray

    @property
    def compliance_diagonal(self) -> np.ndarray:
        """The compliance in each direction, diag(C), in ``axes`` order."""
        return np.diag(self.C).copy()

    @property
    def compliance_sum(self) -> float:
        """trace(C), the paper's "sum of the compliance"."""
        return float(np.trace(self.C))


@dataclass(frozen=True)
class JointStiffness(_ComplianceFigures):
    """A stiffness model in passive coordinates (TSM or DSM).

    Attributes:
        model: ``"TSM"`` or ``"DSM"``.
        K: (n, n) stiffness, rows and columns ``axes`` [N/m, N, N·m/rad].
        C: (n, n) compliance, the inverse of K [m/N, 1/N, rad/(N·m)].
        axes: The passive coordinates' names, the order of K's rows.
        units: The passive coordinates' units (``"m"`` or ``"rad"``).
        k: The actuator stiffness used: k_i for each leg [N/m].
        scale: For the DSM, k' / k = 1 / sum(sigma_i^2); 1 for the TSM.
    """

    model: str
    K: np.ndarray
    C: np.ndarray
    axes: tuple[str, ...]
    units: tuple[str, ...]
    k: np.ndarray
    scale: float = 1.0

    def __init__(
        self,
        model: str,
        K: np.ndarray,
        C: np.ndarray,
        axes: tuple[str, ...],
        units: tuple[str, ...],
        k: np.ndarray,
        scale: float = 1.0,
    ) -> None:
        d = self.__dict__
        d["model"] = model
        d["K"] = K
        d["C"] = C
        d["axes"] = axes
        d["units"] = units
        d["k"] = k
        d["scale"] = scale


@dataclass(frozen=True)
class CartesianCompliance(_ComplianceFigures):
    """Zhang's kinetostatic compliance (KCM): a 6 × 6 Cartesian compliance.

    With a rigid passive leg it has rank n: zero in the directions the passive
    leg constrains, and it cannot be inverted (the paper's remark).

    Attributes:
        C: (6, 6) compliance, rows and columns ``axes``: a wrench at the
            platform centre gives the twist-like deflection ``C @ w``
            [m/N, m/(N·m), rad/N, rad/(N·m)].
        axes: Row labels. ``order="pinocchio"`` gives (x, y, z, theta_x,
            theta_y, theta_z), [linear; angular]; ``order="paper"`` gives the
            paper's printed row order (theta_y, theta_x, theta_z, x, y, z).
        frame: The frame (``LOCAL_WORLD_ALIGNED`` at the platform centre).
        order: ``"pinocchio"`` or ``"paper"``.
        c: The actuator compliance used: c_i for each leg [m/N].
    """

    C: np.ndarray
    axes: tuple[str, ...]
    frame: str
    order: str
    c: np.ndarray

    def __init__(self, C: np.ndarray, axes: tuple[str, ...], frame: str, order: str, c: np.ndarray) -> None:
        d = self.__dict__
        d["C"] = C
        d["axes"] = axes
        d["frame"] = frame
        d["order"] = order
        d["c"] = c


@dataclass(frozen=True)
class StiffnessModels:
    """The three models of the paper at one pose, from one Jacobian evaluation.

    Attributes:
        q: Passive coordinates [m, rad].
        leg_lengths: Leg lengths [m], in leg order.
        J: (m, n) J_rigid, actuator rate per passive rate.
        sigma: Singular values of J, largest first.
        tsm: The traditional stiffness model.
        kcm: The kinetostatic compliance model.
        dsm: The dexterous stiffness model.
    """

    q: np.ndarray
    leg_lengths: np.ndarray
    J: np.ndarray
    sigma: np.ndarray
    tsm: JointStiffness
    kcm: CartesianCompliance
    dsm: JointStiffness

    def __init__(
        self,
        q: np.ndarray,
        leg_lengths: np.ndarray,
        J: np.ndarray,
        sigma: np.ndarray,
        tsm: JointStiffness,
        kcm: CartesianCompliance,
        dsm: JointStiffness,
    ) -> None:
        d = self.__dict__
        d["q"] = q
        d["leg_lengths"] = leg_lengths
        d["J"] = J
        d["sigma"] = sigma
        d["tsm"] = tsm
        d["kcm"] = kcm
        d["dsm"] = dsm

    @property
    def sigma_min(self) -> float:
        """Smallest singular value of J."""
        return float(self.sigma[-1])

    @property
    def condition(self) -> float:
        """Condition number of J, sigma_max / sigma_min."""
        return float(self.sigma[0] / self.sigma[-1])
