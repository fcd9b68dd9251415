r"""The model registry: each stiffness model of a parallel robot declared once, as data.

A :class:`Model` says what a model is called, what it needs
(:data:`NEEDS`: the actuator stiffness ``k`` or compliance ``c``, the
passive leg's stiffness, the links, a load), the per-pose function that
computes it (the model's own equation, the reference of every fast route),
the space its compliance lives in (passive coordinates, or the 6-D Cartesian
space [linear; angular], ``LOCAL_WORLD_ALIGNED`` at the platform centre), the
quantities a sweep stores of it (:meth:`Model.quantities`, with their axes
and units) and the batch kernels that compute it (:attr:`Model.kernels`).

Everything that lists models reads :func:`models` or :func:`get`:
``upspu-pin stiffness --models`` and its JSON, sweeps (a model no batch
kernel computes is swept per pose, :mod:`upspu_pin.batch.fallback`),
their files and reductions, maps, the design indices and objectives, and
the viewer's ellipsoids. :func:`register` adds a model (for a session, or in
a test: :func:`registered`); nothing else needs an edit.

The quantities of a model ``m`` over N poses:

* ``m_C_diag``: (N, d) the diagonal of its compliance, columns its axes;
* ``m_C_trace``: (N,) its trace (the paper's "sum of the compliance", mixed units);
* with full matrices, ``m_C`` (N, d, d) and, for a model with a stiffness, ``m_K``.

The tool-tip models of a hybrid machine are declared the same way in
:mod:`upspu_pin.hybrid.tool_models`.
"""

from __future__ import annotations

import contextlib
import math
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from upspu_pin.description.robot import Robot
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.kinematics.jacobians import CARTESIAN_FRAME, TWIST_AXES, platform_jacobian
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K
from upspu_pin.mechanics.passive_leg import PassiveLegStiffness
from upspu_pin.stiffness.cct import congruence_stiffness
from upspu_pin.stiffness.dsm import dexterous_stiffness
from upspu_pin.stiffness.kcm import kinetostatic_compliance
from upspu_pin.stiffness.ksm import DEFAULT_PASSIVE, kinetostatic_stiffness
from upspu_pin.stiffness.tsm import traditional_stiffness
from upspu_pin.stiffness.vjm import LinkStiffness, virtual_joint_stiffness

#: What a model may need, beside the robot and the pose.
NEEDS = ("k", "c", "passive", "links", "load")
#: The spaces a compliance lives in: passive coordinates, or Cartesian [linear; angular] at P.
SPACES = ("joint", "cartesian")
#: The kinds of the Cartesian axes, [linear; angular].
TWIST_KINDS = ("m", "m", "m", "rad", "rad", "rad")
#: Unit of a diagonal compliance entry of an axis of each kind.
DIAGONAL_UNITS = {"m": "m/N", "rad": "rad/(N*m)"}
#: Units of an entry (row kind, column kind) of a compliance or stiffness, by space.
MATRIX_UNITS: dict[tuple[str, str], dict[tuple[str, str], str]] = {
    ("joint", "C"): {("m", "m"): "m/N", ("m", "rad"): "rad/N", ("rad", "m"): "rad/N",
                     ("rad", "rad"): "rad/(N*m)"},
    ("joint", "K"): {("m", "m"): "N/m", ("m", "rad"): "N/rad", ("rad", "m"): "N/rad",
                     ("rad", "rad"): "N*m/rad"},
    ("cartesian", "C"): {("m", "m"): "m/N", ("m", "rad"): "m/(N*m)", ("rad", "m"): "rad/N",
                         ("rad", "rad"): "rad/(N*m)"},
    ("cartesian", "K"): {("m", "m"): "N/m", ("m", "rad"): "N/rad", ("rad", "m"): "N",
                         ("rad", "rad"): "N*m/rad"},
}
#: Unit of a trace (a sum over axes of different units).
TRACE_UNIT = "mixed"


