"""Shoot every ``file://`` page of the browser tests both ways and compare the PNGs pixel by pixel.

Not a test: runs the browser tests (tests/test_viewer_browser.py, test_viewer_hybrid_browser.py,
test_compensation_viewer.py) with their ``screenshot`` wrapped, so that each ``file://`` page is
shot by the persistent Chromium (tests/browser.py, what the tests see) and then by a one-shot
``chromium --screenshot`` (``one_shot_screenshot``), and prints the largest absolute difference of
the two RGBA images for each page. Exits non-zero if a page differs or a test fails::

    PYTHONPATH=src UPSPU_TEST_WARMUP=0 python tests/compare_browser_routes.py
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

TESTS = Path(__file__).resolve().parent
FILES = ("test_viewer_browser.py", "test_viewer_hybrid_browser.py", "test_compensation_viewer.py")


def rgba(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGBA")).astype(int)


class Compare:
    """A pytest plugin: wraps each module's ``screenshot`` once the tests are collected."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, str, int, tuple[int, ...]]] = []

    def pytest_collection_finish(self, session: pytest.Session) -> None:
        import test_viewer_browser as tvb

        persistent = tvb.screenshot

        def both(url: str, out: Path, *, budget_ms: int = 3000) -> np.ndarray:
            img = persistent(url, out, budget_ms=budget_ms)
            if url.startswith("file://"):
                other = out.with_name(f"{out.stem}.one-shot.png")
                tvb.one_shot_screenshot(url, other, budget_ms=budget_ms)
                a, b = rgba(out), rgba(other)
                diff = int(np.abs(a - b).max()) if a.shape == b.shape else -1
                self.rows.append((Path(url).name, f"{budget_ms} ms", diff, a.shape))
            return img

        for name in FILES:
            module = sys.modules[name.removesuffix(".py")]
            module.screenshot = both  # type: ignore[attr-defined]

    def pytest_terminal_summary(self, terminalreporter: Any) -> None:
        write = terminalreporter.write_line
        write("page, virtual time budget, max |persistent - one-shot| (RGBA), shape")
        for row in self.rows:
            write("  " + ", ".join(map(str, row)))
        worst = max((r[2] for r in self.rows), key=lambda d: (d < 0, d), default=None)
        write(f"{len(self.rows)} pages compared, worst difference {worst} (-1: the sizes differ)")


def main() -> int:
    compare = Compare()
    code = pytest.main(["-q", "-p", "no:cacheprovider", "-n", "0", *(str(TESTS / f) for f in FILES)],
                       plugins=[compare])
    same = bool(compare.rows) and all(r[2] == 0 for r in compare.rows)
    return int(code) or (0 if same else 1)


if __name__ == "__main__":
    sys.path.insert(0, str(TESTS))
    raise SystemExit(main())
