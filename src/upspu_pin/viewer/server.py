"""The meshcat server process: start it bound to 127.0.0.1, attach to one, stop it.

Safe defaults:

* the web server listens on 127.0.0.1 unless another ``host`` is given, and
  then :func:`check_host` warns; the ZMQ drawing socket is always on 127.0.0.1;
* ``host`` must be an address or a name that resolves (within
  :data:`RESOLVE_TIMEOUT`) to one of this machine's addresses: ``""`` (which
  would listen on every interface) and unresolvable names are refused at
  once, with one line;
* the server answers only requests whose ``Host`` header names the bound
  address or a loopback name (:func:`upspu_pin.viewer.bridge.host_allowed`),
  so a DNS-rebinding page cannot read the scene;
* ``port=None`` takes the first free web port from 7000 (meshcat's default);
  an explicit ``port`` that is busy raises :class:`~upspu_pin.errors.PortInUseError`;
* the process is stopped by :meth:`MeshcatServer.close`, by garbage
  collection or at interpreter exit, and it exits on its own when the
  Python process that started it dies (its stdin closes).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import ipaddress
import os
import selectors
import socket
import subprocess
import sys
import tempfile
import time
import warnings
import weakref
from pathlib import Path
from typing import IO

from upspu_pin.errors import ParameterError, PortInUseError, ViewerError
from upspu_pin.viewer.bridge import LOOPBACK_NAMES

#: Default web server address.
DEFAULT_HOST = "127.0.0.1"
#: Seconds to wait for the server to report its URLs, or to answer a request.
TIMEOUT = 20.0

#: Seconds to wait for ``host`` to resolve before refusing it.
RESOLVE_TIMEOUT = 3.0

_BRIDGE = Path(__file__).with_name("bridge.py")


class NonLocalHostWarning(UserWarning):
    """The viewer's web server will be reachable from other machines."""


def is_loopback(host: str) -> bool:
    """Whether ``host`` names a loopback address (127.0.0.0/8, ::1 or localhost)."""
    if host.lower() in LOOPBACK_NAMES:
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def check_host(host: str) -> None:
    """Warn (:class:`NonLocalHostWarning`) when ``host`` is not a loopback address."""
    if not is_loopback(host):
        warnings.warn(
            f"the meshcat viewer listens on {host}: anyone who can reach this machine "
            "on that address can see the scene",
            NonLocalHostWarning,
            stacklevel=3,
        )


def check_address(host: object, port: object = None) -> tuple[str, int | None]:
    """``host`` and ``port`` checked before a server process is started.

    Raises:
        ParameterError: ``host`` is empty or not text, does not resolve within
            :data:`RESOLVE_TIMEOUT`, or ``port`` is not a whole number in [1, 65535].
    """
    if port is not None and (
        isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535
    ):
        raise ParameterError("port", port, "a whole number in [1, 65535], or None for the first free one")
    if not isinstance(host, str) or not host.strip() or host != host.strip():
        raise ParameterError(
            "host", host, "an address or host name such as 127.0.0.1 "
            "(0.0.0.0 listens on every interface, on purpose)",
        )
    problem = _resolve_problem(host)
    if problem:
        raise ParameterError("host", host, f"an address of this machine ({problem})")
    return host, port


def _resolve_problem(host: str) -> str:
    """Why ``host`` does not resolve, or ``""``; never waits longer than :data:`RESOLVE_TIMEOUT`."""
    if host.lower() in LOOPBACK_NAMES or _is_ip(host):
        return ""
    pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)
    future = pool.submit(socket.getaddrinfo, host, 0, 0, socket.SOCK_STREAM)
    pool.shutdown(wait=False)
    try:
        future.result(timeout=RESOLVE_TIMEOUT)
    except concurrent.futures.TimeoutError:
        return f"it did not resolve within {RESOLVE_TIMEOUT:g} s"
    except (OSError, UnicodeError) as exc:
        return f"it does not resolve: {exc}"
    return ""


def _is_ip(host: str) -> bool:
    try:
        ipaddress.ip_address(host.strip("[]"))
    except ValueError:
        return False
    return True


