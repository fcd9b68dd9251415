"""The tool-tip models of a hybrid machine, each declared once, as data.

The parallel module's models are declared in :mod:`upspu_pin.stiffness.registry`; a hybrid
machine's tool-tip models are declared here, the same way: a name, what each needs, and its
per-pose function ``evaluate(hybrid, q_passive, arm_q, parameters)``. ``upspu-pin stiffness
--mount`` shows ``compliance`` always, and each other model when ``--models`` names the
parallel model it carries to the tool tip (``cct``, ``vjm``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from upspu_pin.hybrid.mount import HybridRobot
from upspu_pin.hybrid.stiffness import tool_compliance, tool_congruence_stiffness
from upspu_pin.stiffness.registry import ModelParameters
from upspu_pin.stiffness.vjm import LinkStiffness

ToolEvaluate = Callable[[HybridRobot, np.ndarray, np.ndarray, ModelParameters], Any]


@dataclass(frozen=True)
class ToolModel:
    """One tool-tip model.

    Attributes:
        name: Its key in the ``tool`` block of ``upspu-pin stiffness``.
        title: What it is.
        needs: The parameters it reads (:data:`upspu_pin.stiffness.registry.NEEDS`).
        asked_by: The parallel model whose name in ``--models`` asks for it, or None (always shown).
        evaluate: Its per-pose function; the result has ``as_dict()``.
    """

    name: str
    title: str
    needs: tuple[str, ...]
    asked_by: str | None
    evaluate: ToolEvaluate


def _compliance(hybrid: HybridRobot, q: np.ndarray, arm_q: np.ndarray, p: ModelParameters) -> Any:
    return tool_compliance(hybrid, q, arm_q, k=p.k)


def _cct(hybrid: HybridRobot, q: np.ndarray, arm_q: np.ndarray, p: ModelParameters) -> Any:
    return tool_congruence_stiffness(hybrid, q, arm_q, force=p.force, moment=p.moment, k=p.k)


def _vjm(hybrid: HybridRobot, q: np.ndarray, arm_q: np.ndarray, p: ModelParameters) -> Any:
    return tool_compliance(hybrid, q, arm_q, k=p.k, links=p.links or LinkStiffness())


#: The tool-tip models, in the order shown.
TOOL_MODELS: tuple[ToolModel, ...] = (
    ToolModel("compliance", "tool-tip compliance: the KCM carried by the lever, plus the arm joints",
              ("k",), None, _compliance),
    ToolModel("cct", "tool-tip CCT: K_CCT in (passive, arm) coordinates under the tool load",
              ("k", "load"), "cct", _cct),
    ToolModel("vjm", "tool-tip compliance with elastic links (the VJM carried by the lever)",
              ("k", "links"), "vjm", _vjm),
)


def asked_tool_models(models: Sequence[str]) -> tuple[ToolModel, ...]:
    """The tool-tip models shown when ``--models`` names ``models``: the default one, then those asked."""
    return tuple(m for m in TOOL_MODELS if m.asked_by is None or m.asked_by in models)
