"""One headless Chromium per test process, driven by the DevTools protocol over a pipe.

Chromium's ``--remote-debugging-pipe`` reads NUL-terminated JSON commands on its fd 3 and
writes NUL-terminated JSON replies and events on its fd 4. The browser starts on the first
:meth:`Browser.screenshot` and runs in a process group of its own, which :meth:`Browser.close`
kills (at exit, after a failed screenshot, or when it died); a browser that died is started
again by the next screenshot. Each screenshot gets a browser context of its own (a fresh,
in-memory profile, as a fresh browser had) and a page in it, and follows headless
Chromium's own ``--screenshot --virtual-time-budget`` (components/headless/command_handler/
headless_command.js): navigate, wait for the new document's ``load``, then spend the virtual time
budget (``pauseIfNetworkFetchesPending``) and capture.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import json
import os
import select
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

TIMEOUT = 60.0  # seconds a screenshot may take, start-up included
# Moves the pipe ends, handed over as stdin and stdout, to the fds Chromium reads and writes
# (dash redirects single-digit fds only; Popen's pass_fds keeps the parent's fd numbers).
SHIM = 'exec "$0" "$@" 3<&0 4>&1 0</dev/null 1>/dev/null'


class BrowserError(AssertionError):
    """A screenshot that failed: its message ends with the tail of Chromium's stderr."""


