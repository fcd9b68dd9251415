r"""Compliance ellipsoids: the geometry the viewer draws, as plain numpy.

The definition drawn, for each model and each 3 × 3 diagonal block
:math:`C_b` of the 6 × 6 Cartesian compliance (``LOCAL_WORLD_ALIGNED`` at the
platform centre P, rows [linear; angular]):

* translational block :math:`C_{tt}` = rows/columns (x, y, z) [m/N];
* rotational block :math:`C_{rr}` = rows/columns (theta_x, theta_y, theta_z) [rad/(N·m)];
* with :math:`C_b = R \,\mathrm{diag}(\lambda)\, R^T` (eigenvalues
  :math:`\lambda_1 \ge \lambda_2 \ge \lambda_3 \ge 0`, R right-handed), the
  ellipsoid is centred at P, its axes are the columns of R (world frame) and
  its drawn semi-axes are :math:`r_i = \max(s \lambda_i, r_{min})` [m], with
  ``s`` the scale of the block's kind.

The coupling blocks :math:`C_{tr}` are not drawn. An eigenvalue at most
``rtol`` times the block's largest is *degenerate* (a rigid passive leg
allows no deflection along it): its axis is drawn at ``min_radius``, so the
ellipsoid becomes a thin disc (one such axis) or a needle (two), never
hidden.

The Cartesian compliance of each model: the KCM's own 6 × 6 ``C``; for the
TSM and the DSM, :math:`J_s C J_s^T` with their n × n compliance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.kinematics.inverse import socket_points
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, platform_jacobian
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K
from upspu_pin.mechanics.small_linalg import symmetrize
from upspu_pin.stiffness import registry
from upspu_pin.stiffness.models import MODEL_NAMES, stiffness_models
from upspu_pin.stiffness.registry import ModelParameters

#: The two blocks drawn, and the rows of the 6 × 6 compliance they take.
KINDS: dict[str, slice] = {"translational": slice(0, 3), "rotational": slice(3, 6)}
#: Units of the eigenvalues of each kind.
UNITS: dict[str, str] = {"translational": "m/N", "rotational": "rad/(N·m)"}
#: Units of the scale of each kind (metres drawn per unit of compliance).
SCALE_UNITS: dict[str, str] = {"translational": "N", "rotational": "N·m/rad"}
#: Colour of each of the paper's models (0xRRGGBB), the same for both of its ellipsoids.
COLORS: dict[str, int] = {"tsm": 0x9467BD, "kcm": 0xD62728, "dsm": 0x2CA02C}
#: Colours of the other registered models, in order of registration.
#: (No orange: the passive column is drawn orange.)
PALETTE = (0x1F77B4, 0x8C564B, 0xE377C2, 0x17BECF, 0xBCBD22, 0x7F7F7F)


def ellipsoid_models() -> tuple[str, ...]:
    """The models that have a Cartesian compliance to draw: every registered one."""
    return registry.model_names()


def model_color(name: str) -> int:
    """The colour of model ``name`` (0xRRGGBB): its own, or the palette's by registration order."""
    if name in COLORS:
        return COLORS[name]
    others = [m for m in registry.model_names() if m not in COLORS]
    return PALETTE[others.index(name) % len(PALETTE)] if name in others else PALETTE[-1]
#: With ``scale=None``, the largest semi-axis of each kind is drawn this long [m].
AUTO_SIZE = 0.3
#: Drawn radius of a degenerate (or tiny) axis [m].
MIN_RADIUS = 0.006
#: Relative size below which an eigenvalue counts as degenerate.
RTOL = 1e-9

Scale = float | tuple[float, float] | None


@dataclass(frozen=True)
class ComplianceEllipsoid:
    """One drawn compliance ellipsoid.

    Attributes:
        model: A registered model (``"tsm"``, ``"kcm"``, ``"dsm"``, ...).
        kind: ``"translational"`` or ``"rotational"``.
        center: The platform centre P in the world frame [m], (3,).
        eigenvalues: Eigenvalues of the block, largest first [m/N or rad/(N·m)], (3,).
        axes: (3, 3) rotation whose columns are the unit eigenvectors, in the
            world frame (the block is expressed in axes parallel to it).
        scale: Metres drawn per unit of compliance [N or N·m/rad].
        radii: Drawn semi-axes ``max(scale * eigenvalues, min_radius)`` [m], (3,).
        degenerate: For each axis, whether its eigenvalue is degenerate.
        units: Units of ``eigenvalues``.
        frame: The frame the compliance is expressed in.
    """

    model: str
    kind: str
    center: np.ndarray
    eigenvalues: np.ndarray
    axes: np.ndarray
    scale: float
    radii: np.ndarray
    degenerate: tuple[bool, bool, bool]
    units: str
    frame: str = CARTESIAN_FRAME

    @property
    def shape(self) -> str:
        """``"ellipsoid"``, ``"disc"``, ``"needle"`` or ``"point"`` (0 to 3 degenerate axes)."""
        return ("ellipsoid", "disc", "needle", "point")[sum(self.degenerate)]

    def pose(self) -> np.ndarray:
        """The rigid placement T(center)·R, (4, 4): the ellipsoid's own frame in the world."""
        M = np.eye(4)
        M[:3, :3] = self.axes
        M[:3, 3] = self.center
        return M

    def transform(self) -> np.ndarray:
        r"""The matrix that maps the unit sphere onto the ellipsoid, (4, 4).

        :math:`M = T(P)\, R\, \mathrm{diag}(r)`: scale in the ellipsoid's own
        axes, then rotate, then translate (the order three.js can decompose).
        """
        M = self.pose()
        M[:3, :3] = self.axes * self.radii
        return M


