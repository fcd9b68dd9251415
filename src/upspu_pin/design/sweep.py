r"""Design sweeps: many generator parameter sets, each over a pose grid, reduced to a few figures.

Each design is loaded with :func:`upspu_pin.load` (``variant`` with the
design's parameters, generated from the family xacro), swept over its pose
grid with :func:`upspu_pin.batch.sweep`, and reduced to a
:class:`DesignSummary`: worst-case and mean compliance traces and diagonals,
the smallest :math:`\sigma_{min}` and the largest condition number over the
workspace.

**Pose grid per design.** The number and names of the passive axes depend on
the passive code (PU: z, rx, ry; PS adds rz; PPPU: x, y, z, rx, ry; ...).
``q_grid`` maps axis names (or aliases: ``x``, ``z``, ``theta2``...; see
:mod:`upspu_pin.batch.grid`) to values. For each design, the axes it has take
their values from ``q_grid``; the axes ``q_grid`` leaves out stay at the
home pose of the registered variant with the design's passive code (every
registered home has x = y = 0, z = 0.66 m, rx = 10°, ry = rz = 0). Axes in
``q_grid`` that a design lacks are ignored for it (an axis that no design
has is an error).

**Workspace.** Poses inside the joint limits and leg strokes. The
compliance figures are over the valid poses (also not singular);
``sigma_min_min`` and ``condition_max`` are over the whole workspace, so
that a design with a singularity inside its workspace shows
``sigma_min_min`` near 0.

**Where it runs.** In-process by default. With ``client=`` a Dask
``distributed.Client``, the designs are sent in chunks of ``chunk_designs``
to the cluster's workers (each worker needs upspu_pin installed), one task
each, through :func:`upspu_pin.batch.cluster.map_ordered` (the submission
path of the workspace sweeps on a cluster too); a design's
figures are computed by the same function on the same data either way, so
the results are identical.

**Checks before any work.** Every input is checked before the first design
is loaded or sent: each design's parameters (parsed with the variant's as
base), ``k`` and ``c`` against each design's number of legs (one value, or
one per leg), every ``q_grid`` value, the kernel, the client, and the sizes
(:mod:`upspu_pin.batch.budget`: the number of designs, and each design's
poses). A bad input raises at once and nothing runs.

**Failures at run time.** A design that fails while it is evaluated (for
example a geometry whose URDF Pinocchio refuses, or a Dask task whose worker
died) is reported in the result, ``DesignSummary.error`` says why and its
figures are NaN, and the other designs are kept.
"""

# The array names (tsm_C_diag, kcm_C, ...) are the public keys of the sweep results.
# ruff: noqa: N815

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from upspu_pin.batch.budget import check_designs, check_poses
from upspu_pin.batch.cluster import Outcome, check_client, map_ordered
from upspu_pin.batch.grid import axis_aliases, pose_grid
from upspu_pin.batch.kernels import select_kernel
from upspu_pin.batch.poses import sweep
from upspu_pin.batch.request import SweepRequest, request_of
from upspu_pin.description.axes import code_aliases, home_pose, parse_values
from upspu_pin.description.load import load
from upspu_pin.description.parameters import PASSIVE_CODES, DesignParameters, parse_parameters
from upspu_pin.description.registry import get_variant
from upspu_pin.errors import ParameterError, UnknownNameError, UpspuError
from upspu_pin.kinematics.jacobians import TWIST_AXES
from upspu_pin.mechanics.actuators import per_leg

#: The scalar figures of a :class:`DesignSummary`, in :meth:`DesignSweepResult.as_arrays`.
SUMMARY_KEYS = (
    "n_poses",
    "n_workspace",
    "n_valid",
    "tsm_C_trace_max",
    "tsm_C_trace_mean",
    "kcm_C_trace_max",
    "kcm_C_trace_mean",
    "dsm_C_trace_max",
    "dsm_C_trace_mean",
    "sigma_min_min",
    "condition_max",
)

ParamsGrid = Mapping[str, Sequence[object]] | Sequence[Mapping[str, object]]
QGrid = Mapping[str, float | Sequence[float] | np.ndarray | str]


