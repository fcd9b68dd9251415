"""Compute section 4 of the paper with the package and compare with what it prints.

Each printed number has some decimals; a computed value *matches* when it
rounds to the printed digits, sign included. The paper prints some entries
with the sign opposite to the package's value; they are listed, as data, in
:data:`upspu_pin.paper.reference.OPPOSITE_SIGN` (the TSM's and DSM's theta3
couplings: the paper's theta3 turns the other way; and one KCM pair). At a
listed entry the computed value must round to the printed digits with the
opposite sign (status ``sign``); anywhere else it must match exactly. A
printed 0 has no sign.

The paper's sums and differences (section 4.4 and Table 2) are computed from
its already rounded 4-decimal values; they are reproduced the same way, from
the package's values rounded to 4 decimals, and the exact value is shown too.
"""

# The matrix names (tsm_K, kcm_C, ...) follow the paper's K and C.
# ruff: noqa: N815

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from upspu_pin.description.load import load
from upspu_pin.paper import reference as ref
from upspu_pin.stiffness.dsm import dexterous_stiffness
from upspu_pin.stiffness.kcm import kinetostatic_compliance
from upspu_pin.stiffness.tsm import traditional_stiffness


@dataclass(frozen=True)
class Entry:
    """One printed number beside the computed one.

    Attributes:
        section: Where it is printed, for example ``"4.1 TSM K"``.
        label: Which entry, for example ``"K[z, theta2]"``.
        printed: The value as printed.
        decimals: How many decimals it is printed with.
        computed: The package's value (exact, not rounded).
        status: ``"match"``, ``"sign"`` (the printed digits with the
            opposite sign, at an entry of ``reference.OPPOSITE_SIGN``) or
            ``"DIFFERS"``.
        note: How the computed value was obtained, where not direct.
    """

    section: str
    label: str
    printed: float
    decimals: int
    computed: float
    status: str
    note: str = ""

    @property
    def ok(self) -> bool:
        """Whether the printed digits are reproduced."""
        return self.status in ("match", "sign")


def _status(printed: float, computed: float, decimals: int, *, opposite: bool = False) -> str:
    """Compare ``computed`` with the printed digits.

    Args:
        printed: The printed value.
        computed: The package's value.
        decimals: Printed decimals.
        opposite: The entry is listed in ``reference.OPPOSITE_SIGN``: the
            printed sign is expected to be the opposite of the computed one.

    Returns:
        ``"match"`` (same digits and sign, or a printed 0 that the value
        rounds to), ``"sign"`` (a listed entry: same digits, opposite sign) or
        ``"DIFFERS"`` (anything else, including a listed entry whose sign agrees).
    """
    unit = 10.0**-decimals
    rounded = round(computed / unit)
    target = round(printed / unit)
    if target == 0:
        return "match" if rounded == 0 and not opposite else "DIFFERS"
    if opposite:
        return "sign" if rounded == -target else "DIFFERS"
    return "match" if rounded == target else "DIFFERS"


def _entry(section: str, label: str, printed: float, decimals: int, computed: float,
           note: str = "") -> Entry:
    opposite = (section, label) in ref.OPPOSITE_SIGN
    return Entry(section, label, printed, decimals, float(computed),
                 _status(printed, computed, decimals, opposite=opposite), note)


def _matrix(section: str, name: str, printed: tuple[tuple[float, ...], ...], computed: np.ndarray,
            axes: tuple[str, ...], decimals: int) -> list[Entry]:
    return [
        _entry(section, f"{name}[{axes[i]}, {axes[j]}]", printed[i][j], decimals, computed[i, j])
        for i in range(len(axes)) for j in range(len(axes))
    ]


def _paper_sum(values: list[float]) -> float:
    """The paper's arithmetic: the sum of the values rounded to 4 decimals."""
    return sum(round(v, ref.DECIMALS) for v in values)


@dataclass(frozen=True)
class Section4Values:
    """The package's matrices at the paper's pose, before comparison.

    Attributes:
        tsm_K: (3, 3) TSM stiffness, axes (z, theta2, theta3).
        tsm_C: (3, 3) its inverse.
        kcm_C: (6, 6) KCM compliance in the paper's row order, rows ``kcm_axes``.
        kcm_axes: The KCM's rows, our world-aligned axis names.
        dsm_K: (3, 3) DSM stiffness K'.
        dsm_C: (3, 3) its inverse C'.
    """

    tsm_K: np.ndarray
    tsm_C: np.ndarray
    kcm_C: np.ndarray
    kcm_axes: tuple[str, ...]
    dsm_K: np.ndarray
    dsm_C: np.ndarray


