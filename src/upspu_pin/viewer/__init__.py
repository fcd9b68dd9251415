"""The meshcat viewer: closed-chain poses, compliance ellipsoids, animations, static HTML.

:class:`Viewer` talks to a meshcat server process bound to 127.0.0.1
(:mod:`upspu_pin.viewer.server`); meshcat itself is imported only when a
viewer is created. The ellipsoid geometry (:mod:`upspu_pin.viewer.ellipsoids`)
is plain numpy and needs no server.
"""

from upspu_pin.viewer.ellipsoids import (
    AUTO_SIZE,
    COLORS,
    ComplianceEllipsoid,
    cartesian_compliances,
    compliance_ellipsoids,
)
from upspu_pin.viewer.hybrid_viewer import HybridViewer
from upspu_pin.viewer.server import MeshcatServer, NonLocalHostWarning
from upspu_pin.viewer.sweep import Sweep, parse_sweep, parse_value, resolve_axis
from upspu_pin.viewer.viewer import Viewer

__all__ = [
    "AUTO_SIZE",
    "COLORS",
    "ComplianceEllipsoid",
    "HybridViewer",
    "MeshcatServer",
    "NonLocalHostWarning",
    "Sweep",
    "Viewer",
    "cartesian_compliances",
    "compliance_ellipsoids",
    "parse_sweep",
    "parse_value",
    "resolve_axis",
]