@dataclass(frozen=True)
class ModelParameters:
    """Everything a model may need beside the robot and the pose.

    Attributes:
        k: Actuator stiffness [N/m], one value or one per leg.
        c: Actuator compliance [m/N], one value or one per leg.
        passive: The passive leg's stiffness in its constrained directions (KSM).
        links: The links' material and section (VJM); None for the default steel links.
        force: Force at the platform centre [N], world axes (CCT); None is no force.
        moment: Moment [N·m], world axes, a dead load (CCT); None is no moment.
    """

    k: float | Sequence[float] = DEFAULT_K
    c: float | Sequence[float] = DEFAULT_C
    passive: PassiveLegStiffness = DEFAULT_PASSIVE
    links: LinkStiffness | None = None
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    moment: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        for name in ("force", "moment"):
            value = getattr(self, name)
            if value is None:  # no load
                value = (0.0, 0.0, 0.0)
            try:
                vector = tuple(float(v) for v in np.asarray(value, dtype=float).reshape(-1))
            except (TypeError, ValueError):
                raise ParameterError(name, value, "3 finite numbers, world axes") from None
            if len(vector) != 3 or not all(math.isfinite(v) for v in vector):
                raise ParameterError(name, value, "3 finite numbers, world axes")
            object.__setattr__(self, name, vector)
        if not isinstance(self.passive, PassiveLegStiffness):
            raise ParameterError("passive", self.passive, "a PassiveLegStiffness")
        if self.links is not None and not isinstance(self.links, LinkStiffness):
            raise ParameterError("links", self.links, "a LinkStiffness or None")


@dataclass(frozen=True)
class ModelValue:
    """One model at one pose, as the registry hands it over.

    Attributes:
        C: (d, d) its compliance, rows and columns the model's axes.
        K: (d, d) its stiffness, or None for a model that has none (the KCM's C is singular).
        result: The model's own result (for example a
            :class:`~upspu_pin.stiffness.results.JointStiffness`).
    """

    C: np.ndarray
    K: np.ndarray | None
    result: Any


@dataclass(frozen=True)
class Quantity:
    """One array a sweep stores of a model.

    Attributes:
        name: Its key, for example ``"tsm_C_diag"``.
        long_name: What it is, for labels.
        labels: The labels of its axes beyond the pose axis, one tuple per axis.
        units: (per-pose shape) the unit of each entry; a 0-d array for a scalar.
    """

    name: str
    long_name: str
    labels: tuple[tuple[str, ...], ...]
    units: np.ndarray

    @property
    def shape(self) -> tuple[int, ...]:
        """Its shape at one pose."""
        return tuple(len(axis) for axis in self.labels)


Evaluate = Callable[[Robot, np.ndarray, ModelParameters], ModelValue]


@dataclass(frozen=True)
class Model:
    """One stiffness model, declared once.

    Attributes:
        name: Its short name, lowercase (``"tsm"``); the prefix of its quantities.
        title: Its full name.
        space: ``"joint"`` (passive coordinates, n × n) or ``"cartesian"`` (6 × 6 at P).
        needs: The parameters it reads, a subset of :data:`NEEDS`.
        evaluate: Its per-pose function ``evaluate(robot, q, parameters)``: the reference.
        kernels: The batch kernels that compute it (``"numba"``, ``"numpy"``); a sweep
            computes any other model per pose (:mod:`upspu_pin.batch.fallback`).
        stiffness: Whether it has a stiffness K (beside its compliance C).
        payload: Its JSON entry from its value (None: C, K and the axes).
    """

    name: str
    title: str
    space: str
    needs: tuple[str, ...]
    evaluate: Evaluate
    kernels: tuple[str, ...] = ()
    stiffness: bool = True
    payload: Callable[[ModelValue, Robot, ModelParameters], dict[str, object]] | None = field(
        default=None, compare=False)

    def __post_init__(self) -> None:
        if not (isinstance(self.name, str) and self.name.isidentifier() and self.name.islower()):
            raise ParameterError("name", self.name, "a lowercase Python identifier, e.g. 'tsm'")
        if self.space not in SPACES:
            raise UnknownNameError("model space", str(self.space), SPACES)
        for need in self.needs:
            if need not in NEEDS:
                raise UnknownNameError("model need", str(need), NEEDS)
        for kernel in self.kernels:
            if kernel not in ("numba", "numpy"):
                raise UnknownNameError("batch kernel", str(kernel), ("numba", "numpy"))

    def axes(self, joints: Sequence[str]) -> tuple[str, ...]:
        """The labels of its rows: the passive ``joints``, or x ... theta_z."""
        return tuple(joints) if self.space == "joint" else TWIST_AXES

    def kinds(self, units: Sequence[str]) -> tuple[str, ...]:
        """The kind (``"m"`` or ``"rad"``) of each of its axes, given the passive joints' ``units``."""
        return tuple(units) if self.space == "joint" else TWIST_KINDS

    def frame(self) -> str | None:
        """The frame of a Cartesian model (``LOCAL_WORLD_ALIGNED`` at P), None for a joint one."""
        return CARTESIAN_FRAME if self.space == "cartesian" else None

    def quantities(self, joints: Sequence[str], units: Sequence[str], *,
                   full: bool = False) -> tuple[Quantity, ...]:
        """The arrays a sweep stores of it, in order: diagonal, trace, then C and K with ``full``.

        Args:
            joints: The robot's passive joints (``robot.passive_joints``).
            units: Their units (``robot.passive.units``).
            full: Whether the full matrices are stored.
        """
        axes, kinds = self.axes(joints), self.kinds(units)
        label = self.name.upper()
        out = [
            Quantity(f"{self.name}_C_diag", f"{label} compliance, diagonal", (axes,),
                     np.array([DIAGONAL_UNITS[kind] for kind in kinds])),
            Quantity(f"{self.name}_C_trace", f"{label} compliance, trace", (), np.array(TRACE_UNIT)),
        ]
        if full:
            for matrix in ("C", "K") if self.stiffness else ("C",):
                table = MATRIX_UNITS[(self.space, matrix)]
                entries = np.array([[table[(a, b)] for b in kinds] for a in kinds])
                word = "compliance" if matrix == "C" else "stiffness"
                out.append(Quantity(f"{self.name}_{matrix}", f"{label} {word}", (axes, axes), entries))
        return tuple(out)

    def as_payload(self, value: ModelValue, robot: Robot, parameters: ModelParameters) -> dict[str, object]:
        """Its JSON entry at one pose (its own, or C, K, the axes and the frame)."""
        if self.payload is not None:
            return self.payload(value, robot, parameters)
        out: dict[str, object] = {"C": value.C.tolist(), "axes": list(self.axes(robot.passive_joints))}
        if value.K is not None:
            out["K"] = value.K.tolist()
        if self.frame() is not None:
            out["frame"] = self.frame()
        return out

    def cartesian_compliance(self, robot: Robot, q: np.ndarray, value: ModelValue) -> np.ndarray:
        """Its 6 × 6 compliance at P, ``LOCAL_WORLD_ALIGNED``: its own C, or Js C Jsᵀ."""
        if self.space == "cartesian":
            return value.C
        Js = platform_jacobian(robot, q).Js
        C6: np.ndarray = Js @ value.C @ Js.T
        return C6


