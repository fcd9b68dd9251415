"""Design synthesis: the criteria a designer optimises over a task workspace.

* :mod:`~upspu_pin.design.indices`: global stiffness and condition indices
  from one batch sweep (:func:`workspace_indices`);
* :mod:`~upspu_pin.design.clearance`: leg–leg and leg–column clearance and
  the installation-space radius (:func:`clearances`).

See ``docs/design.md`` for what each index means and its source.
"""

from upspu_pin.design.clearance import Clearance, clearances, segment_distance
from upspu_pin.design.indices import (
    COMPLIANCE_MODELS,
    WorkspaceIndices,
    indices_from_sweep,
    workspace_indices,
)

__all__ = [
    "COMPLIANCE_MODELS",
    "Clearance",
    "WorkspaceIndices",
    "clearances",
    "indices_from_sweep",
    "segment_distance",
    "workspace_indices",
]
