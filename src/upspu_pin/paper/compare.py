"""Compute section 4 of the paper with the package and compare with what it prints.

Each printed number has some decimals; a computed value *matches* when it
rounds to the printed digits. Where the paper lost a minus sign in print, the
computed value matches the printed magnitude and has the opposite sign: this
is reported as ``sign`` (a match of the printed digits, with the sign noted).

The paper's sums and differences (section 4.4 and Table 2) are computed from
its already rounded 4-decimal values; they are reproduced the same way, from
the package's values rounded to 4 decimals, and the exact value is shown too.
"""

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
        status: ``"match"``, ``"sign"`` (matches but for a minus sign lost
            in print) or ``"DIFFERS"``.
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


def _status(printed: float, computed: float, decimals: int) -> str:
    unit = 10.0**-decimals
    rounded = round(computed / unit)
    target = round(printed / unit)
    if rounded == target:
        return "match"
    if rounded == -target:
        return "sign"
    return "DIFFERS"


def _entry(section: str, label: str, printed: float, decimals: int, computed: float,
           note: str = "") -> Entry:
    return Entry(section, label, printed, decimals, float(computed),
                 _status(printed, computed, decimals), note)


def _matrix(section: str, name: str, printed: tuple[tuple[float, ...], ...], computed: np.ndarray,
            axes: tuple[str, ...], decimals: int) -> list[Entry]:
    return [
        _entry(section, f"{name}[{axes[i]}, {axes[j]}]", printed[i][j], decimals, computed[i, j])
        for i in range(len(axes)) for j in range(len(axes))
    ]


def _paper_sum(values: list[float]) -> float:
    """The paper's arithmetic: the sum of the values rounded to 4 decimals."""
    return sum(round(v, ref.DECIMALS) for v in values)


def reproduce_section4() -> list[Entry]:
    """Every number of section 4 and Table 2, computed and compared."""
    robot = load(ref.VARIANT)
    q = ref.POSE
    tsm = traditional_stiffness(robot, q, k=ref.K_ACTUATOR)
    kcm = kinetostatic_compliance(robot, q, c=ref.C_ACTUATOR, order="paper")
    dsm = dexterous_stiffness(robot, q, k=ref.K_ACTUATOR)
    joint_axes = ("z", "theta2", "theta3")
    d = ref.DECIMALS
    out: list[Entry] = []
    out += _matrix("4.1 TSM", "K", ref.TSM_K, tsm.K, joint_axes, ref.TSM_K_DECIMALS)
    out += _matrix("4.1 TSM", "C", ref.TSM_C, tsm.C, joint_axes, d)
    out += _matrix("4.2 KCM", "C", ref.KCM_C, kcm.C, kcm.axes, d)
    out += _matrix("4.3 DSM", "K'", ref.DSM_K, dsm.K, joint_axes, d)
    out += _matrix("4.3 DSM", "C'", ref.DSM_C, dsm.C, joint_axes, d)

    # Table 2: z, theta_x, theta_y. KCM's theta_x/theta_y rows are the paper's
    # printed KCM rows 1 and 2, which are (theta_y, theta_x) in the world frame.
    diag_tsm = list(np.diag(tsm.C))
    kcm_diag = dict(zip(kcm.axes, np.diag(kcm.C)))
    diag_kcm = [kcm_diag["z"], kcm_diag["theta_y"], kcm_diag["theta_x"]]
    diag_dsm = list(np.diag(dsm.C))
    kcm_sum_terms = [float(v) for v in np.diag(kcm.C)]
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