def cartesian_compliances(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    models: Sequence[str] = ("kcm", "dsm"),
    k: float | Sequence[float] = DEFAULT_K,
    c: float | Sequence[float] = DEFAULT_C,
    parameters: ModelParameters | None = None,
) -> dict[str, np.ndarray]:
    """The 6 × 6 Cartesian compliance of each model at passive coordinates ``q``.

    The paper's three come from one :func:`upspu_pin.stiffness_models` call;
    any other registered model from its own per-pose function
    (:mod:`upspu_pin.stiffness.registry`), a model in passive coordinates
    mapped to the platform as Js C Jsᵀ.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        models: Registered model names (``"tsm"``, ``"kcm"``, ``"dsm"``, ``"ksm"``, ...).
        k: Actuator stiffness [N/m].
        c: Actuator compliance for the KCM [m/N].
        parameters: The other models' parameters (passive leg, links, load); their ``k``
            and ``c`` are replaced by these ``k`` and ``c``.

    Returns:
        Model name to (6, 6) compliance, rows and columns (x, y, z, theta_x,
        theta_y, theta_z) in ``LOCAL_WORLD_ALIGNED`` at the platform centre.

    Raises:
        UnknownNameError: A model name is not registered.
        JointLimitError, UnreachablePoseError, SingularConfigurationError:
            From :func:`upspu_pin.stiffness_models`.
    """
    names = check_models(models)
    sm = stiffness_models(robot, q, k=k, c=c)
    Js = platform_jacobian(robot, sm.q).Js
    out: dict[str, np.ndarray] = {}
    given = dataclasses.replace(parameters or ModelParameters(), k=k, c=c)
    for name in names:
        if name == "kcm":
            out[name] = sm.kcm.C
        elif name in MODEL_NAMES:
            joint = sm.tsm if name == "tsm" else sm.dsm
            out[name] = Js @ joint.C @ Js.T
        else:
            spec = registry.get(name)
            out[name] = spec.cartesian_compliance(robot, sm.q, spec.evaluate(robot, sm.q, given))
    return out


def check_models(models: Sequence[str]) -> tuple[str, ...]:
    """Lower-cased model names, checked and without repeats.

    Raises:
        UnknownNameError: A name is not registered (:func:`ellipsoid_models`).
    """
    if isinstance(models, str):
        models = (models,)
    out: list[str] = []
    known = registry.model_names()
    for name in models:
        low = name.lower() if isinstance(name, str) else None
        if low not in known:
            raise UnknownNameError("stiffness model", str(name), known)
        if low not in out:
            out.append(low)
    return tuple(out)


def resolve_scale(
    scale: Scale, compliances: Sequence[np.ndarray], *, size: float = AUTO_SIZE
) -> dict[str, float]:
    """The scale of each kind: given, or chosen so the largest semi-axis is ``size``.

    Args:
        scale: One value for both kinds, a pair (translational [N],
            rotational [N·m/rad]), or None for automatic.
        compliances: The (6, 6) compliances that will be drawn with it (for
            ``None``; for an animation, all of its frames).
        size: The automatic size of the largest semi-axis of each kind [m].

    Raises:
        ParameterError: A scale is not a positive finite number.
    """
    if scale is None:
        out = {}
        for kind, rows in KINDS.items():
            largest = max(
                (float(np.linalg.eigvalsh(symmetrize(C[rows, rows]))[-1]) for C in compliances),
                default=0.0,
            )
            out[kind] = size / largest if largest > 0 else 1.0
        return out
    pair = (scale, scale) if isinstance(scale, (int, float)) else tuple(scale)
    if len(pair) != 2 or not all(np.isfinite(s) and s > 0 for s in pair):
        raise ParameterError("scale", scale, "a positive number, or a pair (translational, rotational)")
    return {"translational": float(pair[0]), "rotational": float(pair[1])}


