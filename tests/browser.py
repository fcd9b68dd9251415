"""One headless Chromium per test process, driven by the DevTools protocol over a pipe.

The protocol: ``--remote-debugging-pipe`` makes Chromium read NUL-terminated JSON commands
(``{"id", "method", "params", "sessionId"}``) on its fd 3 and write NUL-terminated JSON replies
(the same ``id``, a ``result`` or an ``error``) and events (a ``method``, no ``id``) on its fd 4. A
shell shim moves the two pipe ends, handed over as stdin and stdout, to those fds. Both ends are
non-blocking here and waited on with :func:`select.poll` (not ``select.select``, which breaks on
fd numbers of 1024 and more).

The browser starts on the first :meth:`Browser.screenshot`, in a process group of its own with a
throw-away profile directory. Each screenshot gets a browser context of its own (a fresh,
in-memory profile, as a fresh browser had) and a page in it, and follows headless Chromium's own
``--screenshot --virtual-time-budget`` (components/headless/command_handler/headless_command.js):
navigate, wait for the new document's ``load``, spend the virtual time budget
(``pauseIfNetworkFetchesPending``) and capture; the PNG is the one-shot route's, pixel for pixel.
A screenshot that fails or takes more than :data:`TIMEOUT` seconds closes the browser (its state
is unknown; the next screenshot starts a new one) and raises :class:`BrowserError`.

Closing (at exit, after a failure, or when the browser died) first asks Chromium to quit with
``Browser.close``, which removes its ``/tmp/org.chromium.Chromium.*`` folder (the process
singleton's socket); only then is the process group killed. A SIGKILL alone leaked that folder
each time, so the folder the profile's ``SingletonSocket`` link points to is removed too.

Only ``file://`` pages take this route (tests/test_viewer_browser.py ``screenshot``). The live
server's page (``http://127.0.0.1``) keeps one ``chromium --screenshot`` process of its own: on it
the persistent browser hung once in CI (one run in four), its virtual time budget never expiring
(no ``Emulation.virtualTimeBudgetExpired`` came). Unlike a ``file://`` page, that one fetches
from a live server and stays connected to it over a WebSocket, and virtual time under
``pauseIfNetworkFetchesPending`` waits on fetches; the cause was not pinned down, and for one page
a start of its own (about 2 CPU-seconds) is cheaper than a hung CI job.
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
from typing import IO, Any

TIMEOUT = 60.0  # seconds a screenshot may take, start-up included
QUIT_TIMEOUT = 2.0  # seconds Browser.close may take to be answered
QUIT_WAIT = 5.0  # seconds the browser may take to exit after Browser.close
# Moves the pipe ends, handed over as stdin and stdout, to the fds Chromium reads and writes
# (dash redirects single-digit fds only; Popen's pass_fds keeps the parent's fd numbers).
SHIM = 'exec "$0" "$@" 3<&0 4>&1 0</dev/null 1>/dev/null'
SINGLETON_PREFIX = "org.chromium.Chromium."


class BrowserError(AssertionError):
    """A screenshot that failed: its message ends with the tail of Chromium's stderr."""


def remove_singleton_dir(profile: Path) -> None:
    """Remove the temporary folder of the process singleton's socket that ``profile`` links to.

    Chromium links ``<profile>/SingletonSocket`` to ``<tmp>/org.chromium.Chromium.XXXXXX/
    SingletonSocket``; a folder of another name or place is left alone.
    """
    link = profile / "SingletonSocket"
    if not link.is_symlink():
        return
    folder = (profile / os.readlink(link)).parent  # an absolute link's target replaces profile
    tmp = Path(tempfile.gettempdir()).resolve()
    if folder.name.startswith(SINGLETON_PREFIX) and folder.resolve().parent == tmp:
        shutil.rmtree(folder, ignore_errors=True)


