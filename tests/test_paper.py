"""Section 4 of the paper, reproduced to the printed digits, signs included.

The sign rule: a printed entry whose sign is opposite to the package's value
must be listed in ``reference.OPPOSITE_SIGN``; every other sign must match.
The tests below plant sign errors (the whole angular part of A, and each entry
in turn) and check that the comparison refuses them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from independent_models import independent_pu_models
from upspu_pin.paper import reference as ref
from upspu_pin.paper.compare import (
    Entry,
    Section4Values,
    _status,
    compare_section4,
    compute_section4,
    reproduce_section4,
)

#: The KCM's printed row order in our world-aligned axis names, as indices
#: into (x, y, z, theta_x, theta_y, theta_z).
PAPER_ROWS = ("theta_y", "theta_x", "theta_z", "x", "y", "z")
_WORLD = ("x", "y", "z", "theta_x", "theta_y", "theta_z")


def paper_models(*, flip_angular_A: bool = False) -> Section4Values:
    """Section 4 from the paper's equations, from scratch (``tests/independent_models.py``)."""
    m = independent_pu_models((0.66, math.radians(10.0), 0.0), flip_angular_A=flip_angular_A)
    perm = [_WORLD.index(a) for a in PAPER_ROWS]
    return Section4Values(m["tsm_K"], m["tsm_C"], m["kcm_C"][np.ix_(perm, perm)], PAPER_ROWS,
                          m["dsm_K"], m["dsm_C"])


def _failures(entries: list[Entry]) -> list[str]:
    return [f"{e.section} {e.label}" for e in entries if not e.ok]


def test_every_printed_number_is_reproduced() -> None:
    entries = reproduce_section4()
    assert len(entries) == 90
    assert _failures(entries) == []
    assert sum(e.status == "sign" for e in entries) == len(ref.OPPOSITE_SIGN) == 18


def test_the_independent_equations_give_the_packages_values() -> None:
    """The from-scratch equations used below agree with the package (so a planted bug is the only change)."""
    mine, package = paper_models(), compute_section4()
    assert package.kcm_axes == PAPER_ROWS
    for field in ("tsm_K", "tsm_C", "kcm_C", "dsm_K", "dsm_C"):
        a, b = getattr(mine, field), getattr(package, field)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max(), err_msg=field)
    assert _failures(compare_section4(mine)) == []


def test_a_flipped_angular_part_of_A_is_caught() -> None:
    """Issue 9's planted bug: -(Q r_i) x d_i. Only signs change, so a sign-blind check passes it."""
    entries = compare_section4(paper_models(flip_angular_A=True))
    bad = _failures(entries)
    assert "4.1 TSM K[z, theta2]" in bad and "4.3 DSM K'[z, theta2]" in bad
    # the planted bug changes no magnitude: every failure is a sign
    for e in entries:
        if not e.ok:
            assert round(abs(e.computed), e.decimals) == pytest.approx(abs(e.printed), abs=1e-12)


def _entry_names() -> list[tuple[str, str]]:
    return [(e.section, e.label) for e in reproduce_section4()
            if e.section in ("4.1 TSM", "4.2 KCM", "4.3 DSM")]


_MATRICES = {("4.1 TSM", "K"): "tsm_K", ("4.1 TSM", "C"): "tsm_C", ("4.2 KCM", "C"): "kcm_C",
             ("4.3 DSM", "K'"): "dsm_K", ("4.3 DSM", "C'"): "dsm_C"}


def _negate(values: Section4Values, section: str, label: str) -> Section4Values:
    """``values`` with one matrix entry (and its transpose) negated."""
    name, inner = label[: label.index("[")], label[label.index("[") + 1 : -1]
    row, col = inner.split(", ")
    field = _MATRICES[section, name]
    axes = values.kcm_axes if field == "kcm_C" else ("z", "theta2", "theta3")
    M = getattr(values, field).copy()
    i, j = axes.index(row), axes.index(col)
    M[i, j] = -M[i, j]
    if i != j:
        M[j, i] = -M[j, i]
    return dataclasses.replace(values, **{field: M})


