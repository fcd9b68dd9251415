"""Springs of the passive leg in the directions it constrains (for the KSM, VJM and statics)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.chains import Chain
from upspu_pin.errors import ParameterError

#: Default lateral stiffness of the passive leg [N/m] (per virtual translation).
DEFAULT_LATERAL = 1e6
#: Default torsional stiffness of the passive leg [N·m/rad] (per virtual rotation).
DEFAULT_TORSION = 1e4


@dataclass(frozen=True)
class PassiveLegStiffness:
    """Stiffness of the passive leg in the directions it constrains.

    The defaults are round numbers, 1000 times (lateral) and 10 times
    (torsion, per radian against per metre) the paper's actuator stiffness
    k = 1000 N/m; :meth:`from_column` derives them from a solid round column
    instead.

    Attributes:
        lateral: Stiffness of each virtual translation [N/m].
        torsion: Stiffness of each virtual rotation [N·m/rad].
    """

    lateral: float = DEFAULT_LATERAL
    torsion: float = DEFAULT_TORSION

    def __post_init__(self) -> None:
        for name in ("lateral", "torsion"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < math.inf:
                raise ParameterError(
                    name, value,
                    "a finite stiffness > 0 (for a rigid passive leg give no passive stiffness: "
                    "passive=None, or leave out --passive-stiffness)",
                )

    @classmethod
    def from_column(
        cls, *, length: float, diameter: float, E: float = 210e9, G: float = 80.8e9
    ) -> PassiveLegStiffness:
        r"""A solid round cantilever column: :math:`3EI/L^3` laterally, :math:`GJ/L` in torsion.

        Args:
            length: Free length of the column [m] (for example the height z).
            diameter: Its diameter [m].
            E: Young's modulus [Pa] (steel: 210 GPa).
            G: Shear modulus [Pa] (steel: 80.8 GPa).
        """
        for name, value in (("length", length), ("diameter", diameter), ("E", E), ("G", G)):
            if not value > 0:
                raise ParameterError(name, value, "a number > 0")
        second_moment = math.pi * diameter**4 / 64
        return cls(lateral=3 * E * second_moment / length**3, torsion=G * 2 * second_moment / length)

    def as_dict(self) -> dict[str, float]:
        """The parameters, for JSON [N/m, N·m/rad]."""
        return {"lateral": self.lateral, "torsion": self.torsion}


def spring_stiffness(chain: Chain, passive: PassiveLegStiffness | None) -> np.ndarray:
    """Diagonal stiffness per chain coordinate: 0 for real ones, the springs for virtual ones."""
    k = np.zeros(chain.size)
    if passive is not None:
        for i, kind in zip(chain.virtual.tolist(), chain.virtual_kinds):
            k[i] = passive.lateral if kind == "lateral" else passive.torsion
    return k
