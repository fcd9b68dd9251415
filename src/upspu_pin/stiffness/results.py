"""Named results of the stiffness models, carrying their axes, frames and units.

The result classes are frozen dataclasses whose ``__init__`` fills the
instance's ``__dict__`` directly (:func:`_fills_its_dict`), where the one
generated for a frozen dataclass calls ``object.__setattr__`` once per field,
about 0.6 µs more per object on the per-pose path. Its parameters are the
fields, in order, with their defaults (tested); the fields are declared once,
in the class.
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

_T = TypeVar("_T")


def _fills_its_dict(cls: type[_T]) -> type[_T]:
    """Give the frozen dataclass ``cls`` an ``__init__`` that fills the instance's ``__dict__``.

    Its parameters are the fields, in order, with their defaults. It is
    compiled from the field list, as :mod:`dataclasses` compiles its own
    ``__init__``: ``d = self.__dict__`` and one ``d[name] = name`` per field.
    """
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    defaults = {f"_default_{f.name}": f.default for f in fields if f.default is not dataclasses.MISSING}
    params = ", ".join(f.name if f.default is dataclasses.MISSING else f"{f.name}=_default_{f.name}"
                       for f in fields)
    body = "".join(f"\n    d[{f.name!r}] = {f.name}" for f in fields)
    scope: dict[str, Any] = vars(sys.modules[cls.__module__]) | defaults  # the annotations' names
    local: dict[str, Any] = {}
    exec(f"def __init__(self, {params}):\n    d = self.__dict__{body}", scope, local)
    init = local["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__annotations__ = {f.name: f.type for f in fields} | {"return": "None"}
    setattr(cls, "__init__", init)  # noqa: B010 (mypy refuses assigning to a method)
    return cls


class _ComplianceFigures:
    """The paper's two figures of a compliance ``C`` (its diagonal and its trace)."""

    C: np.ndarray

    @property
    def compliance_diagonal(self) -> np.ndarray:
        """The compliance in each direction, diag(C), in ``axes`` order."""
        return np.diag(self.C).copy()

    @property
    def compliance_sum(self) -> float:
        """trace(C), the paper's "sum of the compliance"."""
        return float(np.trace(self.C))


@_fills_its_dict
@dataclass(frozen=True)
class JointStiffness(_ComplianceFigures):
    """A stiffness model in passive coordinates (TSM or DSM).

    Attributes:
        model: ``"TSM"`` or ``"DSM"``.
        K: (n, n) stiffness, rows and columns ``axes`` [N/m, N, N·m/rad].
        C: (n, n) compliance, the inverse of K [m/N, 1/N, rad/(N·m)].
        axes: The passive coordinates' names, the order of K's rows.
        units: The passive coordinates' units (``"m"`` or ``"rad"``).
        k: The actuator stiffness used: k_i for each leg [N/m].
        scale: For the DSM, k' / k = 1 / sum(sigma_i^2); 1 for the TSM.
    """

    model: str
    K: np.ndarray
    C: np.ndarray
    axes: tuple[str, ...]
    units: tuple[str, ...]
    k: np.ndarray
    scale: float = 1.0



@_fills_its_dict
@dataclass(frozen=True)
class CartesianCompliance(_ComplianceFigures):
    """Zhang's kinetostatic compliance (KCM): a 6 × 6 Cartesian compliance.

    With a rigid passive leg it has rank n: zero in the directions the passive
    leg constrains, and it cannot be inverted (the paper's remark).

    Attributes:
        C: (6, 6) compliance, rows and columns ``axes``: a wrench at the
            platform centre gives the twist-like deflection ``C @ w``
            [m/N, m/(N·m), rad/N, rad/(N·m)].
        axes: Row labels. ``order="pinocchio"`` gives (x, y, z, theta_x,
            theta_y, theta_z), [linear; angular]; ``order="paper"`` gives the
            paper's printed row order (theta_y, theta_x, theta_z, x, y, z).
        frame: The frame (``LOCAL_WORLD_ALIGNED`` at the platform centre).
        order: ``"pinocchio"`` or ``"paper"``.
        c: The actuator compliance used: c_i for each leg [m/N].
    """

    C: np.ndarray
    axes: tuple[str, ...]
    frame: str
    order: str
    c: np.ndarray



@_fills_its_dict
@dataclass(frozen=True)
class StiffnessModels:
    """The three models of the paper at one pose, from one Jacobian evaluation.

    Attributes:
        q: Passive coordinates [m, rad].
        leg_lengths: Leg lengths [m], in leg order.
        J: (m, n) J_rigid, actuator rate per passive rate.
        sigma: Singular values of J, largest first.
        tsm: The traditional stiffness model.
        kcm: The kinetostatic compliance model.
        dsm: The dexterous stiffness model.
    """

    q: np.ndarray
    leg_lengths: np.ndarray
    J: np.ndarray
    sigma: np.ndarray
    tsm: JointStiffness
    kcm: CartesianCompliance
    dsm: JointStiffness


    @property
    def sigma_min(self) -> float:
        """Smallest singular value of J."""
        return float(self.sigma[-1])

    @property
    def condition(self) -> float:
        """Condition number of J, sigma_max / sigma_min."""
        return float(self.sigma[0] / self.sigma[-1])