@dataclass(frozen=True)
class DesignSummary:
    """One design's figures over its pose grid.

    Figures over no pose (``n_valid`` or ``n_workspace`` 0) are NaN.

    Attributes:
        params: The parameters given for this design (name to value).
        design: The full generator parameters.
        n_poses: Poses in the design's grid.
        n_workspace: Poses inside the joint limits and leg strokes.
        n_valid: Workspace poses that are not singular.
        tsm_C_trace_max: Largest trace of the TSM compliance over the valid poses.
        tsm_C_trace_mean: Its mean.
        kcm_C_trace_max: Largest trace of the KCM compliance.
        kcm_C_trace_mean: Its mean.
        dsm_C_trace_max: Largest trace of the DSM compliance.
        dsm_C_trace_mean: Its mean.
        kcm_C_diag_max: (6,) largest KCM compliance per axis (x, y, z,
            theta_x, theta_y, theta_z) [m/N, rad/(N·m)].
        kcm_C_diag_mean: (6,) its mean.
        sigma_min_min: Smallest sigma_min of J_rigid over the workspace.
        condition_max: Largest condition number over the workspace.
        error: Why the design failed at run time (its figures are then NaN
            and its counts 0), or ``""``.
    """

    params: dict[str, object]
    design: DesignParameters
    n_poses: int
    n_workspace: int
    n_valid: int
    tsm_C_trace_max: float
    tsm_C_trace_mean: float
    kcm_C_trace_max: float
    kcm_C_trace_mean: float
    dsm_C_trace_max: float
    dsm_C_trace_mean: float
    kcm_C_diag_max: np.ndarray
    kcm_C_diag_mean: np.ndarray
    sigma_min_min: float
    condition_max: float
    error: str = ""

    @property
    def failed(self) -> bool:
        """Whether the design failed at run time (see :attr:`error`)."""
        return bool(self.error)


@dataclass(frozen=True)
class DesignSweepResult:
    """The summaries of every design, in the order of the parameter grid.

    Attributes:
        variant: The variant the designs start from.
        designs: One summary per design.
        kcm_axes: Labels of ``kcm_C_diag_max`` and ``kcm_C_diag_mean``.
        k: Actuator stiffness [N/m].
        c: Actuator compliance [m/N].
        axes: The parameter grid's axes (name and values, the last varying
            fastest) when the designs are the product of a mapping, else None.
    """

    variant: str
    designs: tuple[DesignSummary, ...]
    kcm_axes: tuple[str, ...]
    k: float
    c: float
    axes: tuple[tuple[str, tuple[object, ...]], ...] | None = None

    def __len__(self) -> int:
        return len(self.designs)

    def to_xarray(self) -> Any:
        """The summaries as an ``xarray.Dataset`` (the ``xarray`` extra; :mod:`upspu_pin.design.tables`).

        A sweep over a parameter grid (a mapping of names to values) has one
        dimension per parameter, its values the coordinate; a list of designs
        has one ``design`` dimension, the given parameters as its coordinates.

        Raises:
            MissingDependencyError: xarray is not installed.
        """
        from upspu_pin.design.tables import design_sweep_dataset

        return design_sweep_dataset(self)

    def to_dataframe(self) -> Any:
        """The summaries as a ``pandas.DataFrame``, one row per design (:mod:`upspu_pin.design.tables`).

        Raises:
            MissingDependencyError: pandas is not installed (the ``xarray`` extra).
        """
        from upspu_pin.design.tables import design_sweep_frame

        return design_sweep_frame(self)

    @property
    def failed(self) -> tuple[int, ...]:
        """Indices of the designs that failed at run time."""
        return tuple(i for i, d in enumerate(self.designs) if d.failed)

    def as_arrays(self) -> dict[str, np.ndarray]:
        """One array per figure over the designs (and one per given parameter)."""
        out: dict[str, np.ndarray] = {}
        names = dict.fromkeys(name for d in self.designs for name in d.params)
        for name in names:
            out[name] = np.array([d.params.get(name) for d in self.designs])
        for key in SUMMARY_KEYS:
            out[key] = np.array([getattr(d, key) for d in self.designs])
        out["kcm_C_diag_max"] = np.array([d.kcm_C_diag_max for d in self.designs])
        out["kcm_C_diag_mean"] = np.array([d.kcm_C_diag_mean for d in self.designs])
        return out


