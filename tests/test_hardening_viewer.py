"""Issue 11, items 6 and 7: the viewer's Host check, its --host checks, and meshes it may embed."""

from __future__ import annotations

import base64
import os
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import umsgpack

import upspu_pin as up
from upspu_pin.viewer import meshes as mesh_module
from upspu_pin.viewer.bridge import host_allowed, host_name
from upspu_pin.viewer.meshes import decimate, screen_mesh_files, vertex_normals
from upspu_pin.viewer.offline import page_commands, scene_page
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


@pytest.mark.slow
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


# ------------------------------------------------------------ issue 23: meshes read safely, embedded once

_ARM = """<robot name="one">
  <link name="base"/>
  <link name="l1"><visual><geometry><mesh filename="{mesh}"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""


def _arm_urdf(folder: Path, mesh: str) -> Path:
    urdf = folder / "arm" / "arm.urdf"
    urdf.parent.mkdir(parents=True, exist_ok=True)
    urdf.write_text(_ARM.format(mesh=mesh))
    return urdf


def _fifo(folder: Path) -> Path:
    path = folder / "arm" / "pipe.stl"
    path.parent.mkdir(parents=True, exist_ok=True)
    os.mkfifo(path)
    return path


@pytest.mark.parametrize("how", ["dev-zero", "link-to-dev-zero", "fifo", "folder"])
def test_a_non_regular_mesh_file_is_refused_naming_it(tmp_path: Path, how: str,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.cli import main

    if how == "dev-zero":
        urdf, named = _arm_urdf(tmp_path, "/dev/zero"), "/dev/zero"
    elif how == "link-to-dev-zero":
        urdf = _arm_urdf(tmp_path, "zero.stl")
        (urdf.parent / "zero.stl").symlink_to("/dev/zero")
        named = str(urdf.parent / "zero.stl")
    elif how == "fifo":
        named = str(_fifo(tmp_path))  # assimp would wait for a writer for ever
        urdf = _arm_urdf(tmp_path, "pipe.stl")
    else:
        urdf = _arm_urdf(tmp_path, "meshes.stl")
        (urdf.parent / "meshes.stl").mkdir()
        named = str(urdf.parent / "meshes.stl")
    out = tmp_path / "x.html"
    start = time.monotonic()
    code = main(["view", "3ups_pu", "--mount", str(urdf), "--arm-q", "0.1", "--joint-stiffness", "3",
                 "--html", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and time.monotonic() - start < 60
    assert err.count("\n") == 1 and "refused mesh" in err and named in err, err
    assert "assimp" not in err and "regular file" in err and not out.exists()


def test_a_robot_urdf_naming_dev_zero_is_refused_not_drawn_as_primitives(tmp_path: Path) -> None:
    from upspu_pin.viewer.scene import RobotShapes

    robot = up.load(str(_urdf_with_mesh(tmp_path, Path("/dev/zero"))))
    with pytest.raises(up.ModelFileError, match=r"refused mesh '/dev/zero'.*character device") as info:
        RobotShapes(robot)
    assert info.value.path == robot.source


def test_a_mesh_file_over_the_limit_is_refused_before_it_is_read(tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    urdf = _arm_urdf(tmp_path, "big.stl")
    (urdf.parent / "big.stl").write_text("solid a\n" + "x" * 300 + "\nendsolid a\n")
    monkeypatch.setattr(mesh_module, "MAX_MESH_BYTES", 200)
    with pytest.raises(up.ModelFileError, match=r"big\.stl.*more than the 200") as info:
        screen_mesh_files(urdf.read_text(), [str(urdf.parent)], source=str(urdf))
    assert info.value.path == str(urdf)
    screen_mesh_files(urdf.read_text(), [str(urdf.parent)], source=str(urdf), max_bytes=10_000)


def _sphere(n: int) -> tuple[np.ndarray, np.ndarray]:
    """A UV sphere of radius 0.1 m with about 2 n^2 triangles (outward, counter-clockwise)."""
    theta, phi = np.meshgrid(np.linspace(0, np.pi, n + 1), np.linspace(0, 2 * np.pi, n + 1), indexing="ij")
    v = 0.1 * np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)], -1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return v.reshape(-1, 3), faces


@pytest.mark.slow
@pytest.mark.parametrize("budget", [50, 500, 5000])
def test_decimation_keeps_the_shape_within_the_budget(budget: int) -> None:
    vertices, faces = _sphere(120)  # 28,800 triangles
    kept_v, kept_f = decimate(vertices, faces, max_triangles=budget)
    assert 0 < len(kept_f) <= budget
    assert len(np.unique(kept_f)) == len(kept_v) and kept_f.min() == 0  # every vertex used, none missing
    a, b, c = kept_f.T
    assert np.all((a != b) & (b != c) & (a != c))
    assert len(np.unique(np.sort(kept_f, axis=1), axis=0)) == len(kept_f)
    radius = np.linalg.norm(kept_v, axis=1)  # a cluster's mean lies just inside the sphere
    assert radius.max() <= 0.1 + 1e-12 and radius.min() > 0.1 * (0.7 if budget == 50 else 0.95)
    normals = vertex_normals(kept_v, kept_f)  # still facing outwards
    assert np.all(np.einsum("ij,ij->i", normals, kept_v / radius[:, None]) > 0.5)
    again = decimate(vertices, faces, max_triangles=budget)
    np.testing.assert_array_equal(again[0], kept_v)
    np.testing.assert_array_equal(again[1], kept_f)


def test_a_mesh_within_the_budget_is_drawn_as_loaded() -> None:
    vertices, faces = _sphere(10)
    kept_v, kept_f = decimate(vertices, faces, max_triangles=len(faces))
    np.testing.assert_array_equal(kept_v, vertices)
    np.testing.assert_array_equal(kept_f, faces)


@pytest.fixture(scope="module")
def head_page() -> tuple[str, list[bytes], object]:
    import math

    from upspu_pin.viewer.hybrid_viewer import HybridViewer

    head = up.mount(up.load("3ups_pu"), "asr_twodof", at=(0, -0.18, 0, -math.pi / 2, math.pi / 2, 0),
                    joint_stiffness=30.0)
    with HybridViewer(head, k=1e5, offline=True) as viewer:
        viewer.show((0.66, math.radians(10), 0.0), (0.3, 0.6))
        recorded = viewer.viewer._vis.window.commands()
        return viewer.html(), recorded, viewer


@pytest.mark.slow
def test_the_hybrid_page_embeds_each_mesh_once_and_is_small(
        head_page: tuple[str, list[bytes], object]) -> None:
    """The README's hybrid example: 37 MB before (three meshes embedded twice or three times, undecimated)."""
    import json
    import re

    page, recorded, viewer = head_page
    assert len(page) < 5_000_000
    assert page_commands(page) == recorded  # the browser gets the recorded bytes, in order
    shared = json.loads(re.search(r"var upspuShared = (\[[^\]]*\]);", page).group(1))  # type: ignore[union-attr]
    assert len(set(shared)) == len(shared)
    meshes = [c for c in map(umsgpack.unpackb, recorded) if c["type"] == "set_object"
              and c["path"].startswith("/meshcat/arm/")]
    positions = [c["object"]["geometries"][0]["data"]["attributes"]["position"]["array"].data for c in meshes]
    assert len(positions) == 7 and len(set(positions)) == 4  # 7 links, 4 mesh files
    table = {base64.b64decode(p) for p in shared}
    assert all(p in table for p in positions)
    shapes = viewer.arm_shapes.shapes  # type: ignore[attr-defined]
    assert max(len(s.mesh.faces) for s in shapes) <= mesh_module.DISPLAY_TRIANGLES
    assert any(s.mesh.decimated for s in shapes)