def compute_section4() -> Section4Values:
    """The package's TSM, KCM (paper order) and DSM at the paper's pose and actuators."""
    robot = load(ref.VARIANT)
    q = ref.POSE
    tsm = traditional_stiffness(robot, q, k=ref.K_ACTUATOR)
    kcm = kinetostatic_compliance(robot, q, c=ref.C_ACTUATOR, order="paper")
    dsm = dexterous_stiffness(robot, q, k=ref.K_ACTUATOR)
    return Section4Values(tsm.K, tsm.C, kcm.C, kcm.axes, dsm.K, dsm.C)


def reproduce_section4() -> list[Entry]:
    """Every number of section 4 and Table 2, computed and compared."""
    return compare_section4(compute_section4())


def compare_section4(values: Section4Values) -> list[Entry]:
    """Every number of section 4 and Table 2, compared with ``values``."""
    tsm_K, tsm_C, dsm_K, dsm_C = values.tsm_K, values.tsm_C, values.dsm_K, values.dsm_C
    kcm_C, kcm_axes = values.kcm_C, values.kcm_axes
    joint_axes = ("z", "theta2", "theta3")
    d = ref.DECIMALS
    out: list[Entry] = []
    out += _matrix("4.1 TSM", "K", ref.TSM_K, tsm_K, joint_axes, ref.TSM_K_DECIMALS)
    out += _matrix("4.1 TSM", "C", ref.TSM_C, tsm_C, joint_axes, d)
    out += _matrix("4.2 KCM", "C", ref.KCM_C, kcm_C, kcm_axes, d)
    out += _matrix("4.3 DSM", "K'", ref.DSM_K, dsm_K, joint_axes, d)
    out += _matrix("4.3 DSM", "C'", ref.DSM_C, dsm_C, joint_axes, d)

    # Table 2: z, theta_x, theta_y. KCM's theta_x/theta_y rows are the paper's
    # printed KCM rows 1 and 2, which are (theta_y, theta_x) in the world frame.
    diag_tsm = list(np.diag(tsm_C))
    kcm_diag = dict(zip(kcm_axes, np.diag(kcm_C)))
    diag_kcm = [kcm_diag["z"], kcm_diag["theta_y"], kcm_diag["theta_x"]]
    diag_dsm = list(np.diag(dsm_C))
    kcm_sum_terms = [float(v) for v in np.diag(kcm_C)]
    columns = {"TSM": (diag_tsm, diag_tsm), "KCM": (diag_kcm, kcm_sum_terms),
               "DSM": (diag_dsm, diag_dsm)}
    for model, (diag, terms) in columns.items():
        printed = ref.TABLE2[model]
        notes = ("", "", "") if model != "KCM" else (
            "", "the paper's KCM theta_x is the world theta_y row",
            "the paper's KCM theta_y is the world theta_x row")
        for row, value, p, note in zip(ref.TABLE2_ROWS[:3], diag, printed[:3], notes):
            out.append(_entry("Table 2", f"{model}: {row}", p, d, value, note))
        exact = float(sum(terms))
        out.append(_entry("Table 2", f"{model}: {ref.TABLE2_ROWS[3]}", printed[3], d,
                          _paper_sum(terms),
                          f"sum of the 4-decimal values, as the paper adds them; exact {exact:.6f}"))
    def r4(v: float) -> float:  # the paper's 4-decimal values
        return round(float(v), d)

    diffs = [
        r4(diag_tsm[1]) - r4(diag_kcm[1]),
        r4(diag_tsm[2]) - r4(diag_kcm[2]),
        r4(diag_dsm[0]) - r4(diag_tsm[0]),
        r4(diag_dsm[1]) - r4(diag_tsm[1]),
        r4(diag_dsm[2]) - r4(diag_tsm[2]),
        _paper_sum(diag_dsm) - _paper_sum(diag_tsm),
    ]
    for (label, shown), value in zip(ref.DIFFERENCES, diffs):
        out.append(_entry("4.4", label, shown, d, value,
                          "difference of the 4-decimal values, as the paper takes it"))
    return out
