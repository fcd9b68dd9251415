"""The registry of named variants: data, one frozen dataclass per variant."""

from __future__ import annotations

from dataclasses import dataclass

from upspu_pin.description.parameters import DesignParameters
from upspu_pin.errors import UnknownNameError


@dataclass(frozen=True)
class Variant:
    """A named member of the family, shipped as a URDF in ``models/urdf/``.

    Attributes:
        name: The registered name, also the URDF's file stem.
        description: One line for people.
        params: The generator parameters it is built from.
        home: A regular pose in passive coordinates [m, rad], in passive joint order.
    """

    name: str
    description: str
    params: DesignParameters
    home: tuple[float, ...]

    @property
    def urdf_filename(self) -> str:
        """The file name of the shipped URDF."""
        return f"{self.name}.urdf"


_THETA = 0.17453292519943295  # 10 degrees, the paper's theta2 [rad]

# Evenly spaced points make the PS, PPPU and PPPS variants (near-)singular:
# their leg lines are images of one line under rotations about z. Paired
# points, as on a Gough-Stewart platform, keep J_rigid well conditioned: the
# condition number at the home pose is about 93 (4ups_ps), 59 (5ups_pppu) and
# 94 (6ups_ppps), against 8000 and 1019 evenly spaced; 6ups_ppps evenly spaced
# is singular at every pose.
_PAIRED: dict[str, float] = {
    "base_angle": 30.0, "base_stagger": -40.0, "platform_angle": 0.0, "platform_stagger": 40.0,
}

#: The variants that ship with the package, by name: what :func:`~upspu_pin.description.load.load` takes.
VARIANTS: dict[str, Variant] = {
    v.name: v
    for v in (
        Variant(
            "3ups_pu",
            "The paper's 3UPS-PU manipulator (Zhang and Wei, 2014): z, theta2, theta3.",
            DesignParameters(m=3, passive="PU"),
            (0.66, _THETA, 0.0),
        ),
        Variant(
            "4ups_pu",
            "Four UPS legs on a PU passive leg: three DOF, one redundant actuator.",
            DesignParameters(m=4, passive="PU"),
            (0.66, _THETA, 0.0),
        ),
        Variant(
            "4ups_ps",
            "Four UPS legs on a PS passive leg: z and three rotations.",
            DesignParameters(m=4, passive="PS", **_PAIRED),
            (0.66, _THETA, 0.0, 0.0),
        ),
        Variant(
            "5ups_pppu",
            "Five UPS legs on a PPPU passive leg: x, y, z and two rotations.",
            DesignParameters(m=5, passive="PPPU", **_PAIRED),
            (0.0, 0.0, 0.66, _THETA, 0.0),
        ),
        Variant(
            "6ups_ppps",
            "Six UPS legs on a PPPS passive leg: a Gough-Stewart platform with a passive six-DOF leg.",
            DesignParameters(m=6, passive="PPPS", **_PAIRED),
            (0.0, 0.0, 0.66, _THETA, 0.0, 0.0),
        ),
    )
}


def get_variant(name: str) -> Variant:
    """Look a variant up by name.

    Raises:
        UnknownNameError: ``name`` is not registered; the error lists the names.
    """
    try:
        return VARIANTS[name]
    except KeyError:
        raise UnknownNameError("variant", name, tuple(VARIANTS)) from None