def test_a_page_rebuilds_any_commands_exactly() -> None:
    long = bytes(range(256)) * 20
    blobs = [umsgpack.packb(c) for c in (
        {"type": "delete", "path": "/a"},
        {"type": "set_object", "path": "/b", "data": [long, "é" * 3000, umsgpack.Ext(0x17, long)]},
        {"type": "set_object", "path": "/c", "data": {"x": long, "y": long + b"z"}},
    )]
    page = scene_page(blobs)
    assert page_commands(page) == blobs
    assert len(page) < len(scene_page([])) + 2.5 * len(long) + 12_000  # long embedded once, not 4 times


def test_view_html_says_how_big_the_page_is(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.batch.budget import format_bytes
    from upspu_pin.cli import main

    out = tmp_path / "p.html"
    assert main(["view", "3ups_pu", "--html", str(out)]) == 0
    assert capsys.readouterr().out == f"wrote {out} ({format_bytes(out.stat().st_size)})\n"


def test_view_help_gives_each_option_its_own_example(capsys: pytest.CaptureFixture[str]) -> None:
    from upspu_pin.cli import main

    assert main(["view", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    k = text[text.index("--k K [K ...] actuator stiffness"):]
    c = text[text.index("--c C [C ...] actuator compliance"):]
    assert "(--k 1000 1200 900)" in k[:200] and "(--c " in c[:200] and "--k" not in c[:200]