class _Registry:
    """The registered models, in order; safe to read and write from several threads."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._models: dict[str, Model] = {}

    def add(self, model: Model, *, replace: bool) -> None:
        with self._lock:
            if model.name in self._models and not replace:
                raise ParameterError("name", model.name, "a model name not registered yet "
                                     f"(registered: {', '.join(self._models)}), or replace=True")
            self._models = {**self._models, model.name: model}

    def remove(self, name: str) -> None:
        with self._lock:
            if name not in self._models:
                raise UnknownNameError("model", name, tuple(self._models))
            self._models = {key: value for key, value in self._models.items() if key != name}

    def snapshot(self) -> dict[str, Model]:
        return self._models  # replaced, never mutated: a consistent view


_REGISTRY = _Registry()


def register(model: Model, *, replace: bool = False) -> Model:
    """Add ``model`` to the registry (every sweep, map, objective and viewer then knows it).

    Raises:
        ParameterError: A model of that name is registered already (and not ``replace``).
    """
    if not isinstance(model, Model):
        raise ParameterError("model", model, "a upspu_pin.stiffness.registry.Model")
    _REGISTRY.add(model, replace=replace)
    return model


def unregister(name: str) -> None:
    """Remove the model called ``name``.

    Raises:
        UnknownNameError: No such model.
    """
    _REGISTRY.remove(name)


@contextlib.contextmanager
def registered(model: Model) -> Iterator[Model]:
    """Register ``model`` for the ``with`` block only."""
    register(model)
    try:
        yield model
    finally:
        unregister(model.name)


def models() -> tuple[Model, ...]:
    """The registered models, in order of registration (the paper's three first)."""
    return tuple(_REGISTRY.snapshot().values())


def model_names() -> tuple[str, ...]:
    """The names of the registered models."""
    return tuple(_REGISTRY.snapshot())


def get(name: object) -> Model:
    """The model called ``name``.

    Raises:
        UnknownNameError: No such model (lists the registered ones).
    """
    table = _REGISTRY.snapshot()
    if not isinstance(name, str) or name not in table:
        raise UnknownNameError("model", str(name), tuple(table))
    return table[name]


def check_names(names: Sequence[str] | str) -> tuple[str, ...]:
    """``names`` checked against the registry, without repeats, in the order given.

    Raises:
        UnknownNameError: A name is not registered.
    """
    items = (names,) if isinstance(names, str) else tuple(names)
    for name in items:
        get(name)
    return tuple(dict.fromkeys(items))


def kernel_models() -> tuple[str, ...]:
    """The models the batch kernels compute (both of them)."""
    return tuple(m.name for m in models() if {"numba", "numpy"} <= set(m.kernels))


def quantity_model(key: str) -> Model | None:
    """The model whose quantity ``key`` is (``"ksm_C_trace"`` -> KSM), or None."""
    for model in models():
        if key.startswith(model.name + "_C") or key.startswith(model.name + "_K"):
            return model
    return None


def evaluate(name: str, robot: Robot, q: Sequence[float] | np.ndarray,
             parameters: ModelParameters | None = None) -> ModelValue:
    """The model called ``name`` at passive coordinates ``q``, by its own per-pose function.

    Raises:
        UnknownNameError: No such model; at a bad pose, what the model's own function raises.
    """
    model = get(name)
    return model.evaluate(robot, np.asarray(q, dtype=float), parameters or ModelParameters())


# The models of this package, in the paper's order, then those beyond it.

def _tsm(robot: Robot, q: np.ndarray, p: ModelParameters) -> ModelValue:
    r = traditional_stiffness(robot, q, k=p.k)
    return ModelValue(r.C, r.K, r)


def _kcm(robot: Robot, q: np.ndarray, p: ModelParameters) -> ModelValue:
    r = kinetostatic_compliance(robot, q, c=p.c)
    return ModelValue(r.C, None, r)


def _dsm(robot: Robot, q: np.ndarray, p: ModelParameters) -> ModelValue:
    r = dexterous_stiffness(robot, q, k=p.k)
    return ModelValue(r.C, r.K, r)


def _ksm(robot: Robot, q: np.ndarray, p: ModelParameters) -> ModelValue:
    r = kinetostatic_stiffness(robot, q, k=p.k, passive=p.passive)
    return ModelValue(r.C, r.K, r)


def _cct(robot: Robot, q: np.ndarray, p: ModelParameters) -> ModelValue:
    r = congruence_stiffness(robot, q, force=p.force, moment=p.moment, k=p.k)
    return ModelValue(r.C, r.K, r)


def _vjm(robot: Robot, q: np.ndarray, p: ModelParameters) -> ModelValue:
    r = virtual_joint_stiffness(robot, q, k=p.k, links=p.links or LinkStiffness())
    return ModelValue(r.C, r.K, r)


def _own_payload(value: ModelValue, robot: Robot, parameters: ModelParameters) -> dict[str, object]:
    payload: dict[str, object] = value.result.as_dict()
    return payload


def _cct_payload(value: ModelValue, robot: Robot, parameters: ModelParameters) -> dict[str, object]:
    return _own_payload(value, robot, parameters) | {
        "note": "K_CCT at this pose with the actuator forces that balance the wrench; "
                "for the stiffness at the loaded equilibrium use `upspu-pin statics`"}


def _vjm_payload(value: ModelValue, robot: Robot, parameters: ModelParameters) -> dict[str, object]:
    r = value.result
    links = parameters.links or LinkStiffness()
    return {
        "K": r.K.tolist(), "C": r.C.tolist(), "axes": list(r.axes),
        "C_cartesian": r.C_cartesian.tolist(), "cartesian_axes": list(r.cartesian_axes),
        "frame": r.frame, "effective_k": r.effective_k.tolist(), "k": r.k.tolist(),
        "links": links.as_dict(robot),
    }


for _model in (
    Model("tsm", "traditional stiffness model, K = Jᵀ Kq J", "joint", ("k",), _tsm,
          kernels=("numba", "numpy")),
    Model("kcm", "Zhang's kinetostatic compliance model (rigid passive leg)", "cartesian", ("c",), _kcm,
          kernels=("numba", "numpy"), stiffness=False),
    Model("dsm", "dexterous stiffness model, K' = K / Σσᵢ²", "joint", ("k",), _dsm,
          kernels=("numba", "numpy")),
    Model("ksm", "kinetostatic stiffness model (compliant passive leg)", "cartesian", ("k", "passive"),
          _ksm, payload=_own_payload),
    Model("cct", "conservative congruence transformation, K = Jᵀ Kq J + K_g", "joint", ("k", "load"),
          _cct, payload=_cct_payload),
    Model("vjm", "virtual joint model (elastic links)", "joint", ("k", "links"), _vjm,
          payload=_vjm_payload),
):
    register(_model)
