"""The :class:`Viewer`: the closed chain and its compliance ellipsoids in meshcat.

Meshcat tree (each node can be toggled in the viewer's controls):
``robot/...`` (see :mod:`upspu_pin.viewer.scene`) and
``ellipsoids/<model>/{translational, rotational}`` (see
:mod:`upspu_pin.viewer.ellipsoids` for the definition drawn).

Ellipsoids are wireframes, so that nested ones show through each other:
translational ones dense and opaque, rotational ones sparse and faint. Each
model's mesh is turned about its own polar axis by a third of the meridian
spacing (a rotation that maps the ellipsoid onto itself), so that two models
that coincide (TSM and KCM when k = 1/c) interleave their lines and both
colours show. While ellipsoids are drawn, the platform is see-through.

With more than one model, the models stand side by side, left and right of
the robot (``ellipsoids/<model>`` is shifted along the screen's horizontal by
:attr:`Viewer.offsets`, one slot of ``SLOT`` times the largest semi-axis per
model, the robot in slot 0): a nested or coinciding ellipsoid would
otherwise hide inside another, or inside the platform. Each is still the
compliance at the platform centre; the legend says so. One model is drawn
at the platform centre.

``Viewer(robot, offline=True)`` records the scene in memory
(:mod:`upspu_pin.viewer.offline`): :meth:`Viewer.html` and
:meth:`Viewer.static_html` work, and no server, process or port is used.

Every drawing method computes everything first (inverse kinematics, stiffness)
and sends to meshcat only when that succeeded: a pose that cannot be reached
is refused with the core's error and the viewer keeps its last good pose.
"""

from __future__ import annotations

import contextlib
import io
import os
import warnings
import webbrowser
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from upspu_pin.batch.budget import check_frames
from upspu_pin.description.robot import Robot
from upspu_pin.errors import ConfigurationError, ViewerError
from upspu_pin.io.atomic import atomic_write_text
from upspu_pin.kinematics.inverse import ClosedChainPose, inverse_kinematics
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K
from upspu_pin.viewer.ellipsoids import (
    MIN_RADIUS,
    ComplianceEllipsoid,
    Scale,
    cartesian_compliances,
    check_models,
    ellipsoid_models,
    ellipsoids_from_compliances,
    model_color,
    resolve_scale,
)
from upspu_pin.viewer.legend import legend_html, legend_lines
from upspu_pin.viewer.meshes import decimated_meshes
from upspu_pin.viewer.offline import RecordingWindow, meshcat_page_commands, scene_page
from upspu_pin.viewer.paths import PATH_COLORS, CompensationLike, PathLines, compensation_lines
from upspu_pin.viewer.scene import (
    CAMERA_DIRECTION,
    CameraView,
    RobotShapes,
    camera_view,
    local_transform,
    meshcat_object,
    points_of,
)
from upspu_pin.viewer.server import DEFAULT_HOST, TIMEOUT, MeshcatServer

#: Opacity of the two kinds of ellipsoid (wireframe lines).
OPACITY: dict[str, float] = {"translational": 1.0, "rotational": 0.45}
#: Meridians (and parallels) of each kind's wireframe.
SEGMENTS: dict[str, int] = {"translational": 24, "rotational": 12}
#: Each model's turn about the mesh's polar axis, in meridian spacings.
PHASE: dict[str, float] = {"tsm": 0.0, "kcm": 1 / 3, "dsm": 2 / 3}


def _phase(model: str) -> float:
    """The turn of ``model``'s wireframe: :data:`PHASE`, or spread by the model's place in the registry."""
    if model in PHASE:
        return PHASE[model]
    names = check_models(ellipsoid_models())
    return (names.index(model) / len(names)) % 1.0 if model in names else 0.5
#: Opacity of the platform while ellipsoids are drawn.
SEE_THROUGH = 0.35
#: Width of each model's slot, in largest semi-axes of the ellipsoids drawn.
SLOT = 2.2


