"""Untrusted URDF and xacro: entities are refused before any other parser sees the text.

Routes: a URDF path, a xacro path (and every file it includes), a variant
name (the packaged URDF, or the packaged xacro when parameters are given).
Parameters are data: code in a parameter is refused and nothing is run.
"""

from __future__ import annotations

import time
import xml.dom.minidom
from pathlib import Path

import pinocchio
import pytest

import upspu_pin as up
import upspu_pin.description.convention as convention
import upspu_pin.description.generate as generate
from hostile_inputs import BILLION_LAUGHS, CODE, XACRO_NS, external_entity
from upspu_pin.cli import main


@pytest.fixture()
def folder(tmp_path: Path) -> Path:
    (tmp_path / "secret.txt").write_text("TOP-SECRET")
    (tmp_path / "laughs.urdf").write_text(BILLION_LAUGHS)
    (tmp_path / "laughs.xacro").write_text(BILLION_LAUGHS)
    (tmp_path / "external.urdf").write_text(external_entity(tmp_path / "secret.txt"))
    (tmp_path / "external.xacro").write_text(external_entity(tmp_path / "secret.txt"))
    (tmp_path / "includes_external.xacro").write_text(
        f'<?xml version="1.0"?>\n<robot name="inc" {XACRO_NS}>'
        '<xacro:include filename="external.xacro"/></robot>\n')
    (tmp_path / "includes_laughs.xacro").write_text(
        f'<?xml version="1.0"?>\n<robot name="inc" {XACRO_NS}>'
        '<xacro:include filename="laughs.xacro"/></robot>\n')
    (tmp_path / "args.xacro").write_text(
        f'<?xml version="1.0"?>\n<robot name="args" {XACRO_NS}>'
        '<xacro:arg name="rb" default="0.1"/><link name="l_$(arg rb)"/></robot>\n')
    return tmp_path


@pytest.fixture()
def parsers(monkeypatch: pytest.MonkeyPatch) -> list[tuple[str, str]]:
    """Record, in order, every defusedxml check, minidom parse and Pinocchio URDF parse."""
    calls: list[tuple[str, str]] = []
    check, parse, parse_string = generate.parse_xml, xml.dom.minidom.parse, xml.dom.minidom.parseString
    build = pinocchio.buildModelFromXML

    def spy_check(text: str | bytes, *, source: str) -> object:
        calls.append(("defusedxml", Path(source).name))
        return check(text, source=source)

    def spy_parse(file: object, *args: object, **kwargs: object) -> object:
        calls.append(("minidom", "<stream>" if hasattr(file, "read") else Path(str(file)).name))
        return parse(file, *args, **kwargs)

    def spy_parse_string(text: object, *args: object, **kwargs: object) -> object:
        calls.append(("minidom", "<string>"))
        return parse_string(text, *args, **kwargs)

    def spy_build(text: str, *args: object) -> object:
        calls.append(("pinocchio", ""))
        return build(text, *args)

    monkeypatch.setattr(generate, "parse_xml", spy_check)
    monkeypatch.setattr(convention, "parse_xml", spy_check)
    monkeypatch.setattr(xml.dom.minidom, "parse", spy_parse)
    monkeypatch.setattr(xml.dom.minidom, "parseString", spy_parse_string)
    monkeypatch.setattr(pinocchio, "buildModelFromXML", spy_build)
    return calls


# ---------------------------------------------------------------- URDF route


@pytest.mark.parametrize("name", ["laughs.urdf", "external.urdf"])
def test_urdf_with_entities_is_refused_before_pinocchio(
    folder: Path, name: str, parsers: list[tuple[str, str]]
) -> None:
    start = time.perf_counter()
    with pytest.raises(up.ModelFileError, match=r"declares .*entit") as info:
        up.load(folder / name)
    assert time.perf_counter() - start < 1.0  # nothing was expanded
    assert "TOP-SECRET" not in str(info.value)
    assert ("pinocchio", "") not in parsers


def test_external_dtd_is_not_fetched(folder: Path) -> None:
    """A DOCTYPE naming an external DTD is allowed, but the DTD is never read."""
    (folder / "defs.dtd").write_text('<!ENTITY linkname "from_the_dtd">')
    (folder / "dtd.urdf").write_text(
        f'<?xml version="1.0"?>\n<!DOCTYPE robot SYSTEM "file://{folder}/defs.dtd">\n'
        '<robot name="x"><link name="&linkname;"/></robot>\n')
    root = convention.parse_xml((folder / "dtd.urdf").read_text(), source="dtd.urdf")
    assert root.find("link").get("name") == ""  # the entity was skipped, not looked up


def test_a_good_urdf_is_parsed_by_defusedxml_first(tmp_path: Path, parsers: list[tuple[str, str]]) -> None:
    path = tmp_path / "paper.urdf"
    up.generate_urdf(up.VARIANTS["3ups_pu"].params, out=path)
    parsers.clear()
    up.load(path)
    assert parsers == [("defusedxml", "paper.urdf"), ("pinocchio", "")]


