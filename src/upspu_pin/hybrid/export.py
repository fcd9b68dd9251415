"""Writing a :class:`~upspu_pin.hybrid.sweep.HybridSweepResult` to CSV (units in the header) or NPZ.

Both are written atomically (:mod:`upspu_pin.io.atomic`); :func:`write_result`
picks the writer by the file name's ending (:data:`SUFFIXES`).
"""

from __future__ import annotations

import io
import os
from typing import IO, Any

import numpy as np

from upspu_pin.batch.labels import COLUMN, POSE_DIM, SPACE_DIMS, unit_attrs, xarray_module
from upspu_pin.errors import OutputError
from upspu_pin.hybrid.sweep import MASK_KEYS, HybridSweepResult
from upspu_pin.io.atomic import atomic_write_with

#: File name endings of the hybrid sweep's outputs.
SUFFIXES = (".csv", ".npz")

_TWIST = ("m", "m", "m", "rad", "rad", "rad")
_C_UNIT = {("m", "m"): "m/N", ("m", "rad"): "m/(N*m)", ("rad", "m"): "rad/N", ("rad", "rad"): "rad/(N*m)"}


#: The labels of ``tool_position``'s columns.
POSITION_AXES = ("x", "y", "z")
#: What each array of a hybrid sweep is (masks: :data:`MASK_NAMES`).
LONG_NAMES = {
    "q_passive": "passive coordinates of the parallel module",
    "arm_q": "arm joint values",
    "tool_position": "tool tip in the world",
    "C_diag": "tool compliance, diagonal",
    "C_parallel_diag": "tool compliance, the parallel module's part, diagonal",
    "C_arm_diag": "tool compliance, the arm's part, diagonal",
    "C_trace_linear": "trace of the tool compliance's linear block",
    "C_trace_angular": "trace of the tool compliance's angular block",
    "stiffness_ratio": "the arm alone's work over the hybrid's under the load",
    "C": "tool compliance",
}
MASK_NAMES = {
    "valid": "valid pose: no flag set",
    "outside_joint_limits": "a passive coordinate outside its limits",
    "outside_strokes": "a leg length outside its stroke",
    "outside_u_limits": "a leg's U joint cannot reach within its limits",
    "outside_arm_limits": "an arm joint outside its limits",
    "singular": "the parallel module is singular",
}


def entry_units(result: HybridSweepResult) -> dict[str, np.ndarray]:
    """The unit of every entry of every array of ``result.as_arrays()`` but the masks (a pose's shape)."""
    n_p = result.q_passive.shape[1]
    twist = np.array([_C_UNIT[(u, u)] for u in _TWIST])
    out = {"q_passive": np.array(result.units[:n_p]), "arm_q": np.array(result.units[n_p:]),
           "tool_position": np.array(["m"] * 3), "C_diag": twist, "C_parallel_diag": twist,
           "C_arm_diag": twist, "C_trace_linear": np.array("m/N"),
           "C_trace_angular": np.array("rad/(N*m)")}
    if result.stiffness_ratio is not None:
        out["stiffness_ratio"] = np.array("1")
    if result.C is not None:
        out["C"] = np.array([[_C_UNIT[(ui, uj)] for uj in _TWIST] for ui in _TWIST])
    return out


def columns(result: HybridSweepResult) -> list[tuple[str, str, np.ndarray]]:
    """``(name, unit, values)`` for every CSV column, in order (masks as 0/1, unit ``1``)."""
    units = entry_units(result)
    coords = np.hstack([result.q_passive, result.arm_q])
    coord_units = np.concatenate([units["q_passive"], units["arm_q"]])
    out = [(name, str(unit), coords[:, i]) for i, (name, unit) in enumerate(zip(result.coordinates,
                                                                                 coord_units))]
    out += [(f"tool_{a}", str(u), result.tool_position[:, i])
            for i, (a, u) in enumerate(zip(POSITION_AXES, units["tool_position"]))]
    for key in ("C_diag", "C_parallel_diag", "C_arm_diag"):
        values = getattr(result, key)
        out += [(f"{key}_{a}", str(u), values[:, i]) for i, (a, u) in enumerate(zip(result.axes, units[key]))]
    out += [(key, str(units[key]), getattr(result, key)) for key in ("C_trace_linear", "C_trace_angular")]
    if result.stiffness_ratio is not None:
        out.append(("stiffness_ratio", str(units["stiffness_ratio"]), result.stiffness_ratio))
    out += [(key, "1", getattr(result, key).astype(np.int8)) for key in MASK_KEYS]
    if result.C is not None:
        for i, ai in enumerate(result.axes):
            for j, aj in enumerate(result.axes):
                out.append((f"C_{ai}_{aj}", str(units["C"][i, j]), result.C[:, i, j]))
    return out