class Viewer:
    """A meshcat viewer of one robot: its pose, compliance ellipsoids and animated paths.

    Example:
        >>> viewer = up.Viewer(up.load("3ups_pu"))          # doctest: +SKIP
        >>> viewer.show_ellipsoids((0.66, 0.174533, 0.0))   # doctest: +SKIP
        >>> print(viewer.url)                               # doctest: +SKIP

    Attributes:
        robot: The robot.
        server: The server process this viewer started, or None when attached.
        pose: The last pose drawn, or None.
        ellipsoids: The ellipsoids drawn, or ``()``.
        k: Actuator stiffness for TSM and DSM [N/m].
        c: Actuator compliance for KCM [m/N].
    """

    def __init__(
        self,
        robot: Robot,
        *,
        host: str = DEFAULT_HOST,
        port: int | None = None,
        zmq_url: str | None = None,
        k: float | Sequence[float] = DEFAULT_K,
        c: float | Sequence[float] = DEFAULT_C,
        open_browser: bool = False,
        timeout: float = TIMEOUT,
        offline: bool = False,
    ) -> None:
        """Start a meshcat server (or attach to one, or record offline) and draw nothing yet.

        Args:
            robot: The robot.
            host: Address of the web server (127.0.0.1; another warns).
            port: Web port; None takes the first free one from 7000, a busy
                one raises :class:`~upspu_pin.errors.PortInUseError`.
            zmq_url: Attach to the running server with this ZMQ address
                instead of starting one (``host`` and ``port`` are then unused).
            k: Actuator stiffness for TSM and DSM [N/m].
            c: Actuator compliance for KCM [m/N].
            open_browser: Open the viewer's page in a web browser.
            timeout: Seconds to wait for the server.
            offline: Start no server and bind no port: record the scene in
                memory for :meth:`html` and :meth:`static_html` only
                (``host``, ``port``, ``zmq_url`` and ``open_browser`` are unused).

        Raises:
            PortInUseError: ``port`` is busy.
            ViewerError: The server cannot be started or reached.
        """
        self.robot = robot
        self.k, self.c = k, c
        self.shapes = RobotShapes(robot)
        self.offline = offline
        self.server = None if zmq_url is not None or offline else MeshcatServer(
            host=host, port=port, timeout=timeout)
        try:
            self._vis = _offline() if offline else _connect(
                zmq_url or self.server.zmq_url, timeout)  # type: ignore[union-attr]
        except BaseException:
            if self.server is not None:
                self.server.close()
            raise
        self.pose: ClosedChainPose | None = None
        self.ellipsoids: tuple[ComplianceEllipsoid, ...] = ()
        self._models: tuple[str, ...] = ()
        self._scales: dict[str, float] | None = None
        self._drawn: set[str] = set()
        self._framed = False
        self._animated = False
        self._frames, self._fps = 0, 30.0
        self._path: np.ndarray | None = None
        self.camera: CameraView | None = None
        #: Where each model's ellipsoids stand beside the robot, by model name [m].
        self.offsets: dict[str, np.ndarray] = {}
        self.paths: PathLines | None = None
        self._see_through = False
        if open_browser and not offline:
            webbrowser.open(self.url, new=2)

    # ------------------------------------------------------------------ state
    @property
    def url(self) -> str:
        """The page to open in a browser (``about:blank`` for an offline viewer)."""
        return str(self._vis.url())

    @property
    def zmq_url(self) -> str:
        """The server's ZMQ address (for ``Viewer(robot, zmq_url=...)``)."""
        return str(self._vis.window.zmq_url)

    @property
    def legend(self) -> str:
        """What is drawn, as text (colours, scales, degenerate axes)."""
        return "\n".join(self._legend_lines())

    def close(self) -> None:
        """Disconnect, and stop the server if this viewer started it (idempotent)."""
        socket = getattr(getattr(self._vis, "window", None), "zmq_socket", None)
        if socket is not None and not socket.closed:
            socket.close(linger=0)
        if self.server is not None:
            self.server.close()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"Viewer({self.robot.name!r}, url={self.url!r})"

    # ------------------------------------------------------------------ drawing
    def display(self, q: Sequence[float] | np.ndarray) -> ClosedChainPose:
        """Draw the closed chain at passive coordinates ``q``.

        The full configuration comes from :func:`upspu_pin.inverse_kinematics`:
        base, passive leg, platform and both parts of every UPS leg. Shown
        ellipsoids move along, with the same models and scales.

        Args:
            q: Passive coordinates [m, rad], in ``robot.passive_joints`` order.

        Returns:
            The pose drawn.

        Raises:
            ConfigurationError, JointLimitError, UnreachablePoseError,
            SingularConfigurationError: The pose is refused; nothing changes.
        """
        pose = inverse_kinematics(self.robot, q)
        ellipsoids: tuple[ComplianceEllipsoid, ...] = ()
        if self._models:
            ellipsoids = self._ellipsoids_at(pose, self._models, self._scales)
        with self._talking():
            self._stop_animation()
            self._draw_pose(pose, ellipsoids)
            if self._models:
                self._draw_ellipsoids(ellipsoids)
        return pose

    def show_ellipsoids(
        self,
        q: Sequence[float] | np.ndarray,
        models: Sequence[str] = ("kcm", "dsm"),
        *,
        scale: Scale = None,
    ) -> tuple[ComplianceEllipsoid, ...]:
        """Draw the pose ``q`` and the compliance ellipsoids of ``models`` at its platform centre.

        Each model has its colour (``ellipsoids.COLORS``) and its meshcat paths
        ``ellipsoids/<model>/translational`` (dense wireframe) and
        ``.../rotational`` (sparse, faint wireframe). Semi-axes: ``max(scale * eigenvalue, min_radius)``
        along the eigenvectors of the block (see :mod:`upspu_pin.viewer.ellipsoids`).

        Args:
            q: Passive coordinates [m, rad].
            models: Any of ``"tsm"``, ``"kcm"``, ``"dsm"``; empty hides them.
            scale: One scale for both kinds, a pair (translational [N],
                rotational [N·m/rad]), or None: the largest semi-axis of each
                kind over ``models`` is drawn ``AUTO_SIZE`` (0.3 m) long.

        Returns:
            The ellipsoids drawn (translational then rotational, per model).

        Raises:
            UnknownNameError: A model name is unknown.
            ConfigurationError, JointLimitError, UnreachablePoseError,
            SingularConfigurationError: The pose is refused; nothing changes.
        """
        names = check_models(models)
        pose = inverse_kinematics(self.robot, q)
        ellipsoids = self._ellipsoids_at(pose, names, None, scale=scale) if names else ()
        with self._talking():
            self._stop_animation()
            self.offsets = _offsets(names, [ellipsoids])
            self._draw_pose(pose, ellipsoids)
            self._models = names
            self._scales = _scales_of(ellipsoids)
            self._draw_ellipsoids(ellipsoids)
        return ellipsoids

    def show_paths(self, result: CompensationLike, *, scale: float | None = None) -> PathLines:
        """Draw a compensated path: the target, the deflected path (scaled up) and the commanded one.

        Meshcat paths ``paths/target`` (blue), ``paths/deflected`` (red) and
        ``paths/commanded`` (green); see :mod:`upspu_pin.viewer.paths`. The
        robot is drawn at the first target when no pose is drawn yet (for a
        hybrid machine's result, the parallel module at its passive coordinates).

        Args:
            result: An ``upspu_pin.accuracy.Compensation`` (anything with its
                ``target_points``, ``command_points``, ``uncompensated`` and ``point``).
            scale: How many times to enlarge the deflections; None: automatic.

        Returns:
            The lines drawn, with their scale.

        Raises:
            ParameterError: A bad scale or result; nothing changes.
        """
        import meshcat.geometry as g

        lines = compensation_lines(result, scale=scale)
        pose = self.pose
        if pose is None:
            pose = inverse_kinematics(self.robot, np.asarray(result.targets)[0, :self.robot.n])
        with self._talking():
            if self.pose is None:
                self._draw_pose(pose)
            self._vis["paths"].delete()
            for name, points in lines.lines.items():
                material = g.LineBasicMaterial(color=PATH_COLORS[name], linewidth=3)
                self._vis["paths"][name].set_object(g.Line(g.PointsGeometry(points.T.copy()), material))
            self._frame_view(np.vstack([points_of(self.shapes, [pose]), *lines.lines.values()]))
        self.paths = lines
        return lines

    def hide_ellipsoids(self) -> None:
        """Remove every ellipsoid."""
        with self._talking():
            self._models, self._scales, self.offsets = (), None, {}
            self._draw_ellipsoids(())

    def animate(
        self,
        q_path: Sequence[Sequence[float]] | np.ndarray,
        *,
        models: Sequence[str] | None = None,
        scale: Scale = None,
        fps: float = 30.0,
        play: bool = True,
        repetitions: int = 1,
        max_frames: int | None = None,
    ) -> tuple[ClosedChainPose, ...]:
        """Play a path of poses as a meshcat animation, pose and ellipsoids together.

        Frame ``i`` is ``q_path[i]``, at ``fps`` frames per second. The scene
        outside the animation shows the first pose. With ``scale=None`` the
        scales are chosen over the whole path (the largest semi-axis over
        all frames is ``AUTO_SIZE``), so that sizes compare between frames.

        Args:
            q_path: (N, n) passive coordinates [m, rad], N >= 1.
            models: Ellipsoid models; None keeps those shown now.
            scale: As for :meth:`show_ellipsoids`.
            fps: Frames per second [1/s].
            play: Start playing at once.
            repetitions: How many times to play.
            max_frames: The frame limit (None: ``UPSPU_MAX_FRAMES`` or 2,000).

        Returns:
            The poses, one per frame.

        Raises:
            ConfigurationError: ``q_path`` is not (N, n).
            SizeLimitError: N is above the frame limit.
            JointLimitError, UnreachablePoseError, SingularConfigurationError:
                A frame is refused (the error notes which); nothing changes.
        """
        path = np.asarray(q_path, dtype=float)
        if path.ndim != 2 or path.shape[0] < 1 or path.shape[1] != self.robot.n:
            raise ConfigurationError(q_path, f"an (N, {self.robot.n}) array of passive coordinates")
        check_frames(path.shape[0], max_frames=max_frames)
        names = self._models if models is None else check_models(models)
        poses, compliances = [], []
        for i, q in enumerate(path):
            with _frame_note(i, q):
                poses.append(inverse_kinematics(self.robot, q))
                if names:
                    compliances.append(cartesian_compliances(self.robot, q, models=names, k=self.k, c=self.c))
        scales = resolve_scale(scale, [C for frame in compliances for C in frame.values()])
        frames: list[tuple[ComplianceEllipsoid, ...]] = []
        for pose, comp in zip(poses, compliances):
            previous = {(e.model, e.kind): e for e in frames[-1]} if frames else None
            frames.append(ellipsoids_from_compliances(comp, _center(pose, self), scales, previous=previous))
        from meshcat.animation import Animation

        offsets = _offsets(names, frames)
        extent = np.vstack([points_of(self.shapes, poses), *(_extent(f, offsets) for f in frames)])
        animation = Animation(default_framerate=fps)
        for i, pose in enumerate(poses):
            with animation.at_frame(self._vis, i) as frame:
                for shape, M in zip(self.shapes.shapes, self.shapes.placements(pose)):
                    _animate_node(frame["robot"][shape.path], M)
                for e in frames[i] if frames else ():
                    _animate_node(frame["ellipsoids"][e.model][e.kind], e.transform())
        with self._talking():
            self._stop_animation()
            self._frame_view(extent)  # the whole path is on screen
            self._draw_pose(poses[0])
            self._models, self._scales = names, (scales if names else None)
            self.offsets = offsets
            self._draw_ellipsoids(frames[0] if frames else ())
            self._vis.set_animation(animation, play=play, repetitions=repetitions)
            self._animated = True
            self._frames, self._fps = len(poses), float(fps)
            self._path = np.array([p.q_passive for p in poses])
        return tuple(poses)

    # ------------------------------------------------------------------ export
    def static_html(self, path: str | os.PathLike[str], *, legend: bool = True) -> Path:
        """Write a self-contained HTML file of the scene, animation included.

        The file embeds meshcat's JavaScript and every drawing command, each
        long payload (a mesh) once (:mod:`upspu_pin.viewer.offline`); it needs
        no server and no network. With ``legend`` a box at the top left says
        what is drawn.

        Returns:
            The path written.

        Raises:
            OutputError: The file cannot be written.
        """
        text = self.html(legend=legend)
        atomic_write_text(path, text)
        return Path(path)

    def decimated_meshes(self) -> dict[str, tuple[int, int]]:
        """The mesh files drawn decimated for display: ``{file: (triangles loaded, triangles drawn)}``."""
        return decimated_meshes(self.shapes.shapes)

    def html(self, *, legend: bool = True) -> str:
        """The self-contained HTML page of the scene (see :meth:`static_html`)."""
        with self._talking():
            text = str(self._vis.static_html())
        if not self.offline:  # the server's page embeds each mesh once per node: write ours
            text = scene_page(meshcat_page_commands(text))
        if legend:
            box = legend_html(self._legend_lines(), self.ellipsoids)
            head, sep, tail = text.rpartition("</body>")
            text = head + box + sep + tail if sep else text + box
        return text

    def jupyter_cell(self, height: int = 400) -> Any:
        """The live viewer for a notebook cell (an iframe on :attr:`url`), with the legend.

        An offline viewer has no live page: it gives :meth:`render_static`.
        """
        from IPython.display import HTML  # type: ignore[attr-defined]

        if self.offline:
            return self.render_static(height)
        return HTML(  # type: ignore[no-untyped-call]
            f'<div style="height:{int(height)}px;width:100%;resize:both;overflow:hidden">'
            f'<iframe src="{self.url}" style="width:100%;height:100%;border:none"></iframe></div>'
            + self._legend_block()
        )

    def render_static(self, height: int = 400) -> Any:
        """A snapshot of the scene for a notebook cell, that needs no server (an iframe srcdoc)."""
        from IPython.display import HTML  # type: ignore[attr-defined]

        doc = self.html(legend=False).replace("&", "&amp;").replace('"', "&quot;")
        return HTML(  # type: ignore[no-untyped-call]
            f'<div style="height:{int(height)}px;width:100%;resize:both;overflow:hidden">'
            f'<iframe srcdoc="{doc}" style="width:100%;height:100%;border:none"></iframe></div>'
            + self._legend_block()
        )

    def _repr_html_(self) -> str:
        return str(self.jupyter_cell().data)

    # ------------------------------------------------------------------ internals
    def _legend_lines(self) -> list[str]:
        lines = legend_lines(self.robot.name, self.pose, self.ellipsoids, self.robot.passive.units,
                             frames=self._frames, fps=self._fps, path=self._path)
        return lines + (self.paths.legend_lines() if self.paths is not None else [])

    def _legend_block(self) -> str:
        import html

        return "<pre style='white-space:pre-wrap;font-size:11px'>" + html.escape(self.legend) + "</pre>"

    @contextlib.contextmanager
    def _talking(self) -> Iterator[None]:
        import zmq

        try:
            yield
        except zmq.error.ZMQError as exc:
            raise ViewerError(self.zmq_url, f"the server does not answer ({exc})") from exc

    def _ellipsoids_at(
        self, pose: ClosedChainPose, names: tuple[str, ...], scales: dict[str, float] | None,
        *, scale: Scale = None,
    ) -> tuple[ComplianceEllipsoid, ...]:
        compliances = cartesian_compliances(self.robot, pose.q_passive, models=names, k=self.k, c=self.c)
        if scales is None:
            scales = resolve_scale(scale, list(compliances.values()))
        return ellipsoids_from_compliances(compliances, _center(pose, self), scales, min_radius=MIN_RADIUS)

    def _draw_pose(self, pose: ClosedChainPose, ellipsoids: tuple[ComplianceEllipsoid, ...] = ()) -> None:
        vis = self._vis
        placements = self.shapes.placements(pose)
        if not self._framed:
            self._frame_view(np.vstack([points_of(self.shapes, [pose]), _extent(ellipsoids, self.offsets)]))
        for shape, M in zip(self.shapes.shapes, placements):
            node = vis["robot"][shape.path]
            if shape.path not in self._drawn:
                self._set_shape(shape)
                node["shape"].set_transform(local_transform(shape))
                self._drawn.add(shape.path)
            node.set_transform(M)
        self.pose = pose

    def _set_shape(self, shape: Any) -> None:
        """Send a shape's geometry; the platform is see-through while ellipsoids are drawn."""
        see_through = self._see_through and shape.path.startswith("platform/")
        geometry, material = meshcat_object(shape, opacity=SEE_THROUGH if see_through else None)
        self._vis["robot"][shape.path]["shape"].set_object(geometry, material)

    def _draw_ellipsoids(self, ellipsoids: tuple[ComplianceEllipsoid, ...]) -> None:
        import meshcat.geometry as g

        keep = {f"{e.model}/{e.kind}" for e in ellipsoids}
        for name in sorted(p for p in self._drawn if p.startswith("ellipsoids/")):
            if name.removeprefix("ellipsoids/") not in keep:
                self._vis[name].delete()
                self._drawn.discard(name)
        for e in ellipsoids:
            name = f"ellipsoids/{e.model}/{e.kind}"
            node = self._vis[name]
            if name not in self._drawn:
                opacity = OPACITY[e.kind]
                material = g.MeshBasicMaterial(
                    color=model_color(e.model), opacity=opacity, transparent=opacity < 1, wireframe=True
                )
                node["shape"].set_object(_WireSphere(SEGMENTS[e.kind]), material)
                node["shape"].set_transform(_turn(_phase(e.model) * 2 * np.pi / SEGMENTS[e.kind]))
                self._drawn.add(name)
            node.set_transform(e.transform())
        for model in dict.fromkeys(e.model for e in ellipsoids):
            shift = np.eye(4)
            shift[:3, 3] = self.offsets.get(model, np.zeros(3))
            self._vis["ellipsoids"][model].set_transform(shift)
        if not ellipsoids:
            self._vis["ellipsoids"].delete()
        self.ellipsoids = ellipsoids
        if bool(ellipsoids) != self._see_through:
            self._see_through = bool(ellipsoids)
            for shape in self.shapes.shapes:
                if shape.path.startswith("platform/") and shape.path in self._drawn:
                    self._set_shape(shape)

    def _frame_view(self, points: np.ndarray) -> None:
        """Aim the camera at ``points`` (N, 3) [m]; light background, no grid (it would cut the robot).

        Meshcat 0.3.2's camera always looks at the origin, so the scene is shifted instead.
        """
        vis = self._vis
        view = camera_view(points)
        self.camera = view
        shift = np.eye(4)
        shift[:3, 3] = -view.target
        vis.set_transform(shift)
        vis["/Grid"].set_property("visible", False)
        vis["/Axes"].set_property("visible", False)
        vis["/Cameras/default"].set_transform(np.eye(4))
        camera = vis["/Cameras/default/rotated/<object>"]
        x, y, z = (float(v) for v in view.position - view.target)
        camera.set_property("position", [x, z, -y])  # the camera's parent frame is y-up
        camera.set_property("fov", view.fov)
        vis["/Background"].set_property("top_color", [1.0, 1.0, 1.0])
        vis["/Background"].set_property("bottom_color", [0.88, 0.9, 0.93])
        self._framed = True

    def _stop_animation(self) -> None:
        if self._animated:
            from meshcat.animation import Animation

            self._vis.set_animation(Animation(), play=False)
            self._animated = False
            self._frames, self._path = 0, None


