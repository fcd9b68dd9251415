"""Labelled sweeps: the dimensions, coordinates, units and long names of every array of a sweep.

One layout (:func:`layout`) says, for every array of a :class:`SweepResult`,
its dimensions, its ``units`` and ``long_name`` (the CF conventions), and
the coordinates of those dimensions. :meth:`SweepResult.to_xarray
<upspu_pin.batch.result.SweepResult.to_xarray>` builds an xarray ``Dataset``
from it, and the Zarr writer (:func:`upspu_pin.batch.writers.zarr_layout`)
gives its arrays the same ``dimension_names``, attributes and coordinate
arrays, so that ``xarray.open_zarr(path)`` reopens the same dataset.

Dimensions:

* the poses: one dimension per axis of a :class:`~upspu_pin.batch.grid.PoseGrid`,
  named by the passive joint (``passive_pz``, ``passive_rx``, ...; the axis
  grammar's aliases are the coordinate's ``aliases`` attribute), its values
  the coordinate [m or rad]; for an array of poses, one ``pose`` dimension
  (and ``q`` a data variable);
* :data:`LEG_DIM` (``leg``, numbered from 1) for the leg lengths;
* the axes of a model's compliance, by its space (:data:`SPACE_DIMS`):
  ``passive_joint`` (labels the passive joints) or ``twist_axis`` (x, y, z,
  theta_x, theta_y, theta_z); a full matrix has its rows on that dimension
  and its columns on ``<dimension>_column``.

Units and long names come from the model registry
(:meth:`upspu_pin.stiffness.registry.Model.quantities`): an array whose
entries have one unit has it as ``units``; one whose entries differ (the
diagonal over prismatic and revolute joints) has ``units="mixed"`` and the
unit of each entry, in the order of its dimensions, as ``entry_units``.

xarray is an extra (``xarray``), imported only when a dataset is built
(:func:`xarray_module`).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np

from upspu_pin.batch.export import metadata, sigma_min_unit
from upspu_pin.batch.fallback import failed_key
from upspu_pin.batch.grid import PoseGrid
from upspu_pin.description.axes import code_aliases, joint_code
from upspu_pin.errors import MissingDependencyError
from upspu_pin.stiffness import registry

if TYPE_CHECKING:
    from upspu_pin.batch.result import SweepResult

#: The pose dimension of a sweep over an array of poses.
POSE_DIM = "pose"
#: The legs' dimension (coordinate: 1, 2, ..., m).
LEG_DIM = "leg"
#: The dimension of a model's axes, by the space of its compliance.
SPACE_DIMS = {"joint": "passive_joint", "cartesian": "twist_axis"}
#: The suffix of the columns' dimension of a full matrix.
COLUMN = "_column"
#: Long names of the masks (and of ``<model>_failed``).
MASK_NAMES = {
    "valid": "valid pose: not singular and, with limits, inside every limit",
    "singular": "singular pose: sigma_min <= 1e-6 sigma_max of J_rigid",
    "outside_joint_limits": "a passive coordinate outside its limits",
    "outside_strokes": "a leg length outside its stroke",
    "outside_u_limits": "a leg's U joint cannot point the leg at its socket within its limits",
}


def xarray_module(feature: str) -> ModuleType:
    """The ``xarray`` module.

    Raises:
        MissingDependencyError: xarray is not installed (the ``xarray`` extra).
    """
    try:
        import xarray
    except ImportError as exc:
        raise MissingDependencyError("xarray", "xarray", feature) from exc
    return xarray


def pandas_module(feature: str) -> ModuleType:
    """The ``pandas`` module (xarray's dependency, installed by the same extra).

    Raises:
        MissingDependencyError: pandas is not installed (the ``xarray`` extra).
    """
    try:
        return importlib.import_module("pandas")  # (no type stubs: not imported by name)
    except ImportError as exc:
        raise MissingDependencyError("pandas", "xarray", feature) from exc


@dataclass(frozen=True)
class Labelled:
    """One labelled array.

    Attributes:
        name: Its key.
        dims: Its dimensions beyond the poses' (for a coordinate: all of them).
        attrs: ``units``, ``long_name`` (and ``entry_units``, ``aliases``).
        values: A coordinate's values (None for a data variable).
    """

    name: str
    dims: tuple[str, ...]
    attrs: dict[str, Any]
    values: np.ndarray | None = None


@dataclass(frozen=True)
class Layout:
    """The labels of one sweep.

    Attributes:
        pose_dims: The dimensions of the poses: a grid's axes, or ``("pose",)``.
        pose_shape: Their sizes: the grid's shape, or ``(N,)``.
        variables: The data variables, in the order of ``as_arrays()``.
        coords: The coordinates (of the dimensions the variables use).
        attrs: The dataset's attributes (those of a Zarr store of the sweep, and more).
    """

    pose_dims: tuple[str, ...]
    pose_shape: tuple[int, ...]
    variables: tuple[Labelled, ...]
    coords: tuple[Labelled, ...]
    attrs: dict[str, Any]


def unit_attrs(units: np.ndarray) -> dict[str, Any]:
    """``units`` (and ``entry_units`` when the entries differ) from the unit of each entry."""
    flat = {str(u) for u in np.asarray(units).reshape(-1)}
    if len(flat) == 1:
        return {"units": flat.pop()}
    return {"units": "mixed", "entry_units": np.asarray(units).astype(str).tolist()}


def layout(result: SweepResult, *, grid: PoseGrid | None = None, count: int | None = None) -> Layout:
    """The labels of ``result``'s arrays (a sweep over ``grid``, or over ``count`` poses).

    Args:
        result: The sweep, or any chunk of it (for its keys, shapes and models).
        grid: The pose grid (None: an array of poses).
        count: Poses in all (None: ``len(result)``).

    Raises:
        KeyError: An array with no label (a new key that this layout does not know yet).
    """
    joints, units = result.passive_joints, result.units
    full = result.full is not None
    quantities: dict[str, tuple[registry.Quantity, str]] = {}
    for name in result.models:
        model = registry.get(name)
        for quantity in model.quantities(joints, units, full=full):
            quantities[quantity.name] = (quantity, SPACE_DIMS[model.space])
    failed = {failed_key(name): name for name in result.models}
    joint_dim = SPACE_DIMS["joint"]
    labels = {joint_dim: np.array(joints), SPACE_DIMS["cartesian"]: np.array(result.kcm_axes)}
    for quantity, dim in quantities.values():
        if any(tuple(axis) != tuple(labels[dim]) for axis in quantity.labels):
            raise ValueError(f"{quantity.name}'s labels {quantity.labels} are not those of {dim}")
    variables: list[Labelled] = []
    for key in result.as_arrays():
        if key == "q":
            if grid is None:
                variables.append(Labelled(key, (joint_dim,), {
                    "long_name": "passive coordinates", **unit_attrs(np.array(units))}))
        elif key == "leg_lengths":
            variables.append(Labelled(key, (LEG_DIM,), {"long_name": "leg lengths", "units": "m"}))
        elif key in quantities:
            quantity, dim = quantities[key]
            dims = (dim, dim + COLUMN)[:len(quantity.labels)]
            variables.append(Labelled(key, dims, {"long_name": quantity.long_name,
                                                  **unit_attrs(quantity.units)}))
        elif key == "sigma_min":
            variables.append(Labelled(key, (), {"long_name": "smallest singular value of J_rigid",
                                                "units": sigma_min_unit(units)}))
        elif key == "condition":
            variables.append(Labelled(key, (), {"long_name": "condition number of J_rigid "
                                                "(sigma_max / sigma_min)", "units": "1"}))
        elif key in MASK_NAMES:
            variables.append(Labelled(key, (), {"long_name": MASK_NAMES[key]}))
        elif key in failed:
            variables.append(Labelled(key, (), {"long_name": f"a valid pose the {failed[key].upper()}'s "
                                                "own function refused"}))
        else:
            raise KeyError(f"the array {key!r} of a sweep has no labels (upspu_pin.batch.labels)")
    used = {dim for variable in variables for dim in variable.dims}
    m = result.leg_lengths.shape[1]
    coords: list[Labelled] = []
    pose_dims: tuple[str, ...] = (POSE_DIM,)
    pose_shape: tuple[int, ...] = (len(result) if count is None else count,)
    if grid is not None:
        pose_dims, pose_shape = tuple(grid.axes), grid.shape
        for joint, values, unit in zip(grid.axes, grid.values, grid.units):
            code = joint_code(joint)
            coords.append(Labelled(joint, (joint,), {
                "long_name": f"passive coordinate {joint}", "units": unit,
                "aliases": list(code_aliases(code)) if code else []}, np.asarray(values, dtype=float)))
    for dim, values in labels.items():
        for name, what in ((dim, "rows"), (dim + COLUMN, "columns")):
            if name in used:
                word = "passive joint" if dim == joint_dim else "Cartesian axis, [linear; angular]"
                long_name = word if what == "rows" else f"{word}, matrix columns"
                coords.append(Labelled(name, (name,), {"long_name": long_name}, values))
    if LEG_DIM in used:
        coords.append(Labelled(LEG_DIM, (LEG_DIM,), {"long_name": "leg number"}, np.arange(1, m + 1)))
    attrs: dict[str, Any] = {key: value.tolist() for key, value in metadata(result).items()}
    attrs |= {"frame": result.frame, "models": list(result.models)}
    return Layout(pose_dims, pose_shape, tuple(variables), tuple(coords), attrs)


def sweep_dataset(result: SweepResult) -> Any:
    """``result`` as an ``xarray.Dataset`` (see the module): its arrays, not copies, reshaped.

    Raises:
        MissingDependencyError: xarray is not installed (the ``xarray`` extra).
    """
    xr = xarray_module("SweepResult.to_xarray()")
    labels = layout(result, grid=result.grid)
    arrays = result.as_arrays()
    data = {}
    for variable in labels.variables:
        array = arrays[variable.name]
        data[variable.name] = (labels.pose_dims + variable.dims,
                               array.reshape(labels.pose_shape + array.shape[1:]), variable.attrs)
    coords = {c.name: (c.dims, c.values, c.attrs) for c in labels.coords}
    return xr.Dataset(data, coords=coords, attrs=labels.attrs)
