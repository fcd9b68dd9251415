"""Models no batch kernel computes, swept per pose: the per-pose fallback of a sweep.

A sweep's kernel computes the models whose :attr:`~upspu_pin.stiffness.registry.Model.kernels`
name it (the paper's three). Every other model asked for
(:attr:`~upspu_pin.batch.request.SweepRequest.models`) is computed here, at each valid pose of
a chunk, by the model's own per-pose function from the registry: the very numbers of the
per-pose route, bit for bit. The chunks run on the sweep's worker threads, and every per-pose
function is thread-safe (each thread borrows its own scratch space), so the fallback is
threaded as the kernels are; its values do not depend on the chunks or the threads.

A pose that the sweep's validity rule admits but the model refuses (the KSM too near a
singularity to resolve, the CCT buckling under its load, ...) gets NaN and its
``<model>_failed`` flag: never a silent NaN.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from upspu_pin.batch.outputs import empty
from upspu_pin.description.robot import Robot
from upspu_pin.errors import (
    JointLimitError,
    LoadCapacityError,
    PrecisionError,
    SingularConfigurationError,
    UnreachablePoseError,
)
from upspu_pin.stiffness.registry import Model, ModelParameters, Quantity

#: The errors that make one pose fail a model (flagged), not the sweep (anything else is raised).
POSE_ERRORS = (JointLimitError, UnreachablePoseError, SingularConfigurationError, PrecisionError,
               LoadCapacityError)


def failed_key(name: str) -> str:
    """The key of the flag of the poses where model ``name`` failed."""
    return f"{name}_failed"


@dataclass(frozen=True)
class PerPoseModels:
    """The models of one sweep computed per pose, and what they need.

    Attributes:
        robot: The robot.
        models: The models, in the request's order.
        parameters: Their parameters.
        full: Whether the full matrices are stored.
    """

    robot: Robot
    models: tuple[Model, ...]
    parameters: ModelParameters
    full: bool

    def quantities(self, model: Model) -> tuple[Quantity, ...]:
        """The quantities of ``model`` this sweep stores."""
        return model.quantities(self.robot.passive_joints, self.robot.passive.units, full=self.full)

    def allocate(self, count: int) -> dict[str, np.ndarray]:
        """Empty arrays for ``count`` poses, by key."""
        out: dict[str, np.ndarray] = {}
        for model in self.models:
            for quantity in self.quantities(model):
                out[quantity.name] = empty((count, *quantity.shape))
            out[failed_key(model.name)] = empty((count,), bool)
        return out

    def fill(self, q: np.ndarray, out: dict[str, np.ndarray], invalid: np.ndarray) -> None:
        """Compute every model at the poses ``q`` (B, n) that are not ``invalid`` into ``out`` (B rows)."""
        for model in self.models:
            name = model.name
            diag, trace = out[f"{name}_C_diag"], out[f"{name}_C_trace"]
            C, K = out.get(f"{name}_C"), out.get(f"{name}_K")  # with full matrices only
            failed = out[failed_key(name)]
            failed[...] = False
            for array in (diag, trace, C, K):
                if array is not None:
                    array[...] = np.nan
            for i in np.flatnonzero(~invalid).tolist():
                try:
                    value = model.evaluate(self.robot, q[i], self.parameters)
                except POSE_ERRORS:
                    failed[i] = True
                    continue
                diag[i] = np.diag(value.C)
                trace[i] = np.trace(value.C)
                if C is not None:
                    C[i] = value.C
                if K is not None and value.K is not None:
                    K[i] = value.K