def _center(pose: ClosedChainPose, viewer: Viewer) -> np.ndarray:
    """The platform centre P at ``pose`` [m] (world)."""
    return viewer.shapes.platform_center(pose)


def _extent(ellipsoids: tuple[ComplianceEllipsoid, ...], offsets: dict[str, np.ndarray]) -> np.ndarray:
    """Corners (N, 3) of boxes around the drawn ellipsoids [m] (each the cube of its largest semi-axis)."""
    if not ellipsoids:
        return np.empty((0, 3))
    return np.vstack([e.center + offsets.get(e.model, 0.0) + s * float(e.radii.max())
                      for e in ellipsoids for s in (-1.0, 1.0)])


def _offsets(
    models: Sequence[str], frames: Sequence[tuple[ComplianceEllipsoid, ...]]
) -> dict[str, np.ndarray]:
    """Each model's shift [m]: side by side along the screen's horizontal, left and right of the robot."""
    largest = max((float(e.radii.max()) for frame in frames for e in frame), default=0.0)
    if len(models) < 2 or largest <= 0:
        return {}
    view = np.asarray(CAMERA_DIRECTION, dtype=float)
    right = np.cross([0.0, 0.0, 1.0], view)
    right /= np.linalg.norm(right)
    left = len(models) // 2
    slots = [*range(-left, 0), *range(1, len(models) - left + 1)]  # slot 0 is the robot's
    return {m: k * SLOT * largest * right for m, k in zip(models, slots)}


