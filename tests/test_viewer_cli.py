"""``upspu-pin view``: HTML export, errors, serving until Ctrl-C, busy ports."""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import urllib.request
from pathlib import Path

import pytest

from upspu_pin.cli import main
from upspu_pin.viewer.offline import page_commands

PAPER = ["--q", "0.66", "0.174533", "0"]


def test_html_export(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out.html"
    assert main(["view", "3ups_pu", *PAPER, "--ellipsoid", "all", "--html", str(out)]) == 0
    text = out.read_text()
    assert text.lstrip().startswith("<!DOCTYPE html>") and "MeshCat.Viewer" in text
    assert "DSM (#2ca02c)" in text and "passive_pz = 0.66 m" in text
    assert "wrote" in capsys.readouterr().out


@pytest.mark.slow
def test_sweep_export_with_degrees(tmp_path: Path) -> None:
    out = tmp_path / "sweep.html"
    args = ["view", "3ups_pu", "--q", "0.66", "10deg", "0", "--ellipsoid", "kcm",
            "--sweep", "theta_y=-10deg:10deg:5", "--scale", "300,0.5", "--html", str(out)]
    assert main(args) == 0
    assert "5 frames" in out.read_text()


@pytest.mark.parametrize(("args", "code", "message"), [
    (["--sweep", "theta9=0:1:3"], 2, "unknown passive coordinate 'theta9'"),
    (["--sweep", "z=0.2:1.2"], 2, "START:STOP:COUNT"),
    (["--sweep", "z=0.05:1.2:5"], 2, "passive_pz = 0.05 is outside"),
    (["--q", "0.66", "10m", "0"], 2, "an angle in rad"),
    (["--q", "0.66", "0"], 2, "3 values"),
    (["--q", "1.5", "1.0", "1.0"], 1, "pose unreachable"),
    (["--scale", "a,b"], 2, "scale"),
])
def test_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], code: int,
                message: str) -> None:
    out = tmp_path / "x.html"
    assert main(["view", "3ups_pu", *args, "--html", str(out)]) == code
    assert message in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_html_binds_no_port(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """``view --html`` writes the page with no server: no bind, no listen, no process."""
    import zmq

    def refuse(*args: object, **kwargs: object) -> None:
        raise AssertionError(f"view --html tried to open a port or start a process: {args!r}")

    monkeypatch.setattr(socket.socket, "bind", refuse)
    monkeypatch.setattr(socket.socket, "listen", refuse)
    monkeypatch.setattr(zmq.Socket, "bind", refuse)
    monkeypatch.setattr(subprocess.Popen, "__init__", refuse)
    monkeypatch.setattr("upspu_pin.viewer.server.MeshcatServer.__init__", refuse)
    out = tmp_path / "out.html"
    args = ["view", "3ups_pu", *PAPER, "--ellipsoid", "all", "--sweep", "z=0.4:0.8:3", "--html", str(out)]
    assert main(args) == 0
    text = out.read_text()
    assert "MeshCat.Viewer" in text and "3 frames" in text


@pytest.mark.slow
def test_html_page_is_the_servers(robots: dict, tmp_path: Path) -> None:
    """The offline page holds exactly the drawing commands a meshcat server would hand out."""
    from upspu_pin.viewer import Viewer

    robot = robots["3ups_pu"]
    pages = []
    for offline in (True, False):
        with Viewer(robot, offline=offline) as v:
            v.show_ellipsoids((0.66, 0.174533, 0.0), ("kcm", "dsm"))
            pages.append(v.html())
    blobs = [page_commands(page) for page in pages]
    assert len(blobs[0]) > 50
    uuid = re.compile(rb"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")
    decoded = [[uuid.sub(b"U", b) for b in page] for page in blobs]
    assert decoded[0] == decoded[1]


@pytest.mark.slow
def test_non_local_host_warns(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    # Pretend 127.0.0.1 is not loopback, so that no test listens on a public address.
    monkeypatch.setattr("upspu_pin.viewer.server.is_loopback", lambda host: False)
    monkeypatch.setattr("upspu_pin.cli.view._serve", lambda viewer: None)  # serve no time
    assert main(["view", "3ups_pu"]) == 0
    assert "warning: the meshcat viewer listens on 127.0.0.1" in capsys.readouterr().err


@pytest.mark.slow
def test_busy_port(capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        assert main(["view", "3ups_pu", "--port", str(port)]) == 1
    assert f"port {port} is already in use" in capsys.readouterr().err


def test_a_signal_while_serving_raises_nowhere(capsys: pytest.CaptureFixture[str]) -> None:
    """Ctrl-C, SIGTERM and SIGHUP while serving set a flag; no exception lands inside the server's poll.

    An exception raised by a handler could land inside ``Popen.poll`` (of the
    server's ``running``) between its lock's acquire and its ``try``: the lock
    stayed taken, and stopping the server (``Popen.wait``) hung until the test's
    15 s timeout (seen once under load). The fake server runs the handler in
    force from within ``running``, as a signal arriving there would.
    """
    from upspu_pin.cli import view
    from upspu_pin.io.streams import TERMINATING_SIGNALS

    before = {s: signal.getsignal(s) for s in (signal.SIGINT, *TERMINATING_SIGNALS)}
    for signum in before:
        raised: list[BaseException] = []

        class Server:
            calls = 0

            @property
            def running(self) -> bool:
                Server.calls += 1
                if Server.calls == 2:
                    handler = signal.getsignal(signum)
                    assert callable(handler), handler
                    try:
                        handler(signum, None)
                    except BaseException as exc:  # what a signal would raise here
                        raised.append(exc)
                        raise
                assert Server.calls <= 3, "the loop went on after the signal"
                return True

        class Viewer:
            server = Server()
            url = "http://127.0.0.1:1/static/"

        try:
            view._serve(Viewer())  # type: ignore[arg-type]
        except BaseException as exc:
            raised.append(exc)
        assert not raised, (signal.Signals(signum).name, raised)
        assert "serving the viewer at" in capsys.readouterr().out
        assert {s: signal.getsignal(s) for s in before} == before  # the handlers are put back


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_serves_until_interrupted(sig: signal.Signals) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "upspu_pin", "view", "3ups_pu", "--ellipsoid", "kcm"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        url = ""
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.startswith("serving the viewer at "):
                url = line.split()[4]
                break
        assert url.startswith("http://127.0.0.1:"), url
        with urllib.request.urlopen(url, timeout=5) as response:
            assert response.status == 200 and b"meshcat" in response.read().lower()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=15)
        assert proc.returncode == 0, err
        assert "viewer stopped" in err
        with pytest.raises(OSError):
            urllib.request.urlopen(url, timeout=2)
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait()
