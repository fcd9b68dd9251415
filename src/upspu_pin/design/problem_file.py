"""A design problem and its run options from a TOML file (``upspu-pin optimize PROBLEM.toml``).

The file::

    variant = "3ups_pu"          # the registered variant whose other parameters are kept
    k = 1000.0                   # actuator stiffness [N/m] (optional)
    c = 1e-3                     # actuator compliance [m/N] (optional)

    [run]                        # all optional
    evaluations = 400
    population = 16
    offspring = 16
    algorithm = "auto"           # nsga2, smsemoa, de, ga
    seed = 0

    [[parameters]]
    name = "rb"
    lower = 0.1
    upper = 0.3

    [[parameters]]
    name = "m"
    choices = [3, 4]

    [[objectives]]
    name = "worst_compliance"    # model = "tsm", measure = "trace", percentile = 95.0

    [[constraints]]
    name = "leg_clearance"
    bound = 0.005

    [workspace]                  # a pose grid in the package's grammar (axes not given: home) ...
    grid = ["z=0.6:1.0:5", "theta2=-20:20:5deg", "theta3=-20:20:5deg"]
    # ... or explicit poses: poses = [[0.8, 0.0, 0.0], ...]
    # with passive = categorical: one table per code, [workspace.PU], [workspace.PS]

Every key is checked (an unknown key is an error naming the known ones),
then the problem is built (:class:`~upspu_pin.design.problem.DesignProblem`
checks the rest): a bad file fails with one error before any design is
evaluated.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from upspu_pin.batch.grid import parse_grid
from upspu_pin.description.load import load
from upspu_pin.description.parameters import PASSIVE_CODES
from upspu_pin.description.registry import VARIANTS
from upspu_pin.design.files import PROBLEM_FILE_LIMIT, read_regular_file
from upspu_pin.design.problem import Constraint, DesignProblem, Objective, Parameter
from upspu_pin.errors import ModelFileError, ParameterError, UnknownNameError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

_TOP = ("variant", "k", "c", "run", "parameters", "objectives", "constraints", "workspace")
_RUN = ("evaluations", "population", "offspring", "algorithm", "seed")
_PARAMETER = ("name", "lower", "upper", "choices")
_OBJECTIVE = ("name", "model", "measure", "percentile")
_CONSTRAINT = ("name", "bound")
_WORKSPACE = ("grid", "poses")
#: Keys an entry must have besides its name.
_REQUIRED = {"constraints": ("bound",)}


@dataclass(frozen=True)
class RunOptions:
    """The ``[run]`` table: the options of :func:`upspu_pin.design.optimize`."""

    evaluations: int = 400
    population: int = 16
    offspring: int | None = None
    algorithm: str = "auto"
    seed: int = 0


def read_problem(path: str | os.PathLike[str]) -> tuple[DesignProblem, RunOptions]:
    """Read and check a problem file (see the module).

    The file must be a regular file of at most
    :data:`~upspu_pin.design.files.PROBLEM_FILE_LIMIT` bytes (a FIFO or a
    device is refused before it is opened).

    Raises:
        ModelFileError: The file cannot be read, is not a regular file, or is too large.
        ParameterError: Not TOML, or a key or value is bad.
        UnknownNameError: An unknown key, variant, parameter, objective, constraint or axis.
        ConfigurationError: Bad task poses.
    """
    raw = read_regular_file(path, limit=PROBLEM_FILE_LIMIT, what="a problem file")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ModelFileError(str(path), f"cannot read: not UTF-8 text ({exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError("problem file", str(path), f"a TOML file ({exc})") from None
    except RecursionError:
        raise ParameterError("problem file", str(path), "a TOML file of a problem (its arrays or tables "
                             "are nested too deep)") from None
    return problem_from_dict(data)


def problem_from_dict(data: Mapping[str, Any]) -> tuple[DesignProblem, RunOptions]:
    """The problem and run options of a parsed problem file (see :func:`read_problem`)."""
    _keys("problem", data, _TOP)
    variant = data.get("variant")
    if not isinstance(variant, str) or variant not in VARIANTS:
        raise UnknownNameError("variant", str(variant), tuple(VARIANTS))
    run = _table("run", data.get("run", {}))
    _keys("[run]", run, _RUN)
    options = RunOptions(**run)
    parameters = tuple(_entry("parameters", item, _PARAMETER, Parameter, tuples=("choices",))
                       for item in _array("parameters", data.get("parameters")))
    objectives = tuple(_entry("objectives", item, _OBJECTIVE, Objective)
                       for item in _array("objectives", data.get("objectives")))
    constraints = tuple(_entry("constraints", item, _CONSTRAINT, Constraint)
                        for item in _array("constraints", data.get("constraints", []), empty=True))
    extra = {name: data[name] for name in ("k", "c") if name in data}
    workspace = _workspace(variant, parameters, _table("workspace", data.get("workspace")))
    problem = DesignProblem(variant, parameters=parameters, objectives=objectives, workspace=workspace,
                            constraints=constraints, **extra)
    return problem, options


def _keys(where: str, table: Mapping[str, Any], known: tuple[str, ...]) -> None:
    for key in table:
        if key not in known:
            raise UnknownNameError(f"key of {where}", str(key), known)


def _table(name: str, value: object) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise ParameterError(name, value, f"a table [{name}]")
    return value


def _array(name: str, value: object, *, empty: bool = False) -> list[Mapping[str, Any]]:
    if not isinstance(value, list) or (not value and not empty) \
            or not all(isinstance(v, Mapping) for v in value):
        raise ParameterError(name, value, f"an array of tables [[{name}]]{'' if empty else ', at least one'}")
    return value


def _entry(where: str, item: Mapping[str, Any], known: tuple[str, ...], kind: Any,
           tuples: tuple[str, ...] = ()) -> Any:
    _keys(f"[[{where}]]", item, known)
    if not isinstance(item.get("name"), str):
        raise ParameterError(f"[[{where}]] name", item.get("name"), "a name (a string)")
    for key in _REQUIRED.get(where, ()):
        if key not in item:
            raise ParameterError(f"[[{where}]] {item['name']}", dict(item), f"a {key} = ... key")
    for key in ("model", "measure"):
        if key in item and not isinstance(item[key], str):
            raise ParameterError(f"[[{where}]] {item['name']} {key}", item[key], "a string")
    values = {k: tuple(v) if k in tuples and isinstance(v, list) else v for k, v in item.items()}
    return kind(**values)


def _workspace(variant: str, parameters: tuple[Parameter, ...],
               table: Mapping[str, Any]) -> Any:
    base = VARIANTS[variant].params
    codes = next((tuple(str(c) for c in p.choices) for p in parameters if p.name == "passive"), None)
    if codes is None:
        return _poses(variant, {}, table, where="[workspace]")
    for code in codes:
        if code not in PASSIVE_CODES:
            raise UnknownNameError("passive code", code, tuple(PASSIVE_CODES))
    _keys("[workspace]", table, codes)
    out = {}
    for code in codes:
        if code not in table:
            raise ParameterError("workspace", code, f"a table [workspace.{code}] for each passive code "
                                 f"({', '.join(codes)})")
        m = max(base.m, len(PASSIVE_CODES[code]))
        out[code] = _poses(variant, {"passive": code, "m": m}, _table(f"workspace.{code}", table[code]),
                           where=f"[workspace.{code}]")
    return out


def _poses(variant: str, params: dict[str, object], table: Mapping[str, Any], *, where: str) -> Any:
    """The poses of a workspace table: a grid's, or the file's list as it is (DesignProblem checks it)."""
    _keys(where, table, _WORKSPACE)
    if ("grid" in table) == ("poses" in table):
        raise ParameterError(where, dict(table),
                             "either grid = [\"z=0.6:1.0:5\", ...] or poses = [[...], ...]")
    if "poses" in table:
        return table["poses"]
    grid = table["grid"]
    if not isinstance(grid, list) or not all(isinstance(g, str) for g in grid):
        raise ParameterError(f"{where} grid", grid, "a list of AXIS=VALUES strings, e.g. [\"z=0.6:1.0:5\"]")
    return parse_grid(load(variant, **params), grid).q