def test_a_variant_name_is_parsed_by_defusedxml_first(parsers: list[tuple[str, str]]) -> None:
    up.load("3ups_pu")
    assert parsers == [("defusedxml", "3ups_pu"), ("pinocchio", "")]


# ---------------------------------------------------------------- xacro route


@pytest.mark.parametrize(
    ("name", "culprit"),
    [("laughs.xacro", "laughs.xacro"), ("external.xacro", "external.xacro"),
     ("includes_laughs.xacro", "laughs.xacro"), ("includes_external.xacro", "external.xacro")],
)
def test_xacro_with_entities_is_refused_before_xacro_parses_it(
    folder: Path, name: str, culprit: str, parsers: list[tuple[str, str]]
) -> None:
    with pytest.raises(up.ModelFileError, match=r"declares .*entit") as info:
        up.load(folder / name)
    assert Path(info.value.path).name == culprit
    assert "TOP-SECRET" not in str(info.value)
    # Each file xacro parsed was checked just before; the culprit was checked and never parsed.
    assert parsers[-1] == ("defusedxml", culprit)
    for i, (kind, _) in enumerate(parsers):
        if kind == "minidom":
            assert parsers[i - 1][0] == "defusedxml"
    assert [k for k, _ in parsers].count("minidom") == [k for k, _ in parsers].count("defusedxml") - 1
    assert ("pinocchio", "") not in parsers


def test_every_packaged_xacro_file_is_checked_before_xacro_reads_it(
    parsers: list[tuple[str, str]]
) -> None:
    """The variant route with parameters runs the packaged xacro through the same guard."""
    up.load("3ups_pu", rb=0.2)
    checked = [name for kind, name in parsers if kind == "defusedxml"]
    assert checked[0] == "upspu.urdf.xacro" and len(checked) >= 3  # it has includes
    streams = [i for i, (kind, name) in enumerate(parsers) if kind == "minidom" and name == "<stream>"]
    assert len(streams) == len(checked) - 1  # every xacro file; the last check is the URDF's
    for i in streams:
        assert parsers[i - 1][0] == "defusedxml", parsers
    assert parsers[-2:] == [("defusedxml", "3ups_pu with {'rb': 0.2}"), ("pinocchio", "")]


def test_the_guard_is_removed_after_each_run(folder: Path) -> None:
    import xacro

    original = xacro.parse
    with pytest.raises(up.ModelFileError):
        up.load(folder / "laughs.xacro")
    assert xacro.parse is original
    generate.process_xacro(folder / "args.xacro", {"rb": "0.2"})
    assert xacro.parse is original


# ---------------------------------------------------------------- parameters are data


def test_code_in_a_variant_parameter_is_refused_and_not_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import xacro

    target = tmp_path / "pwned"
    ran: list[object] = []
    monkeypatch.setattr(xacro, "process_file", lambda *a, **k: ran.append(a))
    with pytest.raises(up.ParameterError) as info:
        up.load("3ups_pu", rb=CODE.format(target))
    assert info.value.name == "rb"
    with pytest.raises(up.ParameterError):
        up.generate_urdf({"rp": CODE.format(target)})
    for argv in (["urdf", "--param", "rb=" + CODE.format(target)],
                 ["stiffness", "3ups_pu", "--param", "rb=" + CODE.format(target), "--q", "0.66", "0", "0"]):
        assert main(argv) == 2
        assert "parameter rb=" in capsys.readouterr().err
    assert ran == [] and not target.exists()


@pytest.mark.parametrize("value", [CODE, "__class__", "a b", "1;2", "${1+1}", "$(env HOME)", ""])
def test_code_in_a_xacro_argument_is_refused_and_not_run(
    folder: Path, value: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import xacro

    target = folder / "pwned"
    ran: list[object] = []
    monkeypatch.setattr(xacro, "process_file", lambda *a, **k: ran.append(a))
    with pytest.raises(up.ParameterError) as info:
        up.load(folder / "args.xacro", rb=value.replace("{}", str(target)))
    assert info.value.name == "rb"
    argv = ["stiffness", str(folder / "args.xacro"), "--param", "rb=" + value.replace("{}", str(target)),
            "--q", "0.66", "0", "0"]
    assert main(argv) == 2
    assert capsys.readouterr().err.count("\n") == 1
    assert ran == [] and not target.exists()


def test_plain_xacro_arguments_still_work(folder: Path) -> None:
    text = generate.process_xacro(folder / "args.xacro", {"rb": "0.25"})
    assert 'name="l_0.25"' in text
    # An identifier is no longer passed: xacro would evaluate it inside ${...} (issue 11.12).
    with pytest.raises(up.ParameterError, match="plain decimal"):
        generate.process_xacro(folder / "args.xacro", {"rb": "wide_base"})