def hybrid_dataset(result: HybridSweepResult) -> Any:
    """``result`` as an xarray ``Dataset`` with one ``pose`` dimension (see :mod:`upspu_pin.batch.labels`).

    Dimensions beyond ``pose``: ``passive_joint`` (of ``q_passive``), ``arm_joint``
    (of ``arm_q``), ``position_axis`` (x, y, z of ``tool_position``), ``twist_axis``
    (the tool's [linear; angular] axes) and ``twist_axis_column`` (the columns of
    ``C``); ``units`` (and ``entry_units``) from :func:`entry_units`, the units of
    the CSV columns. The data are the result's arrays, not copies.

    Raises:
        MissingDependencyError: xarray is not installed (the ``xarray`` extra).
    """
    xr = xarray_module("HybridSweepResult.to_xarray()")
    n_p = result.q_passive.shape[1]
    twist = SPACE_DIMS["cartesian"]
    dims = {"q_passive": ("passive_joint",), "arm_q": ("arm_joint",), "tool_position": ("position_axis",),
            "C_diag": (twist,), "C_parallel_diag": (twist,), "C_arm_diag": (twist,),
            "C": (twist, twist + COLUMN)}
    units = entry_units(result)
    data: dict[str, Any] = {}
    for key, values in result.as_arrays().items():
        labels = {"long_name": LONG_NAMES[key], **unit_attrs(units[key])} if key in units else {
            "long_name": MASK_NAMES[key]}
        data[key] = ((POSE_DIM, *dims.get(key, ())), values, labels)
    axes = {"passive_joint": result.coordinates[:n_p], "arm_joint": result.coordinates[n_p:],
            "position_axis": POSITION_AXES, twist: result.axes, twist + COLUMN: result.axes}
    used = {d for value in data.values() for d in value[0]}
    coords = {name: (name, np.array(values)) for name, values in axes.items() if name in used}
    attrs: dict[str, Any] = {"coordinates": list(result.coordinates), "units": list(result.units),
                             "axes": list(result.axes), "frame": result.frame, "k": result.k.tolist(),
                             "joint_stiffness": result.joint_stiffness.tolist()}
    if result.wrench is not None:
        attrs["wrench"] = result.wrench.tolist()
    return xr.Dataset(data, coords=coords, attrs=attrs)


def write_csv(result: HybridSweepResult, path: str | os.PathLike[str]) -> None:
    """Write ``result`` as CSV: a header ``name [unit]`` per column, one row per pose (17 digits).

    Raises:
        OutputError: The file cannot be written.
    """
    cols = columns(result)
    header = ",".join(f"{name} [{unit}]" for name, unit, _ in cols)
    formats = ["%d" if values.dtype == np.int8 else "%.17g" for _, _, values in cols]

    def writer(handle: IO[bytes]) -> None:
        handle.write((header + "\n").encode("utf-8"))
        text = io.StringIO()
        np.savetxt(text, np.column_stack([values for _, _, values in cols]), fmt=formats, delimiter=",")
        handle.write(text.getvalue().encode("utf-8"))

    atomic_write_with(path, writer)


def write_npz(result: HybridSweepResult, path: str | os.PathLike[str]) -> None:
    """Write ``result.as_arrays()`` plus labels, units, ``k`` and ``joint_stiffness`` as NPZ.

    Raises:
        OutputError: The file cannot be written.
    """
    arrays = dict(result.as_arrays())
    arrays |= {"coordinates": np.array(result.coordinates), "units": np.array(result.units),
               "axes": np.array(result.axes), "k": result.k, "joint_stiffness": result.joint_stiffness}
    if result.wrench is not None:
        arrays["wrench"] = result.wrench
    atomic_write_with(path, lambda handle: np.savez(handle, **arrays))  # type: ignore[arg-type]


def write_result(result: HybridSweepResult, path: str | os.PathLike[str]) -> None:
    """Write ``result`` by the ending of ``path``: :func:`write_csv` or :func:`write_npz`.

    Raises:
        OutputError: ``path`` cannot be written, or has another ending.
    """
    name = os.fspath(path)
    if name.endswith(".csv"):
        write_csv(result, name)
    elif name.endswith(".npz"):
        write_npz(result, name)
    else:
        raise OutputError(name, "the name must end in " + ", ".join(SUFFIXES))