def design_sweep(
    params_grid: ParamsGrid,
    q_grid: QGrid,
    request: SweepRequest | None = None,
    /,
    *,
    variant: str = "3ups_pu",
    client: Any = None,
    chunk_designs: int = 4,
    max_designs: int | None = None,
    **options: Any,
) -> DesignSweepResult:
    """Evaluate every design of ``params_grid`` over its pose grid and summarize it.

    Args:
        params_grid: Either a mapping of generator parameter names to lists of
            values (their Cartesian product is the set of designs, the last
            name varying fastest), or a sequence of mappings, one per design.
            Names are those of :class:`upspu_pin.DesignParameters` (rb, rp,
            base_angle [deg], m, passive, ...).
        q_grid: Axis name or alias to values [m, rad] or a grid string such
            as ``"0.3:1.0:15"`` or ``"0:20:5deg"``; see the module doc for
            axes that a design lacks or that are left out.
        request: The sweeps' options (:class:`~upspu_pin.batch.request.SweepRequest`):
            ``k`` [N/m] and ``c`` [m/N], one value or one per leg (then every design
            must have that many legs); ``kernel``; ``max_poses``, the pose limit of one
            design's grid (None: ``UPSPU_MAX_POSES`` or the default of
            :mod:`upspu_pin.batch.budget`). A summary holds the paper's three models:
            ``models`` and ``full`` are refused.
        variant: The registered variant whose parameters the designs override.
        client: A ``dask.distributed.Client`` to run on, or None (in-process).
        chunk_designs: Designs per task.
        max_designs: The limit on the number of designs (None: ``UPSPU_MAX_DESIGNS`` or the default).
        **options: Fields of the request to set or replace, by name.

    Returns:
        One summary per design, in grid order; a design that failed at run
        time has its :attr:`DesignSummary.error` set.

    Raises:
        UnknownNameError: Unknown variant, parameter, axis or kernel.
        ParameterError: Bad parameter values (the error names the design),
            ``k`` or ``c`` that do not fit a design, a bad ``q_grid`` value,
            an empty grid, or a ``client`` without ``map`` and ``gather``.
        SizeLimitError: Too many designs, or too many poses in a design's grid.
        MissingDependencyError: ``client`` given without dask.distributed
            installed, or ``kernel="numba"`` without numba.
    """
    req = request_of(request, options)
    if req.models or req.full:
        raise ParameterError("models" if req.models else "full", req.models or req.full,
                             "the paper's three models without full matrices (a design summary holds "
                             "their diagonals and traces); sweep one design with up.sweep for more")
    k, c, kernel, max_poses = req.k, req.c, req.kernel, req.max_poses
    base = get_variant(variant)
    if isinstance(chunk_designs, bool) or not isinstance(chunk_designs, int) or chunk_designs < 1:
        raise ParameterError("chunk_designs", chunk_designs, "a whole number >= 1")
    select_kernel(kernel)
    if client is not None:
        check_client(client, feature="design_sweep(client=...)")
    check_designs(_design_count(params_grid), poses=0, max_designs=max_designs)
    designs = _designs(params_grid)
    parsed = [_parse_design(i, params, base.params) for i, params in enumerate(designs)]
    _check_axes(parsed, q_grid)
    counts = _axis_counts(q_grid)
    total = 0
    for i, design in enumerate(parsed):
        _check_actuators(i, design, k=k, c=c)
        poses = math.prod(counts.get(code, 1) for code in PASSIVE_CODES[design.passive])
        _noted(i, check_poses, poses, n=design.n, m=design.m, max_poses=max_poses)
        total += poses
    check_designs(len(designs), poses=total, max_designs=max_designs)
    indexed = list(enumerate(designs))
    chunks = [indexed[i : i + chunk_designs] for i in range(0, len(indexed), chunk_designs)]
    given: dict[str, Any] = {"variant": variant, "q_grid": dict(q_grid), "k": k, "c": c, "kernel": kernel}
    if client is None:
        parts = [summarize_designs([d for _, d in chunk], **given) for chunk in chunks]
    else:
        outcomes = map_ordered(client, summarize_designs, [[d for _, d in chunk] for chunk in chunks],
                               **given)
        parts = [_gathered(outcome, chunk, parsed) for outcome, chunk in zip(outcomes, chunks)]
    summaries = tuple(s for part in parts for s in part)
    return DesignSweepResult(variant, summaries, TWIST_AXES, _scalar(k), _scalar(c), _grid_axes(params_grid))


