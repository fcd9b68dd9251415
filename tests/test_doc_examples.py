"""Every Python and shell code block of README.md and docs/*.md runs, so that no example rots unseen.

A fenced block tagged ``python``, ``sh``, ``bash``, ``shell`` or ``console``
is an example. Markers, an HTML comment on the line just above the fence,
visible in the Markdown source:

* ``<!-- not run: REASON -->``: the block is not run (it installs, serves, needs
  a cluster, takes hours, or writes into the repository); the test counts and
  lists them (:func:`test_the_blocks_not_run_are_counted_and_listed`);
* ``<!-- slow: REASON -->``: the block runs in the slow tier;
* ``<!-- file: NAME -->`` above any block: its text is written to ``NAME`` in the
  working folder before the page's blocks run (a problem file the commands read).

How they run, each page in a fresh temporary working folder: the Python blocks
of one page in order in one interpreter (a later block may use an earlier
one's names), as one test, in the slow tier if any of them is marked slow;
each shell block on its own with ``bash -e -o pipefail`` (every command must
succeed), ``upspu-pin`` and ``python`` on the ``PATH`` running this checkout's
package. A ``console`` block's commands are its lines after ``$ `` (with their
``\\`` continuations); the other lines are output, not checked.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
LANGUAGES = {"python": "python", "sh": "sh", "bash": "sh", "shell": "sh", "console": "console"}
_FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)
_MARKER = re.compile(r"<!--\s*(not run|slow|file):\s*(.*?)\s*-->")
#: Seconds one page's Python blocks, or one shell block, may take.
TIMEOUT = 900


@dataclass(frozen=True)
class Block:
    """One fenced block of a page."""

    page: str  # relative to the repository root
    line: int  # of the opening fence
    language: str  # "python", "sh", "console", or another tag
    text: str
    marker: str  # "", "not run", "slow" or "file"
    reason: str  # the marker's text (the file name for "file")

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"


def blocks(page: Path) -> list[Block]:
    """Every fenced block of ``page``, with the marker on the line above its fence."""
    text = page.read_text(encoding="utf-8")
    found = []
    for match in _FENCE.finditer(text):
        above = text[: match.start()].rstrip("\n").rsplit("\n", 1)[-1]
        marker = _MARKER.fullmatch(above.strip())
        found.append(Block(
            page=page.relative_to(ROOT).as_posix(), line=text.count("\n", 0, match.start()) + 1,
            language=LANGUAGES.get(match.group(1), match.group(1)), text=match.group(2),
            marker=marker.group(1) if marker else "", reason=marker.group(2) if marker else "",
        ))
    return found


def _examples() -> list[Block]:
    return [b for page in PAGES for b in blocks(page) if b.language in ("python", "sh", "console")]


def console_commands(text: str) -> str:
    """The commands of a console block (lines after ``$ ``, and their continuations)."""
    lines, commands, going_on = text.splitlines(), [], False
    if not any(line.startswith("$ ") for line in lines):
        return text  # a block of commands only
    for line in lines:
        if line.startswith("$ ") or going_on:
            commands.append(line[2:] if line.startswith("$ ") else line)
            going_on = line.rstrip().endswith("\\")
    return "\n".join(commands) + "\n"


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """A working folder, and a bin folder whose ``upspu-pin`` and ``python`` are this checkout's."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "upspu-pin").write_text(f'#!/bin/sh\nexec "{sys.executable}" -m upspu_pin "$@"\n')
    (bin_dir / "upspu-pin").chmod(0o755)
    (bin_dir / "python").symlink_to(sys.executable)
    work = tmp_path / "work"
    work.mkdir()
    return work


def _environment(work: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{work.parent / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), *filter(None, [env.get("PYTHONPATH")])])
    env["MPLBACKEND"] = "Agg"
    return env


def _write_files(page: str, work: Path) -> None:
    for block in blocks(ROOT / page):
        if block.marker == "file":
            (work / block.reason).write_text(block.text, encoding="utf-8")