class Browser:
    """A headless Chromium started on first use, one screenshot at a time (thread-safe).

    Args:
        command: The browser and its flags (``--remote-debugging-pipe`` and a profile are added).
    """

    def __init__(self, command: list[str]) -> None:
        self.command = command
        self.lock = threading.Lock()
        self.proc: subprocess.Popen[bytes] | None = None
        self.profile: str | None = None
        self.log: Any = None  # Chromium's stderr (a temporary file)
        self.write_fd = self.read_fd = -1
        self.buffer = b""
        self.events: list[dict[str, Any]] = []
        self.next_id = 0
        atexit.register(self.close)

    def start(self) -> None:
        """Start Chromium with a throw-away profile directory, in a process group of its own."""
        self.profile = tempfile.mkdtemp(prefix="upspu-chromium-")
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 -- open while the browser runs
        commands_r, commands_w = os.pipe()  # we write, Chromium reads (its fd 3)
        replies_r, replies_w = os.pipe()  # Chromium writes (its fd 4), we read
        try:
            self.proc = subprocess.Popen(
                ["/bin/sh", "-c", SHIM, *self.command, "--remote-debugging-pipe",
                 f"--user-data-dir={self.profile}", "about:blank"],
                stdin=commands_r, stdout=replies_w, stderr=self.log, start_new_session=True)
        finally:
            os.close(commands_r)
            os.close(replies_w)
        self.write_fd, self.read_fd = commands_w, replies_r
        os.set_blocking(self.read_fd, False)
        self.buffer, self.events, self.next_id = b"", [], 0

    def close(self) -> None:
        """Kill the browser's process group and remove its profile; a no-op when not running."""
        if self.proc is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                self.proc.wait(timeout=10)
            self.proc = None
        for fd in (self.write_fd, self.read_fd):
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self.write_fd = self.read_fd = -1
        if self.log is not None:
            self.log.close()
            self.log = None
        if self.profile is not None:
            shutil.rmtree(self.profile, ignore_errors=True)
            self.profile = None

    def stderr_tail(self, chars: int = 1500) -> str:
        """The last ``chars`` characters Chromium wrote to its stderr."""
        if self.log is None:
            return ""
        self.log.flush()
        self.log.seek(0)
        return self.log.read().decode(errors="replace")[-chars:]

    def receive(self, deadline: float) -> dict[str, Any]:
        """The next message from Chromium (a reply or an event), waiting until ``deadline``."""
        while b"\0" not in self.buffer:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from Chromium in time")
            ready, _, _ = select.select([self.read_fd], [], [], min(left, 1.0))
            if not ready:
                if self.proc is not None and self.proc.poll() is not None:
                    raise ConnectionError(f"Chromium exited with status {self.proc.returncode}")
                continue
            chunk = os.read(self.read_fd, 1 << 20)
            if not chunk:
                raise ConnectionError("Chromium closed its DevTools pipe")
            self.buffer += chunk
        message, self.buffer = self.buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, deadline: float, session: str | None = None, **params: Any) -> dict[str, Any]:
        """Send a command and return its result; events that arrive meanwhile are kept."""
        self.next_id += 1
        command: dict[str, Any] = {"id": self.next_id, "method": method, "params": params}
        if session is not None:
            command["sessionId"] = session
        data = json.dumps(command).encode() + b"\0"
        while data:
            _, ready, _ = select.select([], [self.write_fd], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                raise TimeoutError(f"Chromium did not read {method} in time")
            data = data[os.write(self.write_fd, data):]
        while True:
            message = self.receive(deadline)
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise RuntimeError(f"{method} failed: {message['error']}")
                return message.get("result", {})
            if "method" in message:
                self.events.append(message)

    def wait(self, what: str, deadline: float, session: str,
             match: Callable[[dict[str, Any]], bool]) -> dict[str, Any]:
        """The first event of ``session`` that ``match`` accepts (kept or still to come).

        Raises:
            RuntimeError: The page crashed or its target went away first.
        """
        while True:
            while self.events:
                event = self.events.pop(0)
                if event.get("sessionId") == session and match(event):
                    return event
                if event.get("method") == "Inspector.targetCrashed" and event.get("sessionId") == session:
                    raise RuntimeError(f"the page crashed while waiting for {what}")
                if (event.get("method") == "Target.detachedFromTarget"
                        and event.get("params", {}).get("sessionId") == session):
                    raise RuntimeError(f"the page's target went away while waiting for {what}")
            message = self.receive(deadline)
            if "method" in message:
                self.events.append(message)

    def capture(self, url: str, budget_ms: int, width: int, height: int, deadline: float) -> bytes:
        """PNG bytes of ``url`` in a new browser context, after its virtual time budget.

        On a failure the browser is killed (its state unknown), so nothing is closed here.
        """
        context = self.call("Target.createBrowserContext", deadline)["browserContextId"]
        target = self.call("Target.createTarget", deadline, url="about:blank",
                           browserContextId=context)["targetId"]
        session = self.call("Target.attachToTarget", deadline, targetId=target, flatten=True)["sessionId"]
        self.events.clear()  # nothing from an earlier page is waited for
        self.call("Inspector.enable", deadline, session)
        self.call("Page.enable", deadline, session)
        self.call("Page.setLifecycleEventsEnabled", deadline, session, enabled=True)
        self.call("Emulation.setDeviceMetricsOverride", deadline, session, width=width, height=height,
                  deviceScaleFactor=1, mobile=False)
        went = self.call("Page.navigate", deadline, session, url=url)
        if went.get("errorText"):
            raise RuntimeError(f"Chromium could not load {url}: {went['errorText']}")
        loader = went["loaderId"]  # not about:blank's load, which setLifecycleEventsEnabled repeats
        self.wait("the page's load event", deadline, session,
                  lambda e: e.get("method") == "Page.lifecycleEvent"
                  and e["params"].get("name") == "load" and e["params"].get("loaderId") == loader)
        self.call("Emulation.setVirtualTimePolicy", deadline, session, policy="pauseIfNetworkFetchesPending",
                  budget=budget_ms, maxVirtualTimeTaskStarvationCount=9999)
        self.wait(f"its {budget_ms} ms of virtual time", deadline, session,
                  lambda e: e.get("method") == "Emulation.virtualTimeBudgetExpired")
        shot = self.call("Page.captureScreenshot", deadline, session, format="png")
        self.call("Target.closeTarget", deadline, targetId=target)
        self.call("Target.disposeBrowserContext", deadline, browserContextId=context)
        return base64.b64decode(shot["data"])

    def screenshot(self, url: str, out: Path, *, budget_ms: int, width: int, height: int) -> None:
        """Write a PNG screenshot of ``url`` (``width`` x ``height`` CSS pixels at scale 1) to ``out``.

        Raises:
            BrowserError: Chromium failed, died or took more than :data:`TIMEOUT` seconds; the
                browser is then killed, and the next screenshot starts a new one.
        """
        with self.lock:
            deadline = time.monotonic() + TIMEOUT
            try:
                if self.proc is None or self.proc.poll() is not None:
                    self.close()
                    self.start()
                png = self.capture(url, budget_ms, width, height, deadline)
            except (OSError, TimeoutError, RuntimeError, KeyError, ValueError) as error:
                tail = self.stderr_tail()
                self.close()
                raise BrowserError(f"chromium wrote no screenshot of {url} ({error}): {tail}") from error
            out.write_bytes(png)