def _grid_axes(params_grid: ParamsGrid) -> tuple[tuple[str, tuple[object, ...]], ...] | None:
    """The axes of a parameter grid given as a mapping (the order of :func:`_designs`), else None."""
    if not isinstance(params_grid, Mapping):
        return None
    return tuple((name, tuple(_values(params_grid[name]))) for name in params_grid)


def _values(values: object) -> list[object]:
    """A mapping's entry as its list of values (one value is a list of one)."""
    if isinstance(values, (str, bytes)) or not isinstance(values, Sequence | np.ndarray):
        return [values]
    return list(values)


def _scalar(value: float | Sequence[float]) -> float:
    """``value`` as one float when it is one (the result's ``k``/``c``); NaN for per-leg values."""
    array = np.asarray(value, dtype=float)
    return float(array) if array.ndim == 0 else math.nan


def _noted(index: int, check: Any, *args: Any, **kwargs: Any) -> Any:
    """Run ``check``; an error it raises gets a note naming the design."""
    try:
        return check(*args, **kwargs)
    except UpspuError as exc:
        exc.add_note(f"design {index}")
        raise


def _parse_design(index: int, params: dict[str, object], base: DesignParameters) -> DesignParameters:
    design: DesignParameters = _noted(index, parse_parameters, params, base=base)
    return design


def _check_actuators(index: int, design: DesignParameters, *, k: object, c: object) -> None:
    _noted(index, per_leg, "k", k, design.m)
    _noted(index, per_leg, "c", c, design.m)


def _axis_counts(q_grid: QGrid) -> dict[str, int]:
    """The number of values of each ``q_grid`` axis, by joint code (px ... rz), each checked."""
    counts: dict[str, int] = {}
    for name, raw in q_grid.items():
        code = _code_of(name)
        unit = "m" if code[0] == "p" else "rad"
        if isinstance(raw, str):
            count = parse_values(raw, unit=unit, axis=name).count
        else:
            try:
                values = np.atleast_1d(np.asarray(raw, dtype=float)).reshape(-1)
            except (TypeError, ValueError):
                raise ParameterError(name, raw, "one or more finite values") from None
            if values.size == 0 or not np.isfinite(values).all():
                raise ParameterError(name, raw, "one or more finite values")
            count = values.size
        if code in counts:
            raise ParameterError(name, raw, f"each axis once ({code} is given twice)")
        counts[code] = count
    return counts


def _code_of(name: str) -> str:
    for code in ("px", "py", "pz", "rx", "ry", "rz"):
        if name.lower() in _aliases_of(code):
            return code
    raise UnknownNameError("grid axis", name, sorted(set().union(*map(_aliases_of, PASSIVE_CODES["PPPS"]))))


def _gathered(
    outcome: Outcome[list[DesignSummary]], chunk: list[tuple[int, dict[str, object]]],
    parsed: list[DesignParameters],
) -> list[DesignSummary]:
    """A chunk's summaries from the cluster, or failed summaries if its task failed."""
    if outcome.error is None and outcome.value is not None:
        return list(outcome.value)
    exc = outcome.error  # a lost worker, a pickling error...: the other chunks are kept
    why = f"the task failed: {type(exc).__name__}: {exc}"
    return [_failed(params, parsed[i], why) for i, params in chunk]


def _design_count(params_grid: ParamsGrid) -> int:
    """The number of designs, computed without building them."""
    if isinstance(params_grid, Mapping):
        sizes = []
        for values in params_grid.values():
            single = isinstance(values, (str, bytes)) or not isinstance(values, Sequence | np.ndarray)
            sizes.append(1 if single else len(values))
        return math.prod(sizes)
    return len(params_grid) if isinstance(params_grid, Sequence) else 0


