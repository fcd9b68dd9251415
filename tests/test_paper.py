"""Section 4 of the paper, reproduced to the printed digits."""

from __future__ import annotations

import pytest

from upspu_pin.paper import reference as ref
from upspu_pin.paper.compare import _status, reproduce_section4


def test_every_printed_number_is_reproduced() -> None:
    entries = reproduce_section4()
    assert len(entries) == 90
    assert [e for e in entries if not e.ok] == []


def test_only_off_diagonal_entries_lost_their_sign() -> None:
    """The minus signs the paper lost are all off-diagonal; no diagonal entry is a 'sign'."""
    for e in reproduce_section4():
        if e.status == "sign":
            row, col = e.label[e.label.index("[") + 1 : -1].split(", ")
            assert row != col


def test_status_rounds_to_the_printed_digits() -> None:
    assert _status(0.1461, 0.14613, 4) == "match"
    assert _status(0.0002, -0.000192, 4) == "sign"
    assert _status(0.1461, 0.14625, 4) == "DIFFERS"
    assert _status(0.0, -0.00003, 4) == "match"


@pytest.mark.parametrize("model", list(ref.TABLE2))
def test_table2_rows_are_all_checked(model: str) -> None:
    labels = [e.label for e in reproduce_section4() if e.section == "Table 2"]
    assert sum(label.startswith(model) for label in labels) == 4
