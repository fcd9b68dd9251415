"""The meshcat server process: meshcat's ZMQ/WebSocket bridge, bound where we say.

Run as a script (``python bridge.py --host H [--port P]``) by
:mod:`upspu_pin.viewer.server`; it imports neither upspu_pin nor pinocchio,
so it starts in a fraction of a second.

meshcat 0.3.2's own server calls tornado's ``Application.listen(port)``
without an address, so its web server listens on every interface. Here the
web server listens on ``--host`` only (127.0.0.1 by default) and the ZMQ
command socket always on 127.0.0.1, so nobody else can draw.

Protocol on stdout: ``zmq_url=...`` then ``web_url=...``, or one line
``error=port_in_use port=P`` (exit code 3). The process exits when its stdin
closes, so it never outlives the Python process that started it.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import threading
from typing import Any

EXIT_PORT_IN_USE = 3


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
    _bind_to(args.host)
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
