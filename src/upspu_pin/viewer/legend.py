"""The viewer's legend: what is drawn, in which colour, at which scale, what is degenerate.

Meshcat 0.3.2 cannot draw text in its page, so the legend is text (printed
by the CLI, shown under the viewer in Jupyter) and an HTML box laid over the
scene in static HTML exports.
"""

from __future__ import annotations

import html
from collections.abc import Sequence

import numpy as np

from upspu_pin.kinematics.inverse import ClosedChainPose
from upspu_pin.viewer.ellipsoids import COLORS, SCALE_UNITS, ComplianceEllipsoid

DEFINITION = (
    "Compliance ellipsoids at the platform centre (axes parallel to the world): semi-axes = "
    "eigenvalues of the 3x3 translational [m/N] (opaque) or rotational [rad/(N·m)] (translucent) "
    "block of the 6x6 Cartesian compliance (TSM, DSM: Js C Js^T) x scale, along its eigenvectors. "
    "Zero-compliance axes (rigid passive leg) are drawn {thin:g} mm thin: a disc or a needle."
)


def legend_lines(
    robot_name: str,
    pose: ClosedChainPose | None,
    ellipsoids: Sequence[ComplianceEllipsoid],
    units: Sequence[str],
    *,
    frames: int = 0,
    fps: float = 30.0,
) -> list[str]:
    """The legend as lines of text (``frames`` > 0 for an animation)."""
    head = robot_name
    if pose is not None:
        head += " at " + ", ".join(
            f"{j} = {v:.6g} {u}" for j, v, u in zip(pose.passive_joints, pose.q_passive, units))
    lines = [head]
    if frames:
        lines.append(f"animation: {frames} frames at {fps:g} fps; the values below are for frame 0")
    if not ellipsoids:
        return lines
    thin = 1000 * min(float(e.radii.min()) for e in ellipsoids)
    lines.append(DEFINITION.format(thin=thin))
    scales = {e.kind: e.scale for e in ellipsoids}
    lines.append("scale: " + ", ".join(f"{k} {v:.4g} {SCALE_UNITS[k]}" for k, v in scales.items()))
    for model in dict.fromkeys(e.model for e in ellipsoids):
        parts = [
            f"{e.kind}: {e.shape}, eigenvalues "
            + ", ".join(f"{v:.4g}" for v in e.eigenvalues) + f" {e.units}"
            for e in ellipsoids if e.model == model
        ]
        lines.append(f"{model.upper()} (#{COLORS[model]:06x}) " + "; ".join(parts))
    same = _coincide(ellipsoids, "tsm", "kcm")
    if same:
        lines.append("TSM and KCM coincide here (KCM = Js C_TSM Js^T when k = 1/c): one hides the other")
    return lines


def _coincide(ellipsoids: Sequence[ComplianceEllipsoid], a: str, b: str) -> bool:
    first = [e.transform() for e in ellipsoids if e.model == a]
    second = [e.transform() for e in ellipsoids if e.model == b]
    return bool(first) and len(first) == len(second) and all(
        np.allclose(x, y, rtol=1e-6, atol=1e-9) for x, y in zip(first, second))


def legend_html(lines: Sequence[str], ellipsoids: Sequence[ComplianceEllipsoid]) -> str:
    """The legend as an HTML box (bottom left of the page), with colour swatches."""
    rows = []
    for line in lines:
        swatch = ""
        for e in ellipsoids:
            if line.startswith(f"{e.model.upper()} (#"):
                swatch = (f'<span style="display:inline-block;width:0.9em;height:0.9em;'
                          f'background:#{COLORS[e.model]:06x};margin-right:0.4em"></span>')
        rows.append(f"<div>{swatch}{html.escape(line)}</div>")
    return (
        '<div id="upspu-legend" style="position:fixed;left:8px;bottom:8px;max-width:55%;'
        "font:11px/1.3 sans-serif;color:#222;background:rgba(255,255,255,0.85);"
        'padding:6px 8px;border-radius:4px;pointer-events:none">' + "".join(rows) + "</div>"
    )
