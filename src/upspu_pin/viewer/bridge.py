"""The meshcat server process: meshcat's ZMQ/WebSocket bridge, bound where we say.

Run as a script (``python bridge.py --host H [--port P]``) by
:mod:`upspu_pin.viewer.server`; it imports neither upspu_pin nor pinocchio,
so it starts in a fraction of a second.

meshcat 0.3.2's own server calls tornado's ``Application.listen(port)``
without an address, so its web server listens on every interface. Here the
web server listens on ``--host`` only (127.0.0.1 by default) and the ZMQ
command socket always on 127.0.0.1, so nobody else can draw.

Every HTTP request and websocket handshake must carry a ``Host`` header that
names the bound address or a loopback name (:func:`host_allowed`); any other
gets 403 Forbidden. A web page on another site whose name an attacker points
at 127.0.0.1 (DNS rebinding) sends its own name as ``Host``, so it cannot
read the scene.

Protocol on stdout: ``zmq_url=...`` then ``web_url=...``, or one line
``error=port_in_use port=P`` (exit code 3), or ``error=bad_host <reason>``
(exit code 4: the address is not one of this machine's). The process exits
when its stdin closes, so it never outlives the Python process that started
it.
"""

from __future__ import annotations

import argparse
import contextlib
import ipaddress
import os
import socket
import sys
import threading
from typing import Any

EXIT_PORT_IN_USE = 3
EXIT_BAD_HOST = 4
#: Names that always mean this machine's loopback interface.
LOOPBACK_NAMES = ("localhost", "localhost.localdomain", "ip6-localhost", "ip6-loopback")
#: Addresses that mean "every interface".
WILDCARDS = ("0.0.0.0", "::")


def _ip(text: str) -> ipaddress.IPv4Address | ipaddress.IPv6Address | None:
    try:
        return ipaddress.ip_address(text.strip("[]"))
    except ValueError:
        return None


def host_name(header: str) -> str:
    """The host part of a ``Host`` header (``[::1]:7000`` -> ``::1``, ``a.b:80`` -> ``a.b``), lower case."""
    text = header.strip().lower()
    if text.startswith("["):
        return text[1:].partition("]")[0]
    if text.count(":") == 1:
        return text.partition(":")[0]
    return text


def host_allowed(header: str, bound: str) -> bool:
    """Whether a request's ``Host`` header may reach a server bound to ``bound``.

    Allowed: the bound address itself (as given, or the same IP address),
    a loopback name (``localhost``...) or address (127.0.0.0/8, ::1); for a
    server bound to every interface (``0.0.0.0``, ``::``), any IP address
    literal, since a DNS-rebinding page always sends a name. Nothing else.
    """
    name = host_name(header)
    if not name:
        return False
    wanted = bound.strip("[]").lower()
    if name == wanted or name in LOOPBACK_NAMES:
        return True
    address = _ip(name)
    if address is None:
        return False
    if address.is_loopback:
        return True
    bound_ip = _ip(wanted)
    if bound_ip is not None and str(bound_ip) in WILDCARDS:
        return True
    return bound_ip is not None and address == bound_ip


def _check_hosts(bound: str) -> None:
    """Make every tornado handler answer 403 to a request whose ``Host`` is not allowed."""
    import tornado.web

    original = tornado.web.RequestHandler.prepare

    def prepare(self: Any) -> Any:
        if not host_allowed(self.request.host or "", bound):
            raise tornado.web.HTTPError(403, "Host header not allowed")
        return original(self)

    tornado.web.RequestHandler.prepare = prepare  # type: ignore[method-assign]


def bind_problem(host: str) -> str:
    """Why ``host`` cannot be bound on this machine, or ``""`` (tries a bind on port 0)."""
    try:
        infos = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (OSError, UnicodeError) as exc:
        return f"cannot resolve {host!r}: {exc}"
    family, kind, proto, _, address = infos[0]
    try:
        with socket.socket(family, kind, proto) as probe:
            probe.bind(address)
    except OSError as exc:
        return f"cannot listen on {host!r} ({address[0]}): {exc.strerror or exc}"
    return ""


def _bind_to(host: str) -> None:
    import tornado.web

    original = tornado.web.Application.listen

    def listen(self: Any, port: int, address: str = host, **kwargs: Any) -> Any:
        return original(self, port, address=address, **kwargs)

    tornado.web.Application.listen = listen  # type: ignore[method-assign,assignment]


def _exit_when_stdin_closes() -> None:
    def watch() -> None:
        try:
            while sys.stdin.buffer.read(4096):
                pass
        finally:
            os._exit(0)

    threading.Thread(target=watch, daemon=True).start()


def main(argv: list[str] | None = None) -> int:
    """Start the bridge and serve until stdin closes or a signal arrives."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1", help="web server address")
    parser.add_argument("--port", type=int, default=None, help="web port (default: first free from 7000)")
    args = parser.parse_args(argv)
    problem = bind_problem(args.host)
    if problem:
        print(f"error=bad_host {' '.join(problem.split())}", flush=True)
        return EXIT_BAD_HOST
    _bind_to(args.host)
    _check_hosts(args.host)
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    try:
        bridge = ZMQWebSocketBridge(zmq_url=None, host="127.0.0.1", port=args.port)
    except OSError:
        print(f"error=port_in_use port={args.port}", flush=True)
        return EXIT_PORT_IN_USE
    shown = f"[{args.host}]" if ":" in args.host else args.host
    bridge.web_url = f"http://{shown}:{bridge.fileserver_port}/static/"
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    sys.stdout = sys.stderr  # nothing more for the parent to read
    _exit_when_stdin_closes()
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
