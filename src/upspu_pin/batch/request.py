"""One sweep request: the options every sweep shares, in one frozen object, checked once.

:func:`~upspu_pin.batch.poses.sweep`, :func:`~upspu_pin.batch.stream.sweep_chunks`,
:func:`~upspu_pin.batch.reduce.sweep_reduce`, :func:`~upspu_pin.batch.cluster.sweep_to_zarr`,
the design sweeps and the maps all take a :class:`SweepRequest`, or its fields as keywords::

    request = up.SweepRequest(models=("ksm",), k=2000.0, kernel="numpy", workers=2)
    result = up.sweep(robot, q, request)
    same = up.sweep(robot, q, models=("ksm",), k=2000.0, kernel="numpy", workers=2)
    stiffer = up.sweep(robot, q, request, k=4000.0)  # the request with k replaced

The CLI builds it from its flags in one place (:func:`upspu_pin.cli.sweep_request.sweep_request`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from upspu_pin.batch.kernels import KERNELS
from upspu_pin.errors import ParameterError, UnknownNameError
from upspu_pin.stiffness import registry
from upspu_pin.stiffness.registry import ModelParameters

#: A progress callback, called as ``progress(done, total)``.
Progress = Callable[[int, int], None]
#: A message callback, called with a one-line message.
Notify = Callable[[str], None]


@dataclass(frozen=True, kw_only=True)
class SweepRequest(ModelParameters):
    """What to compute at every pose of a sweep, and how (keywords only).

    The models' parameters are those of :class:`~upspu_pin.stiffness.registry.ModelParameters`
    (``k``, ``c``, ``passive``, ``links``, ``force``, ``moment``); the sweep's own follow.

    Attributes:
        models: Models beyond those the batch kernels compute (the paper's TSM, KCM and
            DSM, always there), by registry name (:mod:`upspu_pin.stiffness.registry`),
            for example ``("ksm", "vjm")``; computed per pose (:mod:`upspu_pin.batch.fallback`).
        full: Also store the full matrices.
        kernel: ``"auto"``, ``"numba"`` or ``"numpy"``
            (:func:`upspu_pin.batch.kernels.auto_kernel`).
        limits: Mask poses outside the joint limits, strokes or U limits (else only singular ones).
        chunk_size: Poses per chunk (None: by kernel).
        workers: Threads; None uses every core, 1 runs in the caller's thread.
        max_poses: The pose limit (None: ``UPSPU_MAX_POSES`` or the default of
            :mod:`upspu_pin.batch.budget`).
        progress: Called as ``progress(done, total)`` after each chunk, in order.
        notify: Called with a one-line message before a slow, otherwise silent step.
    """

    models: tuple[str, ...] = ()
    full: bool = False
    kernel: str = "auto"
    limits: bool = True
    chunk_size: int | None = None
    workers: int | None = None
    max_poses: int | None = None
    progress: Progress | None = dataclasses.field(default=None, compare=False)
    notify: Notify | None = dataclasses.field(default=None, compare=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        names = registry.check_names(self.models)
        kernel_made = set(registry.kernel_models())
        object.__setattr__(self, "models", tuple(n for n in names if n not in kernel_made))
        for name in ("full", "limits"):
            if not isinstance(getattr(self, name), bool):
                raise ParameterError(name, getattr(self, name), "True or False")
        if self.kernel not in KERNELS:
            raise UnknownNameError("kernel", str(self.kernel), KERNELS)
        for name in ("chunk_size", "workers", "max_poses"):
            value = getattr(self, name)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int) or value < 1):
                raise ParameterError(name, value, "None or a whole number >= 1")
        for name in ("progress", "notify"):
            if getattr(self, name) is not None and not callable(getattr(self, name)):
                raise ParameterError(name, getattr(self, name), "None or a callable")

    @property
    def parameters(self) -> ModelParameters:
        """The models' parameters."""
        return ModelParameters(k=self.k, c=self.c, passive=self.passive, links=self.links,
                               force=self.force, moment=self.moment)

    def replace(self, **changes: Any) -> SweepRequest:
        """This request with ``changes`` (field names) replaced.

        Raises:
            UnknownNameError: A name is not a field.
        """
        return request_of(self, changes)


#: The fields of a request, the keywords every sweep takes.
FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(SweepRequest))


def request_of(request: SweepRequest | None, options: Mapping[str, Any]) -> SweepRequest:
    """``request`` (default: a default one) with the keyword ``options`` replaced, checked.

    Raises:
        UnknownNameError: An option is not a field of :class:`SweepRequest`.
        ParameterError: ``request`` is not a :class:`SweepRequest`, or a bad value.
    """
    if request is not None and not isinstance(request, SweepRequest):
        raise ParameterError("request", request, "a upspu_pin.SweepRequest or None")
    for name in options:
        if name not in FIELDS:
            raise UnknownNameError("sweep option", name, FIELDS)
    base = request if request is not None else SweepRequest()
    return dataclasses.replace(base, **options) if options else base