def ellipsoid_from_block(
    block: np.ndarray,
    *,
    model: str,
    kind: str,
    center: np.ndarray,
    scale: float,
    min_radius: float = MIN_RADIUS,
    rtol: float = RTOL,
    previous: np.ndarray | None = None,
) -> ComplianceEllipsoid:
    """The ellipsoid of one 3 × 3 compliance block (see the module's definition).

    Args:
        block: (3, 3) symmetric positive semi-definite compliance.
        model: The model's name.
        kind: ``"translational"`` or ``"rotational"``.
        center: Where to draw it [m].
        scale: Metres per unit of compliance.
        min_radius: Drawn radius of degenerate or tiny axes [m].
        rtol: Eigenvalues at most ``rtol`` times the largest are degenerate.
        previous: Axes (3, 3) of the same ellipsoid in the previous frame of
            an animation: the signs of the new axes follow them, so that
            the rotation does not jump.

    Raises:
        ParameterError: ``block`` is not a finite symmetric 3 × 3 matrix.
    """
    if not (0 <= min_radius < float("inf")):  # False for NaN
        raise ParameterError("min_radius", min_radius, "a finite radius >= 0 [m]")
    C = np.asarray(block, dtype=float)
    finite = C.shape == (3, 3) and bool(np.all(np.isfinite(C)))
    if not finite or not np.allclose(C, C.T, atol=1e-12 + 1e-9 * float(np.abs(C).max())):
        raise ParameterError("block", C.tolist(), "a finite symmetric 3 x 3 compliance")
    lam, vec = np.linalg.eigh(symmetrize(C))
    lam, vec = lam[::-1], vec[:, ::-1]  # largest first
    lam = np.clip(lam, 0.0, None)  # rounding makes zero eigenvalues slightly negative
    if previous is not None:
        signs = np.sign(np.einsum("ij,ij->j", vec, previous))
        vec = vec * np.where(signs == 0, 1.0, signs)
    if np.linalg.det(vec) < 0:
        vec[:, 2] = -vec[:, 2]
    degenerate = lam <= rtol * lam[0] if lam[0] > 0 else np.ones(3, dtype=bool)
    lam = np.where(degenerate, 0.0, lam)
    radii = np.maximum(scale * lam, min_radius)
    return ComplianceEllipsoid(
        model=model,
        kind=kind,
        center=np.asarray(center, dtype=float).copy(),
        eigenvalues=lam,
        axes=vec,
        scale=float(scale),
        radii=radii,
        degenerate=(bool(degenerate[0]), bool(degenerate[1]), bool(degenerate[2])),
        units=UNITS[kind],
    )


def ellipsoids_from_compliances(
    compliances: dict[str, np.ndarray],
    center: np.ndarray,
    scales: dict[str, float],
    *,
    min_radius: float = MIN_RADIUS,
    previous: dict[tuple[str, str], ComplianceEllipsoid] | None = None,
) -> tuple[ComplianceEllipsoid, ...]:
    """Both ellipsoids of each model, in ``compliances`` order (translational first)."""
    out = []
    for model, C in compliances.items():
        for kind, rows in KINDS.items():
            prev = previous.get((model, kind)) if previous else None
            out.append(ellipsoid_from_block(
                C[rows, rows], model=model, kind=kind, center=center, scale=scales[kind],
                min_radius=min_radius, previous=None if prev is None else prev.axes,
            ))
    return tuple(out)


def compliance_ellipsoids(
    robot: Robot,
    q: Sequence[float] | np.ndarray,
    *,
    models: Sequence[str] = ("kcm", "dsm"),
    scale: Scale = None,
    k: float | Sequence[float] = DEFAULT_K,
    c: float | Sequence[float] = DEFAULT_C,
    min_radius: float = MIN_RADIUS,
) -> tuple[ComplianceEllipsoid, ...]:
    """The compliance ellipsoids of ``models`` at passive coordinates ``q``.

    Args:
        robot: The robot.
        q: Passive coordinates [m, rad].
        models: Any of ``"tsm"``, ``"kcm"``, ``"dsm"``.
        scale: See :func:`resolve_scale`; None sizes the largest semi-axis
            of each kind, over all ``models``, to ``AUTO_SIZE``.
        k: Actuator stiffness for TSM and DSM [N/m].
        c: Actuator compliance for KCM [m/N].
        min_radius: Drawn radius of degenerate or tiny axes [m].

    Returns:
        For each model, its translational then its rotational ellipsoid.
    """
    compliances = cartesian_compliances(robot, q, models=models, k=k, c=c)
    center, _, _ = socket_points(robot, np.asarray(q, dtype=float))
    scales = resolve_scale(scale, list(compliances.values()))
    return ellipsoids_from_compliances(compliances, center, scales, min_radius=min_radius)