def _run(command: list[str], work: Path, what: str) -> None:
    done = subprocess.run(command, cwd=work, env=_environment(work), capture_output=True, text=True,
                          timeout=TIMEOUT, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, (
        f"{what} failed (exit {done.returncode}):\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")


_DRIVER = r"""
import json, sys
namespace = {"__name__": "__main__"}
for where, source in json.loads(sys.stdin.read()):
    print(f"--- {where}", flush=True)
    try:
        exec(compile(source, where, "exec"), namespace)
    except BaseException:
        print(f"the block at {where} failed", file=sys.stderr)
        raise
"""


def _python_sessions() -> list[object]:
    sessions = []
    for page in PAGES:
        run = [b for b in blocks(page) if b.language == "python" and b.marker not in ("not run", "file")]
        if run:
            marks = [pytest.mark.slow] if any(b.marker == "slow" for b in run) else []
            sessions.append(pytest.param(run, id=run[0].page, marks=marks))
    return sessions


def _shell_blocks() -> list[object]:
    return [pytest.param(b, id=b.where, marks=[pytest.mark.slow] if b.marker == "slow" else [])
            for b in _examples() if b.language in ("sh", "console") and b.marker not in ("not run", "file")]


@pytest.mark.slow
@pytest.mark.parametrize("session", _python_sessions())
def test_python_blocks_run(session: list[Block], workdir: Path) -> None:
    _write_files(session[0].page, workdir)
    payload = json.dumps([(b.where, b.text) for b in session])
    done = subprocess.run([sys.executable, "-c", _DRIVER], input=payload, cwd=workdir,
                          env=_environment(workdir), capture_output=True, text=True, timeout=TIMEOUT)
    assert done.returncode == 0, f"{done.stdout[-3000:]}\n{done.stderr[-4000:]}"


@pytest.mark.parametrize("block", _shell_blocks())
def test_shell_block_runs(block: Block, workdir: Path) -> None:
    _write_files(block.page, workdir)
    script = console_commands(block.text) if block.language == "console" else block.text
    _run(["bash", "-e", "-o", "pipefail", "-c", script], workdir, f"the block at {block.where}")


def test_the_blocks_not_run_are_counted_and_listed() -> None:
    examples = _examples()
    skipped = [b for b in examples if b.marker == "not run"]
    listing = "\n".join(f"{b.where}: {b.reason}" for b in skipped)
    print(f"{len(examples)} examples, {len(skipped)} not run:\n{listing}")
    assert all(b.reason for b in skipped), "a block marked not run must say why"
    # What is run: most of them. A new block marked not run is a decision: count it here.
    assert len(examples) - len(skipped) >= 20
    assert len(skipped) == 13, listing


def test_every_marker_stands_above_a_block() -> None:
    lost = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        marked = {b.line - 1 for b in blocks(page) if b.marker}
        for number, line in enumerate(text.splitlines(), start=1):
            if _MARKER.fullmatch(line.strip()) and number not in marked:
                lost.append(f"{page.relative_to(ROOT)}:{number}: {line.strip()}")
    assert lost == [], "markers not directly above a fence:\n" + "\n".join(lost)


def test_the_extractor_reads_each_kind_of_block(tmp_path: Path) -> None:
    page = tmp_path / "page.md"
    page.write_text(
        "# T\n\n```python\nx = 1\n```\n\n<!-- not run: a server -->\n```sh\nserve\n```\n"
        "<!-- slow: long -->\n```console\n$ a \\\n    --b\nout\n$ c\n```\n\n```toml\nk = 1\n```\n",
        encoding="utf-8")
    global ROOT
    saved, ROOT = ROOT, tmp_path
    try:
        found = blocks(page)
    finally:
        ROOT = saved
    assert [(b.language, b.marker, b.reason, b.line) for b in found] == [
        ("python", "", "", 3), ("sh", "not run", "a server", 8), ("console", "slow", "long", 12),
        ("toml", "", "", 19)]
    assert console_commands(found[2].text) == "a \\\n    --b\nc\n"