class MeshcatServer:
    """A meshcat server process that we started.

    Attributes:
        host: The web server's address.
        zmq_url: The drawing socket, ``tcp://127.0.0.1:<port>``.
        web_url: The page to open, ``http://<host>:<port>/static/``.
        process: The server process.
    """

    def __init__(
        self, *, host: str = DEFAULT_HOST, port: int | None = None, timeout: float = TIMEOUT
    ) -> None:
        """Start the server.

        Args:
            host: Address of the web server; not loopback gives a warning.
            port: Web port; None takes the first free one from 7000.
            timeout: Seconds to wait for the server to come up.

        Raises:
            ParameterError: ``host`` is empty or does not resolve, or ``port``
                is not in [1, 65535] (see :func:`check_address`).
            PortInUseError: ``port`` is busy.
            ViewerError: The process did not start, or ``host`` is not an
                address of this machine.
        """
        check_address(host, port)
        check_host(host)
        self.host = host
        args = [sys.executable, "-u", str(_BRIDGE), "--host", host]
        if port is not None:
            args += ["--port", str(int(port))]
        self._log: IO[bytes] = tempfile.TemporaryFile()  # noqa: SIM115 (closed by close())
        self.process = subprocess.Popen(
            args,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self._log,
            start_new_session=True,  # Ctrl-C in a terminal or Jupyter goes to us, not to it
        )
        self._finalizer = weakref.finalize(self, _stop, self.process, self._log)
        try:
            lines = _read_lines(self.process, 2, timeout)
        except BaseException:
            self.close()
            raise
        info = dict(line.partition("=")[::2] for line in lines)
        if "error" in info:
            self.close()
            if info["error"].startswith("port_in_use"):
                raise PortInUseError(host, int(port or 0))
            if info["error"].startswith("bad_host"):
                raise ViewerError("", info["error"].removeprefix("bad_host").strip())
            raise ViewerError("", f"the server reported {info['error']}")
        if "zmq_url" not in info or "web_url" not in info:
            log = self.log()
            self.close()
            raise ViewerError("", f"the server did not start: {log or lines}")
        self.zmq_url = info["zmq_url"]
        self.web_url = info["web_url"]

    @property
    def pid(self) -> int:
        """The server's process id."""
        return self.process.pid

    @property
    def running(self) -> bool:
        """Whether the process is alive."""
        return self.process.poll() is None

    def log(self) -> str:
        """What the server wrote to stderr so far (the last 2000 characters)."""
        if self._log.closed:
            return ""
        self._log.seek(0)
        return self._log.read().decode("utf-8", "replace")[-2000:].strip()

    def close(self) -> None:
        """Stop the process and wait for it (idempotent)."""
        self._finalizer()

    def __repr__(self) -> str:
        state = "running" if self.running else f"stopped ({self.process.returncode})"
        return f"MeshcatServer({getattr(self, 'web_url', '?')}, pid={self.pid}, {state})"


def _stop(process: subprocess.Popen[bytes], log: IO[bytes]) -> None:
    if process.stdin is not None and not process.stdin.closed:
        with contextlib.suppress(OSError):
            process.stdin.close()  # the bridge exits when its stdin closes
    try:
        process.wait(timeout=2)
    except subprocess.TimeoutExpired:
        process.terminate()
        try:
            process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
    if process.stdout is not None:
        process.stdout.close()
    log.close()


def _read_lines(process: subprocess.Popen[bytes], count: int, timeout: float) -> list[str]:
    """Read ``count`` lines of the process's stdout, or fewer on EOF or an ``error=`` line."""
    assert process.stdout is not None
    fd = process.stdout.fileno()
    buffer = b""
    deadline = time.monotonic() + timeout
    with selectors.DefaultSelector() as selector:
        selector.register(fd, selectors.EVENT_READ)
        while buffer.count(b"\n") < count and not buffer.startswith(b"error="):
            left = deadline - time.monotonic()
            if left <= 0:
                raise ViewerError("", f"the server did not report its URLs within {timeout:g} s")
            if not selector.select(left):
                continue
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            buffer += chunk
    return [line for line in buffer.decode("utf-8", "replace").splitlines() if line]
