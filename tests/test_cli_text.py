"""The text output of ``stiffness`` and ``statics``: every model asked for, aligned, the JSON's content."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.cli import main
from upspu_pin.cli.text import table

Q = ["0.66", "10deg", "0"]
MODELS_ARGV = ["stiffness", "3ups_pu", "--q", *Q, "--models", "ksm,cct,vjm", "--force", "0", "0", "-100"]


def parse_tables(text: str) -> dict[str, tuple[list[str], list[str], np.ndarray]]:
    """``name:`` followed by indented lines -> (column labels, row labels, values)."""
    out: dict[str, tuple[list[str], list[str], np.ndarray]] = {}
    lines = text.splitlines()
    i = 0
    while i < len(lines):
        match = re.fullmatch(r"(\S+):", lines[i])
        if match and i + 1 < len(lines) and lines[i + 1].startswith("  "):
            block = []
            i += 1
            while i < len(lines) and lines[i].startswith("  "):
                block.append(lines[i])
                i += 1
            header, rows = block[0].split(), block[1:]
            labels, values = [], []
            for row in rows:
                tokens = row.split()
                if len(tokens) == len(header) + 1:
                    labels.append(tokens[0])
                    tokens = tokens[1:]
                assert len(tokens) == len(header), (match.group(1), row)
                values.append([float(t) for t in tokens])
            out[match.group(1)] = (header, labels, np.array(values))
        else:
            i += 1
    return out


def right_edges(line: str) -> list[int]:
    return [m.end() for m in re.finditer(r"\S+", line)]


def test_table_aligns_any_signs_and_magnitudes() -> None:
    rows = [[0.000348371, -2.9532e-05, -0.000191953], [-2.9532e-05, 0.14613, 1e300], [-1e-300, 0.0, -7.0]]
    lines = table(rows, row_labels=["passive_pz", "rx", "ry"], col_labels=["a", "b", "c"])
    assert "-2.9532e-05-" not in "".join(lines)
    edges = [right_edges(line) for line in lines]
    assert all(e[-3:] == edges[0][-3:] for e in edges), lines  # right-aligned columns
    for line in lines[1:]:
        cells = line.split()
        assert len(cells) == 4 and all(float(c) == float(c) for c in cells[1:])
        assert re.search(r"\S {2,}\S", line) and not re.search(r"\d-", line)


def test_stiffness_text_shows_every_model_asked_for(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(MODELS_ARGV) == 0
    text = capsys.readouterr().out
    for section in ("[tsm]", "[kcm]", "[dsm]", "[ksm]", "[cct]", "[vjm]"):
        assert section in text
    tables = parse_tables(text)
    robot, q = up.load("3ups_pu"), (0.66, math.radians(10), 0.0)
    refs = {
        "ksm.C": up.kinetostatic_stiffness(robot, q).C,
        "cct.K": up.congruence_stiffness(robot, q, force=(0, 0, -100)).K,
        "vjm.C": up.virtual_joint_stiffness(robot, q).C,
        "tsm.C": up.stiffness_models(robot, q).tsm.C,
    }
    for key, ref in refs.items():
        _, _, got = tables[key]
        np.testing.assert_allclose(got, ref, rtol=5e-6, atol=5e-6 * np.abs(ref).max(), err_msg=key)
    assert main(MODELS_ARGV[:-6]) == 0  # without --models: the paper's three only
    plain = capsys.readouterr().out
    assert "[tsm]" in plain and "[ksm]" not in plain and "[vjm]" not in plain


@pytest.mark.parametrize("argv", [
    MODELS_ARGV,
    ["stiffness", "5ups_pppu", "--q", "0.01", "-0.02", "0.7", "-12deg", "3deg", "--k", "900", "1e4",
     "1100", "1000", "1e3"],
    ["statics", "3ups_pu", "--q", *Q, "--force", "0", "0", "-100", "--k", "1000", "1200", "900"],
    ["statics", "4ups_ps", "--q", "0.66", "10deg", "0", "0", "--force", "1", "0", "-5",
     "--passive-stiffness", "lateral=1e5"],
])
def test_text_is_the_json_aligned(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main([*argv, "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    text = capsys.readouterr().out
    tables = parse_tables(text)
    lines = text.splitlines()

    def walk(node: dict, path: str) -> None:
        for key, value in node.items():
            name = f"{path}{key}"
            if isinstance(value, dict):
                if all(not isinstance(v, (dict, list)) for v in value.values()):
                    assert any(line.startswith(f"{name}: ") for line in lines), name
                else:
                    walk(value, f"{name}.")
            elif isinstance(value, list) and value and not isinstance(value[0], str):
                _, _, got = tables[name]
                ref = np.atleast_2d(np.asarray(value, dtype=float))
                assert got.shape == ref.shape, name
                np.testing.assert_allclose(got, ref, rtol=5e-6, atol=0, err_msg=name)
            elif isinstance(value, (int, float, str)) and not isinstance(value, bool):
                assert any(line.startswith(f"{name}: ") for line in lines), name

    walk(payload, "")
    assert f"model: {payload['model']}" in lines
    assert any(line.startswith("params: m=") for line in lines)
    blocks: list[list[str]] = []
    for line in lines:  # every table: its columns end at the same place on every line
        if line.startswith("  "):
            blocks[-1].append(line)
        else:
            blocks.append([])
    for block in (b for b in blocks if b):
        edges = [right_edges(line) for line in block]
        header = edges[0]
        assert all(len(e) in (len(header), len(header) + 1) and e[-len(header):] == header
                   for e in edges), block