@pytest.mark.parametrize(("section", "label"), _entry_names())
def test_a_sign_error_on_any_entry_is_caught(section: str, label: str) -> None:
    """Negate one computed entry (and its mirror): the check fails there, unless the paper prints 0."""
    entry = next(e for e in reproduce_section4() if (e.section, e.label) == (section, label))
    entries = compare_section4(_negate(compute_section4(), section, label))
    flagged = {f"{e.section} {e.label}" for e in entries if not e.ok}
    if round(entry.printed / 10.0**-entry.decimals) == 0:
        assert flagged == set()  # a printed 0 has no sign to check
    else:
        assert f"{section} {label}" in flagged


def test_every_listed_entry_really_has_the_opposite_sign_in_print() -> None:
    """Checked without ``_status``: printed non-zero, same digits, opposite sign.

    So the list cannot grow silently.
    """
    entries = {(e.section, e.label): e for e in reproduce_section4()}
    assert set(entries) >= ref.OPPOSITE_SIGN
    for key in sorted(ref.OPPOSITE_SIGN):
        e = entries[key]
        assert e.printed != 0, key
        assert math.copysign(1.0, e.printed) == -math.copysign(1.0, e.computed), key
        assert round(abs(e.computed), e.decimals) == pytest.approx(abs(e.printed), abs=1e-12), key
    # every off-diagonal pair is listed both ways, and no diagonal entry is
    for section, label in ref.OPPOSITE_SIGN:
        name, inner = label[: label.index("[")], label[label.index("[") + 1 : -1]
        row, col = inner.split(", ")
        assert row != col
        assert (section, f"{name}[{col}, {row}]") in ref.OPPOSITE_SIGN


def test_reversing_theta3_reproduces_tsm_and_dsm_sign_for_sign() -> None:
    """The TSM and DSM entries of the list are exactly the theta3 couplings.

    The paper's theta3 turns the other way.
    """
    values = compute_section4()
    S = np.diag([1.0, 1.0, -1.0])
    printed = {"tsm_K": (ref.TSM_K, ref.TSM_K_DECIMALS), "tsm_C": (ref.TSM_C, ref.DECIMALS),
               "dsm_K": (ref.DSM_K, ref.DECIMALS), "dsm_C": (ref.DSM_C, ref.DECIMALS)}
    for field, (table, decimals) in printed.items():
        reversed_theta3 = S @ getattr(values, field) @ S
        np.testing.assert_array_equal(np.round(reversed_theta3, decimals) + 0.0,
                                      np.array(table) + 0.0, err_msg=field)
    axes = ("z", "theta2", "theta3")
    expected = {(section, f"{name}[{a}, {b}]")
                for (section, name) in _MATRICES if section != "4.2 KCM"
                for a in axes for b in axes if a != b and "theta3" in (a, b)}
    listed = {key for key in ref.OPPOSITE_SIGN if key[0] != "4.2 KCM"}
    assert listed == expected
    assert {key for key in ref.OPPOSITE_SIGN if key[0] == "4.2 KCM"} == {
        ("4.2 KCM", "C[theta_y, z]"), ("4.2 KCM", "C[z, theta_y]")}


def test_status_rounds_to_the_printed_digits_and_checks_the_sign() -> None:
    assert _status(0.1461, 0.14613, 4) == "match"
    assert _status(0.1461, 0.14625, 4) == "DIFFERS"
    assert _status(0.0002, -0.000192, 4) == "DIFFERS"  # not listed: the sign must match
    assert _status(0.0002, -0.000192, 4, opposite=True) == "sign"
    assert _status(0.0002, 0.000192, 4, opposite=True) == "DIFFERS"  # listed, but the sign agrees
    assert _status(0.0, -0.00003, 4) == "match"
    assert _status(0.0, -0.00003, 4, opposite=True) == "DIFFERS"


@pytest.mark.parametrize("model", list(ref.TABLE2))
def test_table2_rows_are_all_checked(model: str) -> None:
    labels = [e.label for e in reproduce_section4() if e.section == "Table 2"]
    assert sum(label.startswith(model) for label in labels) == 4
