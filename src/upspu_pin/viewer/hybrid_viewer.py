"""The :class:`HybridViewer`: a parallel module with a serial arm, and the tool-tip compliance ellipsoids.

It draws into a :class:`~upspu_pin.viewer.viewer.Viewer` of the parallel
module (same server or offline recording, same camera rules, same HTML
export): the parallel module under ``robot/`` as that viewer draws it, the
arm's visuals under ``arm/`` (:mod:`upspu_pin.viewer.hybrid_scene`) and the
tool-tip compliance ellipsoids under ``tool_ellipsoids/{translational,
rotational}``, in :data:`~upspu_pin.viewer.hybrid_scene.TOOL_COLOR`,
centred at the tool tip. The camera frames the parallel module, the arm and
the ellipsoids together.

As the :class:`Viewer`, it computes everything first (the tool compliance
checks the pose) and draws only when that succeeded.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from types import TracebackType

import numpy as np

from upspu_pin.hybrid.kinematics import hybrid_configuration
from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.stiffness import ToolCompliance, tool_compliance
from upspu_pin.io.atomic import atomic_write_text
from upspu_pin.mechanics.actuators import DEFAULT_K, per_leg
from upspu_pin.viewer.ellipsoids import SCALE_UNITS, ComplianceEllipsoid, Scale
from upspu_pin.viewer.hybrid_scene import TOOL_COLOR, ArmShapes, tool_ellipsoids
from upspu_pin.viewer.legend import legend_html
from upspu_pin.viewer.meshes import decimated_meshes
from upspu_pin.viewer.paths import CompensationLike, PathLines
from upspu_pin.viewer.scene import local_transform, meshcat_object, points_of
from upspu_pin.viewer.server import DEFAULT_HOST, TIMEOUT
from upspu_pin.viewer.viewer import OPACITY, SEGMENTS, Viewer, _extent, _WireSphere


class HybridViewer:
    """A meshcat viewer of a hybrid machine: its pose and the tool-tip compliance ellipsoids.

    Attributes:
        hybrid: The machine.
        viewer: The parallel module's :class:`Viewer` it draws into.
        arm_shapes: The arm's shapes.
        compliance: The tool compliance drawn last, or None.
        ellipsoids: The tool ellipsoids drawn, or ``()``.
        arm_q: The arm joint values drawn last, or None.
    """

    def __init__(
        self,
        hybrid: HybridRobot,
        *,
        k: float | Sequence[float] = DEFAULT_K,
        host: str = DEFAULT_HOST,
        port: int | None = None,
        open_browser: bool = False,
        timeout: float = TIMEOUT,
        offline: bool = False,
    ) -> None:
        """Start (or record, with ``offline``) a viewer; see :class:`Viewer` for the arguments.

        Args:
            hybrid: The machine.
            k: Actuator stiffness of the parallel module [N/m] (its KCM uses c = 1/k).
            host: Address of the web server.
            port: Web port (None: the first free one from 7000).
            open_browser: Open the page in a web browser.
            timeout: Seconds to wait for the server.
            offline: Start no server: record the scene for :meth:`html` and :meth:`static_html`.

        Raises:
            ModelFileError: An arm mesh cannot be read, or lies outside the arm's folder.
            PortInUseError, ViewerError: As :class:`Viewer`.
        """
        self.hybrid = hybrid
        self.k = k
        self.arm_shapes = ArmShapes(hybrid)  # reads the meshes before any server starts
        c = (1.0 / per_leg("k", k, hybrid.parallel.m)).tolist()
        self.viewer = Viewer(hybrid.parallel, host=host, port=port, k=k, c=c, open_browser=open_browser,
                             timeout=timeout, offline=offline)
        self.compliance: ToolCompliance | None = None
        self.ellipsoids: tuple[ComplianceEllipsoid, ...] = ()
        self.arm_q: np.ndarray | None = None
        self._drawn: set[str] = set()

    @property
    def url(self) -> str:
        """The page to open in a browser."""
        return self.viewer.url

    @property
    def legend(self) -> str:
        """What is drawn, as text."""
        return "\n".join(self._legend_lines())

    def close(self) -> None:
        """Close the parallel module's viewer (and its server)."""
        self.viewer.close()

    def __enter__(self) -> HybridViewer:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def show(
        self,
        q: Sequence[float] | np.ndarray,
        arm_q: Sequence[float] | np.ndarray,
        *,
        ellipsoids: bool = True,
        scale: Scale = None,
    ) -> ToolCompliance:
        """Draw the machine at passive coordinates ``q`` and arm values ``arm_q``, and its tool ellipsoids.

        Args:
            q: Passive coordinates [m, rad].
            arm_q: Arm joint values [rad or m].
            ellipsoids: Draw the tool-tip compliance ellipsoids.
            scale: As for :meth:`Viewer.show_ellipsoids`; None: the largest
                semi-axis of each kind is 0.3 m.

        Returns:
            The tool compliance at this pose.

        Raises:
            ConfigurationError, JointLimitError, UnreachablePoseError,
            SingularConfigurationError: The pose is refused; nothing changes.
        """
        tc = tool_compliance(self.hybrid, q, arm_q, k=self.k)
        pose = hybrid_configuration(self.hybrid, q, arm_q)
        drawn = tool_ellipsoids(tc, scale=scale) if ellipsoids else ()
        placements = self.arm_shapes.placements(pose.q)
        viewer = self.viewer
        with viewer._talking():
            parallel = viewer.display(pose.q_passive)
            vis = viewer._vis
            for shape, M in zip(self.arm_shapes.shapes, placements):
                node = vis["arm"][shape.path]
                if shape.path not in self._drawn:
                    node["shape"].set_object(*meshcat_object(shape))
                    node["shape"].set_transform(local_transform(shape))
                    self._drawn.add(shape.path)
                node.set_transform(M)
            self._draw_ellipsoids(drawn)
            extent = [points_of(viewer.shapes, [parallel]), self.arm_shapes.extent(pose.q),
                      _extent(drawn, {}), tc.tool_position[None, :]]
            viewer._frame_view(np.vstack(extent))
        self.compliance, self.ellipsoids, self.arm_q = tc, drawn, pose.arm_q
        return tc

    def show_paths(self, result: CompensationLike, *, scale: float | None = None) -> PathLines:
        """Draw the machine at the first target and a compensated tool-tip path (:meth:`Viewer.show_paths`).

        Args:
            result: An ``upspu_pin.accuracy.Compensation`` of this machine (its
                ``targets`` are passive then arm coordinates).
            scale: How many times to enlarge the deflections; None: automatic.

        Raises:
            ParameterError: A bad scale or result.
            ConfigurationError, JointLimitError, UnreachablePoseError: The first target is refused.
        """
        first = np.asarray(result.targets)[0]
        n = self.hybrid.parallel.n
        self.show(first[:n], first[n:], ellipsoids=False)
        return self.viewer.show_paths(result, scale=scale)

    def decimated_meshes(self) -> dict[str, tuple[int, int]]:
        """The mesh files drawn decimated for display (the module's and the arm's; see :class:`Viewer`)."""
        return self.viewer.decimated_meshes() | decimated_meshes(self.arm_shapes.shapes)

    def static_html(self, path: str | os.PathLike[str], *, legend: bool = True) -> Path:
        """Write a self-contained HTML file of the scene (no server, no network needed).

        Raises:
            OutputError: The file cannot be written.
        """
        atomic_write_text(path, self.html(legend=legend))
        return Path(path)

    def html(self, *, legend: bool = True) -> str:
        """The self-contained HTML page of the scene, with the hybrid's legend."""
        text = self.viewer.html(legend=False)
        if legend:
            box = legend_html(self._legend_lines(), ())
            head, sep, tail = text.rpartition("</body>")
            text = head + box + sep + tail if sep else text + box
        return text

    def _draw_ellipsoids(self, ellipsoids: tuple[ComplianceEllipsoid, ...]) -> None:
        import meshcat.geometry as g

        vis = self.viewer._vis
        if not ellipsoids:
            vis["tool_ellipsoids"].delete()
            self._drawn = {p for p in self._drawn if not p.startswith("tool_ellipsoids/")}
            return
        for e in ellipsoids:
            name = f"tool_ellipsoids/{e.kind}"
            if name not in self._drawn:
                opacity = OPACITY[e.kind]
                material = g.MeshBasicMaterial(color=TOOL_COLOR, opacity=opacity, transparent=opacity < 1,
                                               wireframe=True)
                vis[name]["shape"].set_object(_WireSphere(SEGMENTS[e.kind]), material)
                self._drawn.add(name)
            vis[name].set_transform(e.transform())

    def _legend_lines(self) -> list[str]:
        hybrid = self.hybrid
        lines = self.viewer._legend_lines()[:1]
        lines[0] = lines[0].replace(hybrid.parallel.name, hybrid.name, 1)
        if self.arm_q is not None:
            lines[0] += "; " + ", ".join(f"{j} = {v:.6g} {u}" for j, v, u in
                                         zip(hybrid.arm_joints, self.arm_q, hybrid.arm_units))
        if self.ellipsoids:
            lines.append(
                f"tool-tip compliance ellipsoids (#{TOOL_COLOR:06x}) at the tool tip, axes parallel to the "
                "world: semi-axes = eigenvalues of the translational [m/N] (dense wireframe) and rotational "
                "[rad/(N·m)] (faint) blocks of C = C_parallel + C_arm, times the scale")
            scales = {e.kind: e.scale for e in self.ellipsoids}
            lines.append("scale: " + ", ".join(f"{k} {v:.4g} {SCALE_UNITS[k]}" for k, v in scales.items()))
            lines += [f"{e.kind}: {e.shape}, eigenvalues " + ", ".join(f"{v:.4g}" for v in e.eigenvalues)
                      + f" {e.units}" for e in self.ellipsoids]
        paths = self.viewer.paths
        return lines + (paths.legend_lines() if paths is not None else [])

    def __repr__(self) -> str:
        return f"HybridViewer({self.hybrid.name!r}, url={self.url!r})"