def summarize_designs(
    designs: Sequence[dict[str, object]],
    *,
    variant: str,
    q_grid: QGrid,
    k: float,
    c: float,
    kernel: str,
) -> list[DesignSummary]:
    """Load, sweep and summarize a chunk of designs (the unit of work of a task).

    A design that fails gives a summary with :attr:`DesignSummary.error` set;
    the others are computed as usual.
    """
    out = []
    for params in designs:
        try:
            out.append(_summarize(params, variant=variant, q_grid=q_grid, k=k, c=c, kernel=kernel))
        except Exception as exc:  # one bad design must not lose the others
            design = parse_parameters(params, base=get_variant(variant).params)
            kind = "" if isinstance(exc, UpspuError) else f"internal error {type(exc).__name__}: "
            out.append(_failed(params, design, kind + " ".join(str(exc).split())))
    return out


def _failed(params: dict[str, object], design: DesignParameters, error: str) -> DesignSummary:
    nan6 = np.full(6, np.nan)
    return DesignSummary(
        params=dict(params), design=design, n_poses=0, n_workspace=0, n_valid=0,
        tsm_C_trace_max=math.nan, tsm_C_trace_mean=math.nan, kcm_C_trace_max=math.nan,
        kcm_C_trace_mean=math.nan, dsm_C_trace_max=math.nan, dsm_C_trace_mean=math.nan,
        kcm_C_diag_max=nan6, kcm_C_diag_mean=nan6.copy(), sigma_min_min=math.nan,
        condition_max=math.nan, error=error or "failed",
    )


def _summarize(
    params: dict[str, object], *, variant: str, q_grid: QGrid, k: float, c: float, kernel: str
) -> DesignSummary:
    robot = load(variant, **params)
    design = robot.params if robot.params is not None else get_variant(variant).params
    aliases = axis_aliases(robot)
    axes = {name: values for name, values in q_grid.items() if name.lower() in aliases}
    grid = pose_grid(robot, axes, defaults=home_pose(robot) or {})  # the one rule for unset axes
    result = sweep(robot, grid.q, k=k, c=c, kernel=kernel)
    valid = result.valid
    workspace = ~(result.outside_joint_limits | result.outside_strokes | result.outside_u_limits)

    def over(values: np.ndarray, mask: np.ndarray, reduce: str) -> Any:
        if not mask.any():
            return np.full(values.shape[1:], np.nan) if values.ndim > 1 else math.nan
        picked = values[mask]
        out = getattr(np, reduce)(picked, axis=0)
        return out if values.ndim > 1 else float(out)

    return DesignSummary(
        params=dict(params),
        design=design,
        n_poses=len(result),
        n_workspace=int(workspace.sum()),
        n_valid=int(valid.sum()),
        tsm_C_trace_max=over(result.tsm_C_trace, valid, "max"),
        tsm_C_trace_mean=over(result.tsm_C_trace, valid, "mean"),
        kcm_C_trace_max=over(result.kcm_C_trace, valid, "max"),
        kcm_C_trace_mean=over(result.kcm_C_trace, valid, "mean"),
        dsm_C_trace_max=over(result.dsm_C_trace, valid, "max"),
        dsm_C_trace_mean=over(result.dsm_C_trace, valid, "mean"),
        kcm_C_diag_max=over(result.kcm_C_diag, valid, "max"),
        kcm_C_diag_mean=over(result.kcm_C_diag, valid, "mean"),
        sigma_min_min=over(result.sigma_min, workspace, "min"),
        condition_max=over(result.condition, workspace, "max"),
    )


def _designs(params_grid: ParamsGrid) -> list[dict[str, object]]:
    if isinstance(params_grid, Mapping):
        names = list(params_grid)
        lists = [_values(params_grid[name]) for name in names]
        designs = [dict(zip(names, combo)) for combo in itertools.product(*lists)]
    else:
        designs = [dict(d) for d in params_grid]
    if not designs:
        raise ParameterError("params_grid", params_grid, "at least one design")
    return designs


def _check_axes(designs: list[DesignParameters], q_grid: QGrid) -> None:
    """Raise for an axis that no design of the grid has (checked before any work)."""
    codes = {design.passive for design in designs}
    known: set[str] = set()
    for code in codes:
        for joint_code in PASSIVE_CODES[code]:
            known.update(_aliases_of(joint_code))
    for name in q_grid:
        if name.lower() not in known:
            raise UnknownNameError("grid axis", name, sorted(known))


def _aliases_of(code: str) -> set[str]:
    """Every spelling of joint code ``code`` (the pose grammar's, :mod:`upspu_pin.description.axes`)."""
    return {*code_aliases(code), f"passive_{code}"}
