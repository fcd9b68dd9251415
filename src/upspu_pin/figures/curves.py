r"""The data of the paper's Figures 2-8: compliances along z at fixed angles.

Zhang and Wei (2014) plot, for the 3UPS-PU manipulator over
z = 0.2 ... 1.2 m at :math:`\theta_2 = 10°`, :math:`\theta_3 = 0`, the
compliance "in Z", "in θx", "in θy" and the compliance sum of each model.

What each model's columns are:

* TSM and DSM: the diagonal of C in passive coordinates, (z, theta2, theta3)
  = (``passive_pz``, ``passive_rx``, ``passive_ry``) [m/N, rad/(N·m), rad/(N·m)];
* KCM, ``kcm_axes="paper"`` (the default, the paper's own mapping): its
  "θx" is our ``LOCAL_WORLD_ALIGNED`` ``theta_y`` entry and its "θy" is our
  ``theta_x`` entry (Table 2 prints 0.1428 and 0.1461, our theta_y and
  theta_x at the paper's pose). "Z" is ``z``.
* KCM, ``kcm_axes="physical"``: "θx" is our ``theta_x`` and "θy" our
  ``theta_y``, the world-aligned rotations that the passive rates theta2 and
  theta3 produce. With k = 1/c, the TSM's theta2 compliance and this KCM
  theta_x compliance are then equal, as the KCM is :math:`J_s C J_s^T`.

The sums are traces: trace of the 3 × 3 C for TSM and DSM, trace of the
6 × 6 C for KCM (as in the paper, a sum of entries of mixed units).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K
from upspu_pin.stiffness.models import MODEL_NAMES, stiffness_models

#: The paper's z range [m], its number of samples, and the fixed angles [rad].
PAPER_Z = (0.2, 1.2)
PAPER_SAMPLES = 101
PAPER_THETA2 = math.radians(10.0)
PAPER_THETA3 = 0.0

#: The columns of every curve array: the paper's "Z", "θx", "θy".
COLUMNS = ("z", "theta_x", "theta_y")
#: The curves one can ask :meth:`PaperCurves.curve` for.
QUANTITIES = (*COLUMNS, "sum")
MODELS = tuple(m.upper() for m in MODEL_NAMES)

#: For each KCM mapping, the KCM entries (world-aligned labels) behind COLUMNS.
KCM_AXES = {"paper": ("z", "theta_y", "theta_x"), "physical": ("z", "theta_x", "theta_y")}


@dataclass(frozen=True)
class PaperCurves:
    """Compliance curves along z, one row per z sample.

    Attributes:
        robot_name: The robot's name.
        z: The z samples [m].
        theta2: The fixed ``passive_rx`` [rad].
        theta3: The fixed ``passive_ry`` [rad].
        k: Actuator stiffness of TSM and DSM [N/m].
        c: Actuator compliance of KCM [m/N].
        kcm_axes: ``"paper"`` or ``"physical"``: which KCM entries the KCM
            columns hold (see the module docstring).
        columns: The column labels, the paper's ("z", "theta_x", "theta_y").
        tsm: (N, 3) TSM diag(C) in passive coordinates (z, theta2, theta3)
            [m/N, rad/(N·m), rad/(N·m)].
        kcm: (N, 3) KCM diagonal entries ``KCM_AXES[kcm_axes]``
            (``LOCAL_WORLD_ALIGNED`` at the platform centre).
        dsm: (N, 3) DSM diag(C') in passive coordinates (z, theta2, theta3).
        tsm_sum: (N,) trace of the TSM C.
        kcm_sum: (N,) trace of the 6 × 6 KCM C.
        dsm_sum: (N,) trace of the DSM C'.
    """

    robot_name: str
    z: np.ndarray
    theta2: float
    theta3: float
    k: float
    c: float
    kcm_axes: str
    columns: tuple[str, ...]
    tsm: np.ndarray
    kcm: np.ndarray
    dsm: np.ndarray
    tsm_sum: np.ndarray
    kcm_sum: np.ndarray
    dsm_sum: np.ndarray

    def curve(self, model: str, quantity: str) -> np.ndarray:
        """One curve: ``model`` in ("TSM", "KCM", "DSM"), ``quantity`` in ``QUANTITIES``.

        Raises:
            UnknownNameError: An unknown model or quantity.
        """
        if not isinstance(model, str) or model not in MODELS:
            raise UnknownNameError("model", str(model), MODELS)
        if not isinstance(quantity, str) or quantity not in QUANTITIES:
            raise UnknownNameError("quantity", str(quantity), QUANTITIES)
        name = model.lower()
        if quantity == "sum":
            return np.asarray(getattr(self, f"{name}_sum"))
        return np.asarray(getattr(self, name))[:, COLUMNS.index(quantity)]

    def kcm_axes_entry(self, quantity: str) -> str:
        """The world-aligned KCM entry (for example ``"theta_y"``) behind column ``quantity``."""
        return KCM_AXES[self.kcm_axes][COLUMNS.index(quantity)]

    def at(self, z: float) -> dict[str, dict[str, float]]:
        """The values at the sample nearest ``z`` [m]: ``{model: {quantity: value}}``."""
        i = int(np.argmin(np.abs(self.z - z)))
        return {m: {q: float(self.curve(m, q)[i]) for q in QUANTITIES} for m in MODELS}


def paper_curves(
    robot: Robot,
    *,
    z: Sequence[float] | np.ndarray | None = None,
    theta2: float = PAPER_THETA2,
    theta3: float = PAPER_THETA3,
    k: float = DEFAULT_K,
    c: float = DEFAULT_C,
    kcm_axes: str = "paper",
) -> PaperCurves:
    """Compute the curves of Figures 2-8 on a robot with passive joints (z, theta2, theta3).

    Args:
        robot: A robot whose passive coordinates are (``passive_pz``,
            ``passive_rx``, ``passive_ry``), such as ``3ups_pu`` or ``4ups_pu``.
        z: The z samples [m]; default 101 samples over 0.2 ... 1.2 m.
        theta2: ``passive_rx`` [rad]; default 10°.
        theta3: ``passive_ry`` [rad]; default 0.
        k: Actuator stiffness of TSM and DSM [N/m].
        c: Actuator compliance of KCM [m/N].
        kcm_axes: ``"paper"`` (the paper's KCM axis mapping) or ``"physical"``.

    Raises:
        UnknownNameError: ``kcm_axes`` is not one of ``KCM_AXES``.
        ParameterError: The robot's passive coordinates are not (z, theta2, theta3).
        JointLimitError, UnreachablePoseError, SingularConfigurationError: A
            sample cannot be computed (no sample is skipped silently).
    """
    if not isinstance(kcm_axes, str) or kcm_axes not in KCM_AXES:
        raise UnknownNameError("KCM axis mapping", str(kcm_axes), tuple(KCM_AXES))
    expected = ("passive_pz", "passive_rx", "passive_ry")
    if tuple(robot.passive_joints) != expected:
        raise ParameterError("robot", robot.name, f"a robot with passive joints {expected}")
    zs = np.linspace(*PAPER_Z, PAPER_SAMPLES) if z is None else np.asarray(z, dtype=float)
    kcm_cols = [TWIST_AXES.index(a) for a in KCM_AXES[kcm_axes]]
    tsm, kcm, dsm = (np.empty((zs.size, 3)) for _ in range(3))
    sums = np.empty((zs.size, 3))
    for i, zi in enumerate(zs.tolist()):
        m = stiffness_models(robot, (zi, theta2, theta3), k=k, c=c)
        tsm[i], dsm[i] = np.diag(m.tsm.C), np.diag(m.dsm.C)
        kcm[i] = np.diag(m.kcm.C)[kcm_cols]
        sums[i] = (np.trace(m.tsm.C), np.trace(m.kcm.C), np.trace(m.dsm.C))
    return PaperCurves(
        robot_name=robot.name, z=zs, theta2=float(theta2), theta3=float(theta3),
        k=float(k), c=float(c), kcm_axes=kcm_axes, columns=COLUMNS,
        tsm=tsm, kcm=kcm, dsm=dsm,
        tsm_sum=sums[:, 0], kcm_sum=sums[:, 1], dsm_sum=sums[:, 2],
    )
