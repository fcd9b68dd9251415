"""Issue 11, items 6 and 7: the viewer's Host check, its --host checks, and meshes it may embed."""

from __future__ import annotations

import base64
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

import upspu_pin as up
from upspu_pin.viewer.bridge import host_allowed, host_name
from upspu_pin.viewer.scene import check_mesh_file, mesh_root
from upspu_pin.viewer.server import MeshcatServer, check_address

# ------------------------------------------------------------ item 6: the Host rule


@pytest.mark.parametrize("header, bound, allowed", [
    ("127.0.0.1:7000", "127.0.0.1", True),
    ("localhost:7000", "127.0.0.1", True),
    ("LOCALHOST", "127.0.0.1", True),
    ("[::1]:7000", "127.0.0.1", True),
    ("127.0.0.2:7000", "127.0.0.1", True),
    ("evil.example", "127.0.0.1", False),
    ("evil.example:7000", "127.0.0.1", False),
    ("localhost.evil.example", "127.0.0.1", False),
    ("127.0.0.1.nip.io:7000", "127.0.0.1", False),
    ("", "127.0.0.1", False),
    ("192.168.1.5:7000", "127.0.0.1", False),
    ("192.168.1.5:7000", "192.168.1.5", True),
    ("192.168.1.6:7000", "192.168.1.5", False),
    ("myhost.lan:7000", "myhost.lan", True),
    ("10.0.0.3:7000", "0.0.0.0", True),
    ("evil.example:7000", "0.0.0.0", False),
])
def test_host_rule(header: str, bound: str, allowed: bool) -> None:
    assert host_allowed(header, bound) is allowed


def test_host_name_strips_the_port() -> None:
    assert host_name("[::1]:7000") == "::1"
    assert host_name("A.b:80") == "a.b"
    assert host_name("::1") == "::1"


@pytest.fixture(scope="module")
def server() -> Iterator[MeshcatServer]:
    s = MeshcatServer()
    yield s
    s.close()


def _request(port: int, host: str, path: str, *, websocket: bool = False) -> bytes:
    lines = [f"GET {path} HTTP/1.1", f"Host: {host}"]
    if websocket:
        key = base64.b64encode(os.urandom(16)).decode()
        lines += ["Upgrade: websocket", "Connection: Upgrade", f"Sec-WebSocket-Key: {key}",
                  "Sec-WebSocket-Version: 13", f"Origin: http://{host}"]
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        data = b""
        deadline = time.monotonic() + 10
        while b"\r\n\r\n" not in data and time.monotonic() < deadline:
            chunk = sock.recv(4096)
            if not chunk:
                break
            data += chunk
    return data


def _port(url: str) -> int:
    return int(url.rsplit(":", 1)[1].split("/")[0])


@pytest.mark.parametrize("websocket, path", [(True, "/"), (False, "/static/")])
def test_a_foreign_host_header_is_forbidden(server: MeshcatServer, websocket: bool, path: str) -> None:
    port = _port(server.web_url)
    refused = _request(port, "evil.example", path, websocket=websocket)
    assert refused.startswith(b"HTTP/1.1 403"), refused[:80]
    assert b"Sec-WebSocket-Accept" not in refused
    ok = _request(port, f"127.0.0.1:{port}", path, websocket=websocket)
    assert ok.startswith(b"HTTP/1.1 101" if websocket else b"HTTP/1.1 200"), ok[:80]
    assert _request(port, f"localhost:{port}", path, websocket=websocket)[:12] == ok[:12]


@pytest.mark.parametrize("host", ["", " ", "127.0.0.1 ", None])
def test_an_empty_host_is_refused(host: object) -> None:
    with pytest.raises(up.ParameterError, match="every interface, on purpose") as info:
        check_address(host)
    assert info.value.name == "host"


def test_an_unresolvable_host_fails_fast_with_one_line() -> None:
    start = time.monotonic()
    with pytest.raises(up.ParameterError, match="resolve") as info:
        MeshcatServer(host="no-such-host.invalid")
    assert time.monotonic() - start < 6
    assert "\n" not in str(info.value) and len(str(info.value)) < 300


