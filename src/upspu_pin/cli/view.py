"""``upspu-pin view``: the closed chain and its compliance ellipsoids in a meshcat viewer.

Without ``--html`` it prints the viewer's URL and serves until Ctrl-C (or
SIGTERM or SIGHUP), then stops the server. With ``--html FILE`` it writes a
self-contained page (animation included) and exits.

With ``--mount`` (:mod:`upspu_pin.cli.mount_options`) it draws the hybrid machine
(:class:`upspu_pin.viewer.hybrid_viewer.HybridViewer`): the parallel module,
the arm's meshes and the tool-tip compliance ellipsoids (``--ellipsoids``
and ``--sweep`` are for the parallel module alone).
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
import warnings
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from upspu_pin.cli.mount_options import add_mount_options, mounted, parse_arm_q
from upspu_pin.cli.options import (
    add_actuators,
    add_model,
    add_pose,
    load_model,
    number,
    parse_list,
    scalar_or_list,
)
from upspu_pin.description.axes import home_pose, parse_pose
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, ParameterError, format_bytes
from upspu_pin.io.streams import TERMINATING_SIGNALS
from upspu_pin.kinematics.inverse import inverse_kinematics
from upspu_pin.viewer.ellipsoids import ellipsoid_models
from upspu_pin.viewer.meshes import DISPLAY_TRIANGLES
from upspu_pin.viewer.server import DEFAULT_HOST, NonLocalHostWarning
from upspu_pin.viewer.sweep import parse_sweep

#: The largest ``--fps``.
MAX_FPS = 1000.0

if TYPE_CHECKING:
    from upspu_pin.hybrid.mount import HybridRobot
    from upspu_pin.viewer.viewer import Viewer


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Register the subcommand."""
    p = sub.add_parser(
        "view",
        help="show a pose and its compliance ellipsoids in a meshcat viewer",
        description="Draw the closed chain at passive coordinates --q (m, rad; angles also "
        "as 10deg) with the compliance ellipsoids of the chosen models, optionally animate a "
        "sweep, then serve on http://127.0.0.1 until Ctrl-C, or write a self-contained HTML file.",
    )
    add_model(p)
    p.add_argument("--front", metavar="FRONT.json",
                   help="draw a design of a Pareto front written by `upspu-pin optimize` "
                   "(its front.json; MODEL must be the front's variant), chosen with --index")
    p.add_argument("--index", type=int, metavar="I",
                   help="with --front: the design's index in the front (0 is the first row of front.csv)")
    add_pose(p, required=False, what="passive coordinates (default: the home pose)")
    p.add_argument("--ellipsoids", "--ellipsoid", dest="ellipsoids", action="append", default=[],
                   metavar="MODEL[,MODEL...]",
                   help="draw these models' ellipsoids: " + ", ".join(ellipsoid_models())
                   + " or all, comma-separated or repeated (--ellipsoid is the old name)")
    p.add_argument("--scale", metavar="S[,S_ROT]",
                   help="metres per unit of compliance: one value, or translational [N] and "
                   "rotational [N·m/rad]; default: the largest semi-axis of each kind is 0.3 m")
    p.add_argument("--sweep", metavar="AXIS=START:STOP:N",
                   help="animate one passive coordinate, e.g. z=0.2:1.2:51 or theta2=-10deg:10deg:21 "
                   "(AXIS: passive_pz, pz, z, passive_rx, rx, theta_x, theta2, ...); the others stay at --q; "
                   "the legend gives its range")
    p.add_argument("--max-frames", type=int, metavar="N",
                   help="raise the frame limit of --sweep on purpose (default 2000, or UPSPU_MAX_FRAMES)")
    p.add_argument("--fps", type=number, default=30.0,
                   help=f"animation frames per second, > 0 and <= {MAX_FPS:g} (default 30)")
    add_actuators(p)
    p.add_argument("--html", metavar="FILE", help="write a self-contained HTML file, print its size and exit "
                   f"(each mesh embedded once; over {DISPLAY_TRIANGLES} triangles decimated for display)")
    p.add_argument("--host", default=DEFAULT_HOST,
                   help="web server address (default 127.0.0.1; another address warns)")
    p.add_argument("--port", type=int,
                   help="web port (default: first free from 7000; a busy one is an error)")
    p.add_argument("--open", action="store_true", help="open the viewer in a web browser")
    add_mount_options(p, loads=False)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Draw, then serve or export."""
    robot = _front_robot(args) if args.front is not None or args.index is not None else load_model(args)
    q = _pose(robot, args.q)
    models = parse_list(args.ellipsoids, ellipsoid_models(), kind="ellipsoid model")
    scale = _scale(args.scale)
    if not 0 < args.fps <= MAX_FPS:
        raise ParameterError("--fps", args.fps, f"a number of frames per second > 0 and <= {MAX_FPS:g}")
    if args.port is not None and not 1 <= args.port <= 65535:
        raise ParameterError("port", args.port, "a TCP port number in 1..65535")
    hybrid = mounted(robot, args)
    if hybrid is not None:
        return _run_hybrid(hybrid, args, q, scale)
    path = parse_sweep(robot, args.sweep, max_frames=args.max_frames).path(q) if args.sweep else None
    for pose in [q] if path is None else path:  # refuse bad poses before starting a server
        inverse_kinematics(robot, pose)
    from upspu_pin.viewer.viewer import Viewer

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonLocalHostWarning)
        viewer = Viewer(robot, host=args.host, port=args.port,
                        k=scalar_or_list(args.k), c=scalar_or_list(args.c),
                        open_browser=args.open and not args.html,
                        offline=bool(args.html))  # --html: no server, no port
    for w in caught:
        if issubclass(w.category, NonLocalHostWarning):
            print(f"upspu-pin view: warning: {w.message}", file=sys.stderr)
    with viewer:
        if path is not None:
            viewer.animate(path, models=models, scale=scale, fps=args.fps, max_frames=args.max_frames)
        elif models:
            viewer.show_ellipsoids(q, models, scale=scale)
        else:
            viewer.display(q)
        if args.html:
            _wrote(viewer.static_html(args.html), viewer.decimated_meshes())
            return 0
        print(viewer.legend)
        _serve(viewer)
    print("viewer stopped", file=sys.stderr)
    return 0


def _run_hybrid(hybrid: HybridRobot, args: argparse.Namespace, q: list[float],
                scale: float | tuple[float, float] | None) -> int:
    """``--mount``: the hybrid machine and its tool-tip ellipsoids, served or written as HTML."""
    for option, value in (("--ellipsoids", args.ellipsoids), ("--sweep", args.sweep)):
        if value:
            raise ParameterError(option, value, "not with --mount (the hybrid view draws its tool-tip "
                                 "ellipsoids; ellipsoid models and sweeps are for the parallel module alone)")
    arm_q = parse_arm_q(hybrid, args.arm_q)
    k = scalar_or_list(args.k)
    from upspu_pin.hybrid.stiffness import tool_compliance
    from upspu_pin.viewer.hybrid_viewer import HybridViewer

    tool_compliance(hybrid, q, arm_q, k=k)  # refuse a bad pose before starting a server
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonLocalHostWarning)
        viewer = HybridViewer(hybrid, k=k, host=args.host, port=args.port,
                              open_browser=args.open and not args.html, offline=bool(args.html))
    for w in caught:
        if issubclass(w.category, NonLocalHostWarning):
            print(f"upspu-pin view: warning: {w.message}", file=sys.stderr)
    with viewer:
        viewer.show(q, arm_q, scale=scale)
        if args.html:
            _wrote(viewer.static_html(args.html), viewer.decimated_meshes())
            return 0
        print(viewer.legend)
        _serve(viewer.viewer)
    print("viewer stopped", file=sys.stderr)
    return 0


def _wrote(path: Path, decimated: dict[str, tuple[int, int]]) -> None:
    """Say what was written, how big it is, and which meshes are drawn decimated."""
    print(f"wrote {path} ({format_bytes(path.stat().st_size)})")
    if decimated:
        print(f"upspu-pin view: {len(decimated)} mesh file(s) drawn decimated for display: "
              + ", ".join(f"{Path(f).name} {loaded} -> {drawn} triangles"
                          for f, (loaded, drawn) in decimated.items()), file=sys.stderr)


def _serve(viewer: Viewer) -> None:
    """Print the URL, then sleep until Ctrl-C, SIGTERM or SIGHUP, or until the server dies.

    The signals only set a flag that the loop reads between sleeps: an exception raised
    by a signal handler can land anywhere, inside ``Popen.poll`` (of ``server.running``)
    too, between its lock's acquire and its ``try``; the lock then stays taken, and the
    server's stop (``Popen.wait``) waited for it forever.
    """
    received: list[int] = []

    def stop(signum: int, frame: FrameType | None) -> None:
        received.append(signum)

    previous = {signum: signal.signal(signum, stop) for signum in (signal.SIGINT, *TERMINATING_SIGNALS)}
    server = viewer.server
    try:
        print(f"serving the viewer at {viewer.url} (Ctrl-C to stop)", flush=True)
        while not received and (server is None or server.running):
            time.sleep(0.2)
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _pose(robot: Robot, values: list[str] | None) -> list[float]:
    """``--q`` in the one pose grammar; without it, the home pose (every axis unset)."""
    if values:
        return [float(v) for v in parse_pose(robot, values)]
    home = home_pose(robot)
    if home is None:
        raise ConfigurationError(None, f"--q with {robot.n} values ({', '.join(robot.passive_joints)}): "
                                 f"{robot.name} has no home pose")
    return [home[j] for j in robot.passive_joints]


def _scale(text: str | None) -> float | tuple[float, float] | None:
    if text is None:
        return None
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) not in (1, 2) or not all(0 < v < float("inf") for v in values):
        raise ParameterError("scale", text, "S or S_TRANSLATIONAL,S_ROTATIONAL, positive finite numbers")
    return values[0] if len(values) == 1 else (values[0], values[1])


def _front_robot(args: argparse.Namespace) -> Robot:
    """The design ``--index`` of the front ``--front``, loaded from its variant and parameters."""
    from upspu_pin.description.load import load
    from upspu_pin.design.results import front_design

    if args.front is None or args.index is None:
        raise ParameterError("--front/--index", args.front or args.index,
                             "both --front FRONT.json and --index I")
    if args.param:
        raise ParameterError("--param", " ".join(args.param),
                             "no --param with --front: the front's design sets every parameter")
    variant, params = front_design(args.front, args.index)
    if args.model != variant:
        raise ParameterError("MODEL", args.model, f"the front's variant, {variant}")
    return load(variant, **params)