class Browser:
    """A headless Chromium started on first use, one screenshot at a time (thread-safe).

    Args:
        command: The browser and its flags (``--remote-debugging-pipe`` and a profile are added).
    """

    def __init__(self, command: list[str]) -> None:
        self.command = command
        self.lock = threading.Lock()
        self.owner = os.getpid()  # a forked child neither uses nor closes its parent's browser
        self.proc: subprocess.Popen[bytes] | None = None
        self.profile: Path | None = None
        self.log: IO[bytes] | None = None  # Chromium's stderr (a temporary file)
        self.write_fd = self.read_fd = -1
        self.poll_read = self.poll_write = select.poll()
        self.buffer = bytearray()
        self.scanned = 0  # bytes of the buffer known to hold no NUL
        self.events: list[dict[str, Any]] = []
        self.next_id = 0
        atexit.register(self.close)

    def start(self) -> None:
        """Start Chromium with a throw-away profile directory, in a process group of its own.

        Every fd and the profile are stored as soon as they exist, so that :meth:`stop` releases
        them whatever fails; the four pipe fds are closed here if Chromium does not start.
        """
        self.profile = Path(tempfile.mkdtemp(prefix="upspu-chromium-"))
        self.log = tempfile.TemporaryFile()  # noqa: SIM115 -- open while the browser runs
        fds: list[int] = []
        try:
            fds.extend(os.pipe())  # commands: we write, Chromium reads (its fd 3)
            fds.extend(os.pipe())  # replies: Chromium writes (its fd 4), we read
            commands_r, commands_w, replies_r, replies_w = fds
            self.proc = subprocess.Popen(
                ["/bin/sh", "-c", SHIM, *self.command, "--remote-debugging-pipe",
                 f"--user-data-dir={self.profile}", "about:blank"],
                stdin=commands_r, stdout=replies_w, stderr=self.log, start_new_session=True)
        except BaseException:
            for fd in fds:
                with contextlib.suppress(OSError):
                    os.close(fd)
            raise
        os.close(commands_r)  # Chromium's ends
        os.close(replies_w)
        self.write_fd, self.read_fd = commands_w, replies_r
        os.set_blocking(self.write_fd, False)
        os.set_blocking(self.read_fd, False)
        self.poll_read, self.poll_write = select.poll(), select.poll()
        self.poll_read.register(self.read_fd, select.POLLIN)
        self.poll_write.register(self.write_fd, select.POLLOUT)
        self.buffer, self.scanned, self.events, self.next_id = bytearray(), 0, [], 0

    def close(self) -> None:
        """Quit the browser and remove its profile (at exit); a no-op when not running."""
        if os.getpid() != self.owner:
            return
        with self.lock:
            self.stop()

    def stop(self) -> None:
        """Ask Chromium to quit (``Browser.close``), kill its process group, release everything.

        The lock is held by the caller.
        """
        proc = self.proc
        if proc is not None:
            if proc.poll() is None and self.write_fd >= 0:
                with contextlib.suppress(Exception):  # a hung or dead browser is killed below
                    self.call("Browser.close", time.monotonic() + QUIT_TIMEOUT)
                with contextlib.suppress(subprocess.TimeoutExpired):
                    proc.wait(timeout=QUIT_WAIT)
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGKILL)  # its renderers and helpers, or a hung browser
            with contextlib.suppress(subprocess.TimeoutExpired):
                proc.wait(timeout=10)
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
            remove_singleton_dir(self.profile)
            shutil.rmtree(self.profile, ignore_errors=True)
            self.profile = None

    def stderr_tail(self, chars: int = 1500) -> str:
        """The last ``chars`` characters Chromium wrote to its stderr."""
        if self.log is None:
            return ""
        self.log.flush()
        self.log.seek(0)
        return self.log.read().decode(errors="replace")[-chars:]

    def check_alive(self) -> None:
        """Raise ConnectionError if Chromium exited."""
        if self.proc is not None and self.proc.poll() is not None:
            raise ConnectionError(f"Chromium exited with status {self.proc.returncode}")

    def receive(self, deadline: float) -> dict[str, Any]:
        """The next message from Chromium (a reply or an event), waiting until ``deadline``."""
        while (end := self.buffer.find(b"\0", self.scanned)) < 0:
            self.scanned = len(self.buffer)
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("no answer from Chromium in time")
            if not self.poll_read.poll(min(left, 1.0) * 1000):
                self.check_alive()
                continue
            try:
                chunk = os.read(self.read_fd, 1 << 20)
            except BlockingIOError:
                continue
            if not chunk:
                raise ConnectionError("Chromium closed its DevTools pipe")
            self.buffer += chunk
        message = bytes(self.buffer[:end])
        del self.buffer[:end + 1]
        self.scanned = 0
        result: dict[str, Any] = json.loads(message)
        return result

    def send(self, data: bytes, what: str, deadline: float) -> None:
        """Write ``data`` to Chromium's command pipe by ``deadline``."""
        view = memoryview(data)
        while view:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"Chromium did not read {what} in time")
            if not self.poll_write.poll(min(left, 1.0) * 1000):
                self.check_alive()
                continue
            try:
                view = view[os.write(self.write_fd, view):]
            except BlockingIOError:
                continue

    def call(self, method: str, deadline: float, session: str | None = None, **params: Any) -> dict[str, Any]:
        """Send a command and return its result; events that arrive meanwhile are kept."""
        self.next_id += 1
        command: dict[str, Any] = {"id": self.next_id, "method": method, "params": params}
        if session is not None:
            command["sessionId"] = session
        self.send(json.dumps(command).encode() + b"\0", method, deadline)
        while True:
            message = self.receive(deadline)
            if message.get("id") == self.next_id:
                if "error" in message:
                    raise RuntimeError(f"{method} failed: {message['error']}")
                result: dict[str, Any] = message.get("result", {})
                return result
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

        On a failure the browser is closed (its state unknown), so nothing is cleaned up here.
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
                browser is then closed, and the next screenshot starts a new one.
        """
        if os.getpid() != self.owner:
            raise BrowserError("a forked process cannot use its parent's browser")
        with self.lock:
            deadline = time.monotonic() + TIMEOUT
            try:
                if self.proc is None or self.proc.poll() is not None:
                    self.stop()
                    self.start()
                png = self.capture(url, budget_ms, width, height, deadline)
            except BaseException as error:
                tail = self.stderr_tail()
                self.stop()
                if not isinstance(error, Exception):
                    raise  # KeyboardInterrupt, SystemExit: the browser is gone, nothing to report
                raise BrowserError(f"chromium wrote no screenshot of {url} ({error!r}): {tail}") from error
        out.write_bytes(png)