def _turn(angle: float) -> np.ndarray:
    """Rotation (4, 4) about y, the polar axis of three.js spheres [rad]."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s, 0.0], [0.0, 1.0, 0.0, 0.0], [-s, 0.0, c, 0.0], [0.0, 0.0, 0.0, 1.0]])


class _WireSphere:
    """A unit sphere with ``segments`` meridians and parallels (meshcat's Sphere has 20)."""

    def __new__(cls, segments: int) -> Any:
        import meshcat.geometry as g

        class Sphere(g.Sphere):  # type: ignore[misc]
            def lower(self, object_data: Any) -> dict[str, Any]:
                data: dict[str, Any] = super().lower(object_data)
                data["widthSegments"] = data["heightSegments"] = segments
                return data

        return Sphere(1.0)


def _offline() -> Any:
    """A meshcat Visualizer on a :class:`RecordingWindow` (imports meshcat, opens no socket)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)  # meshcat's zmq.eventloop import
        import meshcat.visualizer
    return meshcat.visualizer.Visualizer(window=RecordingWindow())


def _scales_of(ellipsoids: tuple[ComplianceEllipsoid, ...]) -> dict[str, float] | None:
    if not ellipsoids:
        return None
    return {e.kind: e.scale for e in ellipsoids}


def _animate_node(frame: Any, M: np.ndarray) -> None:
    """Position, quaternion and scale tracks for a placement T·R·diag(s)."""
    scale = np.linalg.norm(M[:3, :3], axis=0)
    rigid = M.copy()
    rigid[:3, :3] = M[:3, :3] / scale
    frame.set_transform(rigid)
    frame.set_property("scale", "vector3", [float(s) for s in scale])


@contextlib.contextmanager
def _frame_note(i: int, q: np.ndarray) -> Iterator[None]:
    try:
        yield
    except Exception as exc:
        if hasattr(exc, "add_note"):
            exc.add_note(f"(frame {i} of the path, q = {q.tolist()})")
        raise


def _connect(zmq_url: str, timeout: float) -> Any:
    """A meshcat Visualizer on ``zmq_url``, with send/receive timeouts (imports meshcat)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)  # meshcat's zmq.eventloop import
            import meshcat.visualizer
        import zmq
    except ImportError as exc:  # pragma: no cover - meshcat is a dependency
        raise ViewerError(zmq_url, "meshcat is not installed: pip install 'meshcat>=0.3.2'") from exc
    probe: Any = zmq.Context.instance().socket(zmq.REQ)
    probe.setsockopt(zmq.LINGER, 0)
    probe.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    try:
        probe.connect(zmq_url)
        probe.send(b"url")
        probe.recv()
    except zmq.error.ZMQError as exc:
        raise ViewerError(zmq_url, f"no meshcat server answers ({exc})") from exc
    finally:
        probe.close(linger=0)
    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL on connection
        vis = meshcat.visualizer.Visualizer(zmq_url=zmq_url)
    socket = vis.window.zmq_socket
    socket.setsockopt(zmq.LINGER, 0)
    socket.setsockopt(zmq.RCVTIMEO, int(timeout * 1000))
    socket.setsockopt(zmq.SNDTIMEO, int(timeout * 1000))
    return vis
