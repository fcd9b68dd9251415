"""The meshcat server process: bound to 127.0.0.1, busy ports, clean shutdown."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import pytest

from upspu_pin.errors import PortInUseError
from upspu_pin.viewer.server import MeshcatServer, NonLocalHostWarning, check_host, is_loopback


@pytest.fixture(scope="module")
def server() -> Iterator[MeshcatServer]:
    s = MeshcatServer()
    yield s
    s.close()
    assert not s.running


def _port(url: str) -> int:
    return int(url.rsplit(":", 1)[1].split("/")[0])


def listening_addresses(pid: int) -> list[tuple[str, int]]:
    """(address, port) of every listening TCP socket of process ``pid``, from /proc."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table, width in (("tcp", 8), ("tcp6", 32)):
        path = Path(f"/proc/net/{table}")
        if not path.exists():
            continue
        for line in path.read_text().splitlines()[1:]:
            fields = line.split()
            local, state, inode = fields[1], fields[3], fields[9]
            if state != "0A" or inode not in inodes:  # 0A = LISTEN
                continue
            hex_addr, hex_port = local.split(":")
            raw = bytes.fromhex(hex_addr)
            if width == 8:
                addr = socket.inet_ntop(socket.AF_INET, raw[::-1])
            else:  # four little-endian 32-bit words
                words = b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4))
                addr = socket.inet_ntop(socket.AF_INET6, words)
            out.append((addr, int(hex_port, 16)))
    return out


def non_loopback_address() -> str | None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("10.255.255.255", 1))  # no packet is sent
            addr = s.getsockname()[0]
        except OSError:
            return None
    return None if is_loopback(addr) else addr


@pytest.mark.slow
def test_listens_on_loopback_only(server: MeshcatServer) -> None:
    addresses = listening_addresses(server.pid)
    ports = {port for _, port in addresses}
    assert _port(server.web_url) in ports and _port(server.zmq_url) in ports
    assert {addr for addr, _ in addresses} == {"127.0.0.1"}, addresses
    assert server.web_url.startswith("http://127.0.0.1:") and server.zmq_url.startswith("tcp://127.0.0.1:")
    with socket.create_connection(("127.0.0.1", _port(server.web_url)), timeout=2):
        pass
    other = non_loopback_address()
    if other is not None:
        with pytest.raises(OSError):
            socket.create_connection((other, _port(server.web_url)), timeout=2).close()


@pytest.mark.slow
def test_busy_port_is_a_clear_error() -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(PortInUseError) as info:
            MeshcatServer(port=port)
    assert info.value.port == port and "already in use" in str(info.value)


@pytest.mark.slow
def test_no_port_takes_a_free_one(server: MeshcatServer) -> None:
    second = MeshcatServer()
    try:
        assert _port(second.web_url) != _port(server.web_url)
        assert second.zmq_url != server.zmq_url
    finally:
        second.close()


@pytest.mark.slow
def test_close_frees_the_ports() -> None:
    s = MeshcatServer()
    web, zmq = _port(s.web_url), _port(s.zmq_url)
    s.close()
    s.close()  # idempotent
    assert s.process.returncode is not None
    for port in (web, zmq):
        with pytest.raises(ConnectionRefusedError):
            socket.create_connection(("127.0.0.1", port), timeout=2).close()


@pytest.mark.slow
def test_server_dies_with_its_parent() -> None:
    code = ("import os, sys; from upspu_pin.viewer.server import MeshcatServer; "
            "s = MeshcatServer(); print(s.pid, flush=True); os._exit(0)")  # no clean-up at all
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=30)
    pid = int(out.stdout.split()[0])
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().split()[2]
        except FileNotFoundError:
            return
        if state == "Z":
            return
        time.sleep(0.1)
    os.kill(pid, 9)
    pytest.fail(f"server {pid} outlived its parent")


@pytest.mark.parametrize("host", ["127.0.0.1", "127.0.0.5", "localhost", "::1", "[::1]"])
def test_loopback_hosts_do_not_warn(host: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_host(host)


@pytest.mark.parametrize("host", ["0.0.0.0", "192.168.1.5", "::", "example.org"])
def test_other_hosts_warn(host: str) -> None:
    with pytest.warns(NonLocalHostWarning, match=host.replace(".", r"\.")):
        check_host(host)