@pytest.mark.filterwarnings("ignore::upspu_pin.viewer.server.NonLocalHostWarning")
def test_an_address_of_another_machine_fails_fast_with_one_line() -> None:
    start = time.monotonic()
    with pytest.raises(up.ViewerError, match="cannot listen") as info:
        MeshcatServer(host="192.0.2.1")  # TEST-NET-1: never an address of this machine
    assert time.monotonic() - start < 10
    assert "in use" not in str(info.value) and len(str(info.value)) < 300


@pytest.mark.parametrize("port", [-1, 0, 65536, True, 80.5])
def test_a_port_outside_1_65535_is_a_parameter_error(port: object) -> None:
    with pytest.raises(up.ParameterError) as info:
        check_address("127.0.0.1", port)
    assert info.value.name == "port"


def test_cli_refuses_an_empty_host(capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.cli import main

    assert main(["view", "3ups_pu", "--host", ""]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "host" in err[0]


# ------------------------------------------------------------ item 7: meshes inside the model


def test_mesh_root_is_the_package_or_the_urdf_folder(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    (pkg / "urdf").mkdir(parents=True)
    (pkg / "package.xml").write_text("<package/>")
    urdf = pkg / "urdf" / "r.urdf"
    urdf.write_text("<robot/>")
    assert mesh_root(str(urdf)) == pkg.resolve()
    lone = tmp_path / "lone" / "r.urdf"
    lone.parent.mkdir()
    lone.write_text("<robot/>")
    assert mesh_root(str(lone)) == lone.parent.resolve()
    assert mesh_root("3ups_pu") is None


def test_meshes_outside_the_root_are_refused(tmp_path: Path) -> None:
    root = tmp_path / "model"
    (root / "meshes").mkdir(parents=True)
    inside = root / "meshes" / "a.stl"
    inside.write_text("solid a\nendsolid a\n")
    outside = tmp_path / "secret.stl"
    outside.write_text("solid secret\nendsolid secret\n")
    (root / "meshes" / "sneaky.stl").symlink_to(outside)
    assert check_mesh_file(str(inside), root=root.resolve(), source="r.urdf") == inside.resolve()
    for bad in (outside, root / "meshes" / "sneaky.stl", root / "meshes" / ".." / ".." / "secret.stl"):
        with pytest.raises(up.ModelFileError, match="outside") as info:
            check_mesh_file(str(bad), root=root.resolve(), source="r.urdf")
        assert info.value.path == "r.urdf"
    with pytest.raises(up.ModelFileError, match="outside"):
        check_mesh_file(str(inside), root=None, source="3ups_pu")


def _urdf_with_mesh(folder: Path, mesh: Path) -> Path:
    text = up.load("3ups_pu").urdf
    start = text.index("<visual>", text.index('<link name="platform"'))
    end = text.index("</visual>", start) + len("</visual>")
    visual = (f'<visual><origin xyz="0 0 0" rpy="0 0 0"/><geometry><mesh filename="{mesh}" '
              'scale="1 1 1"/></geometry></visual>')
    path = folder / "with_mesh.urdf"
    path.write_text(text[:start] + visual + text[end:])
    return path


def test_a_robot_naming_an_outside_mesh_is_refused_when_drawn(tmp_path: Path) -> None:
    from upspu_pin.viewer.scene import RobotShapes

    secret = tmp_path / "elsewhere" / "secret.stl"
    secret.parent.mkdir()
    secret.write_text("solid s\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                      "vertex 0 1 0\nendloop\nendfacet\nendsolid s\n")
    model = tmp_path / "model"
    model.mkdir()
    robot = up.load(str(_urdf_with_mesh(model, secret)))
    with pytest.raises(up.ModelFileError, match="refused mesh"):
        RobotShapes(robot)
    inside = model / "part.stl"
    inside.write_text(secret.read_text())
    shapes = RobotShapes(up.load(str(_urdf_with_mesh(model, inside))))
    assert [s.mesh_file for s in shapes.shapes if s.geometry == "mesh"] == [str(inside.resolve())]
