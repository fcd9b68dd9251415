"""A tiny progress bar on standard error, for long sweeps (no dependency), and the status line it draws on."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from upspu_pin.errors import format_seconds


class StatusLine:
    """One line on ``stream`` (default standard error), rewritten in place; :meth:`close` ends it."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self._drawn = False

    def draw(self, text: str) -> None:
        """Put ``text`` in the line's place (after a carriage return)."""
        self.stream.write("\r" + text)
        self.stream.flush()
        self._drawn = True

    def close(self) -> None:
        """End the line, if one was drawn."""
        if self._drawn:
            self.stream.write("\n")
            self.stream.flush()
            self._drawn = False


class ProgressBar(StatusLine):
    """Call as ``bar(done, total)``; draws ``label [#####.....] 52% 1.2e+06/s ETA 3.1 s`` on one line.

    It draws at most every ``interval`` seconds, and only when ``stream``
    is a terminal unless ``force`` is True. :meth:`StatusLine.close` ends the line.
    """

    def __init__(
        self,
        label: str,
        *,
        stream: TextIO | None = None,
        interval: float = 0.2,
        force: bool = False,
        width: int = 30,
    ) -> None:
        super().__init__(stream)
        self.label = label
        self.interval = interval
        self.enabled = force or self.stream.isatty()
        self.width = width
        self._start = time.perf_counter()
        self._last = -float("inf")
        self._length = 0

    def __call__(self, done: int, total: int) -> None:
        """Report that ``done`` of ``total`` items are finished."""
        now = time.perf_counter()
        if not self.enabled or (now - self._last < self.interval and done < total):
            return
        self._last = now
        fraction = done / total if total else 1.0
        filled = round(self.width * fraction)
        rate = done / max(now - self._start, 1e-9)
        bar = "#" * filled + "." * (self.width - filled)
        line = f"{self.label} [{bar}] {100 * fraction:3.0f}% {rate:.3g}/s{eta(done, total, rate)}"
        self.draw(line.ljust(self._length))  # blanks over a longer last line
        self._length = len(line)


def eta(done: int, total: int, rate: float) -> str:
    """`` ETA 1.2 min``: the time left at ``rate`` items a second (``""`` when done or not yet known)."""
    if done >= total or done <= 0 or rate <= 0:
        return ""
    left = (total - done) / rate
    return f" ETA {format_seconds(left)}" if left >= 1 else " ETA <1 s"
