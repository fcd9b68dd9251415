r"""Telescopic links for the viewer: fixed-length nested stages that hold together over a stroke.

A leg of the family has a stroke of 0.15–1.45 m: its longest length is almost
ten times its shortest. Two fixed cylinders (a housing from the U and a rod
from the S) cannot draw it. For them to touch at the longest length, each
must be at least half of it (0.73 m), and then at the shortest length
(0.15 m) the housing would stick 0.58 m through the platform and the rod as
far through the base. So the viewer draws what such a stroke needs: a
multi-stage telescope, like a telescopic cylinder.

For a link whose length ``L`` runs over ``[lower, upper]``, with
``E = upper - lower`` and ``e = L - lower`` (the extension):

* ``h`` housing stages ``k = 0 .. h-1``, all of length
  :math:`s = lower - clearance`, stage ``k`` from :math:`k\,e/h` to
  :math:`k\,e/h + s` along the link, from its base end. Collapsed, they
  all end ``clearance`` short of the tip, so they never reach the platform.
* one rod of length ``lower``, from :math:`L - lower` to the tip ``L``.
  Collapsed, it reaches down to the base end, never below it.
* consecutive stages overlap by :math:`s - e/h` (the top housing stage and
  the rod too), least at full extension; ``h`` is the smallest count with
  :math:`s - E/h \ge` ``overlap``.

The stages nest: their radii shrink from the housing's to the rod's, so
each slides inside the one before. The first stage is the housing fixed at
the base end, the last the rod fixed at the tip; nothing ever leaves a gap
or pokes out of either end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from upspu_pin.errors import ParameterError


@dataclass(frozen=True)
class Telescope:
    """A telescopic link: nested stages of fixed lengths (see the module's layout).

    Attributes:
        lower: Shortest length of the link [m].
        upper: Longest length of the link [m].
        stage_length: Length of each housing stage [m].
        rod_length: Length of the rod, the last stage [m].
        housings: Number of housing stages ``h`` (>= 1).
        radii: Radius of each stage, housing first, rod last [m], (h + 1,).
        overlap: The least overlap of consecutive stages, at ``upper`` [m].
    """

    lower: float
    upper: float
    stage_length: float
    rod_length: float
    housings: int
    radii: tuple[float, ...]
    overlap: float

    @property
    def stages(self) -> int:
        """Number of stages, the rod included."""
        return self.housings + 1

    def spans(self, length: float) -> np.ndarray:
        """(stages, 2) start and end of each stage along the link [m], base end at 0.

        ``length`` is clipped to ``[lower, upper]`` (the pose's limits are
        checked elsewhere; the drawing never falls apart).
        """
        L = min(max(float(length), self.lower), self.upper)
        step = (L - self.lower) / self.housings
        starts = step * np.arange(self.housings)
        out = np.empty((self.stages, 2))
        out[:-1, 0], out[:-1, 1] = starts, starts + self.stage_length
        out[-1] = (L - self.rod_length, L)
        return out


def telescope(
    lower: float,
    upper: float,
    *,
    radius: float,
    rod_radius: float,
    clearance: float,
    overlap: float,
) -> Telescope:
    """The telescope with the fewest stages for lengths ``[lower, upper]``.

    Args:
        lower: Shortest length [m], > ``clearance + overlap``.
        upper: Longest length [m], >= ``lower``.
        radius: Radius of the housing (first stage) [m].
        rod_radius: Radius of the rod (last stage) [m].
        clearance: How far short of the tip the housing stages end when collapsed [m].
        overlap: The least overlap of consecutive stages [m], > 0.

    Raises:
        ParameterError: The lengths leave no room for a stage.
    """
    if not (overlap > 0 and clearance >= 0 and lower - clearance > overlap and upper >= lower):
        raise ParameterError(
            "telescope", (lower, upper),
            f"lengths with lower > clearance + overlap ({clearance + overlap:g} m) and upper >= lower",
        )
    s = lower - clearance
    housings = max(1, math.ceil((upper - lower) / (s - overlap) - 1e-12))
    radii = tuple(float(r) for r in np.linspace(radius, rod_radius, housings + 1))
    return Telescope(
        lower=float(lower), upper=float(upper), stage_length=s, rod_length=float(lower),
        housings=housings, radii=radii, overlap=s - (upper - lower) / housings,
    )
