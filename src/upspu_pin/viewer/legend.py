"""The viewer's legend: what is drawn, in which colour, at which scale, what is degenerate.

Meshcat 0.3.2 cannot draw text in its page, so the legend is text (printed
by the CLI, shown under the viewer in Jupyter) and an HTML box laid over the
scene in static HTML exports: a one-line box in the top left corner (the
camera keeps the robot in the middle of the page), with the colours of the
models; a click opens the full text.
"""

from __future__ import annotations

import html
from collections.abc import Sequence

import numpy as np

from upspu_pin.kinematics.inverse import ClosedChainPose
from upspu_pin.viewer.ellipsoids import SCALE_UNITS, ComplianceEllipsoid, model_color

DEFINITION = (
    "Compliance ellipsoids at the platform centre (axes parallel to the world): semi-axes = "
    "eigenvalues of the 3x3 translational [m/N] (dense wireframe) or rotational [rad/(N·m)] "
    "(sparse, faint wireframe) block of the 6x6 Cartesian compliance (TSM, DSM: Js C Js^T) x scale, "
    "along its eigenvectors. Zero-compliance axes (rigid passive leg) are drawn {thin:g} mm thin: "
    "a disc or a needle.{side}"
)

SIDE_BY_SIDE = (
    " The models stand side by side, left and right of the robot (left to right in the order listed), "
    "so that none hides inside another or the platform; each is the compliance at the platform centre."
)


def legend_lines(
    robot_name: str,
    pose: ClosedChainPose | None,
    ellipsoids: Sequence[ComplianceEllipsoid],
    units: Sequence[str],
    *,
    frames: int = 0,
    fps: float = 30.0,
    path: np.ndarray | None = None,
) -> list[str]:
    """The legend as lines of text (``frames`` > 0 for an animation).

    For an animation, ``path`` (frames, n) holds its passive coordinates: the
    first line gives each coordinate that changes as its range over the
    animation (``passive_pz = 0.2 to 1.2 m``), never one frame's value as if
    it were the animation's; the eigenvalues are frame 0's, and say so.
    """
    head = robot_name
    named = [] if pose is None else list(zip(pose.passive_joints, pose.q_passive, units))
    changing = [path is not None and np.ptp(path[:, i]) > 0 for i in range(len(named))]
    if pose is not None:
        head += " at " + ", ".join(_value(j, v, u, path[:, i] if changing[i] and path is not None else None)
                                   for i, (j, v, u) in enumerate(named))
    lines = [head]
    if frames:
        first = ", ".join(f"{j} = {v:.6g} {u}" for (j, v, u), c in zip(named, changing) if c)
        lines.append(f"animation: {frames} frames at {fps:g} fps; the values below are for frame 0"
                     + (f" ({first})" if first else ""))
    if not ellipsoids:
        return lines
    thin = 1000 * min(float(e.radii.min()) for e in ellipsoids)
    several = len({e.model for e in ellipsoids}) > 1
    lines.append(DEFINITION.format(thin=thin, side=SIDE_BY_SIDE if several else ""))
    scales = {e.kind: e.scale for e in ellipsoids}
    lines.append("scale: " + ", ".join(f"{k} {v:.4g} {SCALE_UNITS[k]}" for k, v in scales.items()))
    for model in dict.fromkeys(e.model for e in ellipsoids):
        parts = [
            f"{e.kind}: {e.shape}, eigenvalues "
            + ", ".join(f"{v:.4g}" for v in e.eigenvalues) + f" {e.units}"
            for e in ellipsoids if e.model == model
        ]
        lines.append(f"{model.upper()} (#{model_color(model):06x}) " + "; ".join(parts))
    same = _coincide(ellipsoids, "tsm", "kcm")
    if same:
        lines.append("TSM and KCM coincide here (KCM = Js C_TSM Js^T when k = 1/c)")
    return lines


def _value(joint: str, value: float, unit: str, values: np.ndarray | None) -> str:
    """``joint = value unit``; over an animation (``values``), ``joint = first to last unit``."""
    if values is None:
        return f"{joint} = {value:.6g} {unit}"
    steps = np.diff(values)
    if np.all(steps >= 0) or np.all(steps <= 0):
        return f"{joint} = {values[0]:.6g} to {values[-1]:.6g} {unit}"
    return f"{joint} between {values.min():.6g} and {values.max():.6g} {unit}"


def _coincide(ellipsoids: Sequence[ComplianceEllipsoid], a: str, b: str) -> bool:
    first = [e.transform() for e in ellipsoids if e.model == a]
    second = [e.transform() for e in ellipsoids if e.model == b]
    return bool(first) and len(first) == len(second) and all(
        np.allclose(x, y, rtol=1e-6, atol=1e-9) for x, y in zip(first, second))


def legend_html(lines: Sequence[str], ellipsoids: Sequence[ComplianceEllipsoid]) -> str:
    """The legend as an HTML box (top left, one line and the models' colours; a click shows all)."""
    swatches = "".join(
        f'<span style="display:inline-block;width:0.9em;height:0.9em;background:#{model_color(m):06x};'
        f'margin:0 0.25em 0 0.6em;vertical-align:-0.1em"></span>{m.upper()}'
        for m in dict.fromkeys(e.model for e in ellipsoids))
    rows = [f"<div>{html.escape(line)}</div>" for line in lines[1:]]
    head = html.escape(lines[0]) if lines else ""
    return (
        '<details id="upspu-legend" style="position:fixed;left:6px;top:6px;max-width:34%;'
        "font:10px/1.3 sans-serif;color:#222;background:rgba(255,255,255,0.8);"
        'padding:3px 6px;border-radius:3px">'
        f'<summary style="cursor:pointer">{head}{swatches}</summary>' + "".join(rows) + "</details>"
    )
