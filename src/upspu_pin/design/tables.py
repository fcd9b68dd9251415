"""Design results as tables and labelled datasets: design sweeps, optimiser evaluations and fronts.

* :func:`design_sweep_dataset` (``DesignSweepResult.to_xarray()``): an xarray
  ``Dataset`` with one dimension per varied parameter of a parameter grid (or
  one ``design`` dimension for a list of designs), ``units`` and ``long_name``
  on every variable;
* :func:`design_sweep_frame` (``DesignSweepResult.to_dataframe()``): one row
  per design;
* :func:`evaluations_frame` (``OptimizationResult.to_dataframe()``): one row
  per evaluated design (or per design of the front), the columns of
  ``evaluations.csv`` (:mod:`upspu_pin.design.results`) by their bare names,
  their units in ``DataFrame.attrs["units"]``.

The units are those of the parameters (:data:`~upspu_pin.design.problem.PARAMETER_UNITS`),
the objectives and constraints (their ``unit``) and the model registry
(:mod:`upspu_pin.stiffness.registry`). xarray and pandas are the ``xarray`` extra,
imported when a table is built.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from upspu_pin.batch.export import sigma_min_unit
from upspu_pin.batch.labels import SPACE_DIMS, pandas_module, unit_attrs, xarray_module
from upspu_pin.description.parameters import PASSIVE_CODES
from upspu_pin.design.optimize import OptimizationResult
from upspu_pin.design.problem import PARAMETER_UNITS
from upspu_pin.design.sweep import SUMMARY_KEYS, DesignSweepResult
from upspu_pin.stiffness import registry
from upspu_pin.stiffness.registry import TRACE_UNIT

#: The design dimension of a sweep over a list of designs.
DESIGN_DIM = "design"
#: The per-axis figures of a design summary (over ``twist_axis``).
AXIS_KEYS = ("kcm_C_diag_max", "kcm_C_diag_mean")
#: What each figure of a design summary is.
LONG_NAMES = {
    "n_poses": "poses in the design's grid",
    "n_workspace": "poses inside the joint limits and leg strokes",
    "n_valid": "workspace poses that are not singular",
    **{f"{m}_C_trace_{r}": f"{'largest' if r == 'max' else 'mean'} trace of the {m.upper()} compliance "
       "over the valid poses" for m in ("tsm", "kcm", "dsm") for r in ("max", "mean")},
    "sigma_min_min": "smallest sigma_min of J_rigid over the workspace",
    "condition_max": "largest condition number of J_rigid over the workspace",
    "kcm_C_diag_max": "largest KCM compliance per axis over the valid poses",
    "kcm_C_diag_mean": "mean KCM compliance per axis over the valid poses",
    "error": "why the design failed at run time, or empty",
    "failed": "the design failed at run time (its figures are NaN)",
}


def _units(result: DesignSweepResult) -> dict[str, dict[str, Any]]:
    """``units`` (and ``entry_units``) of every figure of a summary."""
    kcm = registry.get("kcm").quantities((), ())[0]  # Cartesian: the same for every design
    kinds = {tuple("m" if c[0] == "p" else "rad" for c in PASSIVE_CODES[d.design.passive])
             for d in result.designs}
    sigma = {sigma_min_unit(k) for k in kinds}
    out: dict[str, dict[str, Any]] = {key: {"units": "1"} for key in ("n_poses", "n_workspace", "n_valid",
                                                                       "condition_max")}
    out |= {key: {"units": TRACE_UNIT} for key in SUMMARY_KEYS if "_C_trace_" in key}
    out["sigma_min_min"] = {"units": sigma.pop() if len(sigma) == 1 else "mixed"}
    out |= {key: unit_attrs(kcm.units) for key in AXIS_KEYS}
    return out


def design_sweep_dataset(result: DesignSweepResult) -> Any:
    """``result`` as an xarray ``Dataset`` (see the module).

    Raises:
        MissingDependencyError: xarray is not installed (the ``xarray`` extra).
    """
    xr = xarray_module("DesignSweepResult.to_xarray()")
    if result.axes is not None:
        dims = tuple(name for name, _ in result.axes)
        shape = tuple(len(values) for _, values in result.axes)
        coords: dict[str, Any] = {name: (name, np.array(values), _parameter_attrs(name))
                                  for name, values in result.axes}
    else:
        dims, shape = (DESIGN_DIM,), (len(result),)
        names = dict.fromkeys(name for d in result.designs for name in d.params)
        coords = {name: (DESIGN_DIM, _effective(result, name), _parameter_attrs(name)) for name in names}
    axis_dim = SPACE_DIMS["cartesian"]
    coords[axis_dim] = (axis_dim, np.array(result.kcm_axes),
                        {"long_name": "Cartesian axis, [linear; angular]"})
    units = _units(result)
    arrays = result.as_arrays()
    data: dict[str, Any] = {}
    for key in (*SUMMARY_KEYS, *AXIS_KEYS):
        tail = (axis_dim,) if key in AXIS_KEYS else ()
        values = arrays[key].reshape(shape + arrays[key].shape[1:])
        data[key] = (dims + tail, values, {"long_name": LONG_NAMES[key], **units[key]})
    errors = np.array([d.error for d in result.designs], dtype=str).reshape(shape)
    data["error"] = (dims, errors, {"long_name": LONG_NAMES["error"]})
    data["failed"] = (dims, errors != "", {"long_name": LONG_NAMES["failed"]})
    attrs = {"variant": result.variant, "kcm_axes": list(result.kcm_axes), "k": result.k, "c": result.c}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _effective(result: DesignSweepResult, name: str) -> np.ndarray:
    """Each design's value of the parameter ``name`` (given, or the variant's where not given)."""
    return np.array([getattr(d.design, name) for d in result.designs])


def _parameter_attrs(name: str) -> dict[str, str]:
    unit = PARAMETER_UNITS.get(name, "")
    return {"long_name": f"generator parameter {name}", **({"units": unit} if unit else {})}


def design_sweep_frame(result: DesignSweepResult) -> Any:
    """``result`` as a pandas ``DataFrame``: one row per design, in grid order.

    Columns: the given parameters (each design's value, the variant's where a
    design does not give it), the figures of :data:`SUMMARY_KEYS`, the
    per-axis figures as ``kcm_C_diag_max_<axis>`` and ``kcm_C_diag_mean_<axis>``,
    and ``error``; their units in ``attrs["units"]``.

    Raises:
        MissingDependencyError: pandas is not installed (the ``xarray`` extra).
    """
    pd = pandas_module("DesignSweepResult.to_dataframe()")
    arrays = result.as_arrays()
    units = _units(result)
    names = list(dict.fromkeys(name for d in result.designs for name in d.params))
    columns: dict[str, Any] = {name: _effective(result, name) for name in names}
    unit_of = {name: PARAMETER_UNITS.get(name, "") for name in names}
    for key in SUMMARY_KEYS:
        columns[key], unit_of[key] = arrays[key], units[key]["units"]
    kcm = registry.get("kcm").quantities((), ())[0]
    for key in AXIS_KEYS:
        for i, (axis, unit) in enumerate(zip(result.kcm_axes, kcm.units)):
            columns[f"{key}_{axis}"], unit_of[f"{key}_{axis}"] = arrays[key][:, i], str(unit)
    columns["error"], unit_of["error"] = [d.error for d in result.designs], ""
    frame = pd.DataFrame(columns)
    frame.index.name = DESIGN_DIM
    frame.attrs["units"] = unit_of
    return frame


def evaluations_frame(result: OptimizationResult, *, front: bool = False) -> Any:
    """The evaluated designs of an optimisation (or its front's) as a pandas ``DataFrame``.

    One row per design, indexed by its evaluation number (``index`` in
    ``evaluations.csv``); columns: the parameters, the objectives, the
    constraints as ``constraint_<name>``, ``feasible`` and ``error``, the
    values of ``evaluations.csv`` (a front's rows sorted as ``front.csv``).

    Raises:
        MissingDependencyError: pandas is not installed (the ``xarray`` extra).
    """
    from upspu_pin.design.results import evaluation_rows

    pd = pandas_module("OptimizationResult.to_dataframe()")
    problem = result.problem
    rows = evaluation_rows(result, front=front)
    unit_of = {name: PARAMETER_UNITS.get(name, "") for name in result.parameter_names}
    unit_of |= {name: o.unit for name, o in zip(result.objective_names, problem.objectives)}
    unit_of |= {f"constraint_{c.name}": c.unit for c in problem.constraints}
    unit_of |= {"feasible": "", "error": ""}
    records = [{**r["params"], **r["objectives"],
                **{f"constraint_{k}": v for k, v in r["constraints"].items()},
                "feasible": r["feasible"], "error": r["error"]} for r in rows]
    frame = pd.DataFrame.from_records(records, index=pd.Index([r["index"] for r in rows], name="index"),
                                      columns=list(unit_of))
    frame.attrs["units"] = unit_of
    return frame
