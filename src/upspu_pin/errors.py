"""The exceptions of upspu_pin.

Every error the package raises on purpose derives from :class:`UpspuError`.
Each subclass carries the data that shows what went wrong (the bad value, the
valid choices, the smallest singular value, the residual), so that callers can
act on it and the CLI can print one clear line.
"""

from __future__ import annotations

import math
from collections.abc import Sequence


class UpspuError(Exception):
    """Base class of every error raised by upspu_pin."""


class ParameterError(UpspuError, ValueError):
    """A generator parameter or an option has a bad value.

    Attributes:
        name: The parameter's name.
        value: The value given.
        expected: What a valid value looks like.
    """

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"parameter {name}={value!r} is invalid: expected {expected}")


class UnknownNameError(UpspuError, KeyError):
    """A name (variant, parameter, model, axis) is not one of the known ones.

    Attributes:
        kind: What kind of name it is, for example ``"variant"``.
        name: The name given.
        choices: The valid names.
    """

    def __init__(self, kind: str, name: str, choices: Sequence[str]) -> None:
        self.kind = kind
        self.name = name
        self.choices = tuple(choices)
        super().__init__(name)

    def __str__(self) -> str:
        return f"unknown {self.kind} {self.name!r}; possible values are: {', '.join(self.choices)}"


class ModelFileError(UpspuError):
    """A model file cannot be found, read or parsed.

    Attributes:
        path: The file.
        reason: What is wrong with it.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"{path}: {reason}")


class ConventionError(UpspuError):
    """A URDF does not follow the nUPS-passive convention.

    Attributes:
        problem: What is missing or inconsistent.
        found: What the file has instead (frame or joint names).
    """

    def __init__(self, problem: str, found: Sequence[str] = ()) -> None:
        self.problem = problem
        self.found = tuple(found)
        listing = ", ".join(self.found) if self.found else "(none)"
        super().__init__(f"{problem}; the file has: {listing}")


class UnderactuatedError(ConventionError):
    """A robot has fewer actuated legs than degrees of freedom, so it cannot hold any pose.

    Attributes:
        source: Where the model came from.
        m: Number of actuated legs.
        n: Number of degrees of freedom (passive joints).
    """

    def __init__(self, source: str, m: int, n: int) -> None:
        self.source = source
        self.m = m
        self.n = n
        UpspuError.__init__(
            self,
            f"{source}: {m} actuated leg(s) cannot hold {n} degrees of freedom; "
            f"a robot needs m >= n (at least {n} legs)",
        )
        self.problem = str(self)
        self.found = ()


class ConfigurationError(UpspuError, ValueError):
    """Passive coordinates are malformed: wrong count, NaN or infinity.

    Attributes:
        q: The coordinates given.
        expected: What was expected, for example ``"3 values (passive_pz, ...)"``.
    """

    def __init__(self, q: object, expected: str) -> None:
        self.q = q
        self.expected = expected
        shown = " ".join(repr(q).split())
        if len(shown) > 120:
            shown = shown[:100] + f"... ({len(shown)} characters)"
        super().__init__(f"bad coordinates {shown}: expected {expected}")


class JointLimitError(ConfigurationError):
    """A joint value lies outside the joint's limits.

    Attributes:
        joint: The joint's name.
        value: Its value [m or rad].
        lower: The lower limit [m or rad].
        upper: The upper limit [m or rad].
    """

    def __init__(self, joint: str, value: float, lower: float, upper: float) -> None:
        self.joint = joint
        self.value = value
        self.lower = lower
        self.upper = upper
        UpspuError.__init__(
            self,
            f"joint {joint} = {value:.6g} is outside its limits [{lower:.6g}, {upper:.6g}]",
        )
        self.q = value
        self.expected = f"a value in [{lower:.6g}, {upper:.6g}]"


class UnreachablePoseError(UpspuError):
    """A pose cannot be reached: a leg would leave its stroke or its U limits.

    Attributes:
        leg: The leg's name.
        quantity: What is out of range, for example ``"length"``.
        value: Its value [m or rad].
        lower: The lower bound [m or rad].
        upper: The upper bound [m or rad].
    """

    def __init__(self, leg: str, quantity: str, value: float, lower: float, upper: float) -> None:
        self.leg = leg
        self.quantity = quantity
        self.value = value
        self.lower = lower
        self.upper = upper
        super().__init__(
            f"pose unreachable: {leg} {quantity} {value:.6g} is outside [{lower:.6g}, {upper:.6g}]"
        )


class SingularConfigurationError(UpspuError):
    """The pose is singular: the actuation Jacobian loses rank.

    Attributes:
        sigma_min: The smallest singular value of J_rigid [1 or m/rad].
        sigma_max: The largest singular value of J_rigid.
        threshold: The value below which ``sigma_min`` counts as singular.
    """

    def __init__(self, sigma_min: float, sigma_max: float, threshold: float) -> None:
        self.sigma_min = sigma_min
        self.sigma_max = sigma_max
        self.threshold = threshold
        super().__init__(
            f"singular configuration: smallest singular value of J is {sigma_min:.3e} "
            f"(largest {sigma_max:.3e}); needs to exceed {threshold:.3e}"
        )


class ConvergenceError(UpspuError):
    """An iterative solver did not converge.

    Attributes:
        what: Which solver, for example ``"forward kinematics"``.
        residual: The norm of the final residual [m].
        iterations: How many iterations were run.
    """

    def __init__(self, what: str, residual: float, iterations: int, hint: str = "") -> None:
        self.what = what
        self.residual = residual
        self.iterations = iterations
        extra = f"; {hint}" if hint else ""
        super().__init__(
            f"{what} did not converge: residual {residual:.3e} after {iterations} iterations{extra}"
        )


class OutputError(UpspuError):
    """A result cannot be written.

    Attributes:
        path: The destination.
        reason: Why it failed.
    """

    def __init__(self, path: str, reason: str) -> None:
        self.path = path
        self.reason = reason
        super().__init__(f"cannot write {path}: {reason}")


class ViewerError(UpspuError):
    """The meshcat viewer cannot start, reach or use its server.

    Attributes:
        url: The server's address (ZMQ or web URL), or ``""`` before it has one.
        reason: What went wrong.
    """

    def __init__(self, url: str, reason: str) -> None:
        self.url = url
        self.reason = reason
        where = f" at {url}" if url else ""
        super().__init__(f"meshcat viewer{where}: {reason}")


class PortInUseError(ViewerError):
    """The web port asked for is already in use.

    Attributes:
        host: The address the server was to listen on.
        port: The busy port.
    """

    def __init__(self, host: str, port: int) -> None:
        self.host = host
        self.port = port
        ViewerError.__init__(
            self,
            f"http://{host}:{port}/",
            f"port {port} is already in use on {host}; pick another with --port, "
            "or leave the port out to take the first free one from 7000",
        )


class LoadCapacityError(UpspuError):
    """The structure cannot carry a load: no stable equilibrium within its limits.

    Attributes:
        reason: ``"divergence"`` (Newton did not converge), ``"joint limit"``
            (the equilibrium leaves a passive joint's limits), ``"stroke"`` (a
            leg leaves its stroke), ``"singular"`` (the loaded pose is
            singular) or ``"unstable"`` (the tangent stiffness is not
            positive definite: buckling).
        load_fraction: The fraction of the load that was carried [1]; NaN
            when no equilibrium was solved (a linear model refused the load).
        residual: The norm of the final residual [N, N·m]; NaN likewise.
        iterations: Newton iterations run (0 for a linear model).
        joint: The joint or leg at fault, or ``""``.
        value: Its value [m or rad], or the smallest tangent eigenvalue.
    """

    def __init__(
        self,
        reason: str,
        *,
        load_fraction: float,
        residual: float,
        iterations: int,
        joint: str = "",
        value: float = float("nan"),
    ) -> None:
        self.reason = reason
        self.load_fraction = load_fraction
        self.residual = residual
        self.iterations = iterations
        self.joint = joint
        self.value = value
        where = f" at {joint} = {value:.6g}" if joint else ""
        if iterations == 0 and load_fraction != load_fraction:  # NaN: no statics were solved
            detail = "found from the tangent stiffness at the full load; no equilibrium was solved"
        else:
            detail = (f"equilibrium found up to {100 * load_fraction:.3g}% of the load, "
                      f"residual {residual:.3e} after {iterations} iterations")
        super().__init__(f"the load cannot be carried ({reason}{where}): {detail}")


class PrecisionError(UpspuError):
    """A model cannot be resolved in double precision at a regular but ill-conditioned pose.

    Attributes:
        model: The model, for example ``"KSM"``.
        eigenvalues: The smallest and largest eigenvalue of its stiffness.
        condition: The condition number of J_rigid at the pose.
    """

    def __init__(self, model: str, eigenvalues: tuple[float, float], condition: float) -> None:
        self.model = model
        self.eigenvalues = eigenvalues
        self.condition = condition
        super().__init__(
            f"the {model} stiffness cannot be resolved in double precision here: its eigenvalues run "
            f"from {eigenvalues[0]:.3e} to {eigenvalues[1]:.3e}, as the pose is near a singularity "
            f"(condition number of J {condition:.3e}; the squared condition number passes 1e10)"
        )


class MissingDependencyError(UpspuError, ImportError):
    """An optional package that a feature needs is not installed.

    Attributes:
        package: The package that is missing, for example ``"numba"``.
        extra: The upspu-pin extra that installs it, for example ``"fast"``.
        feature: What needs it.
    """

    def __init__(self, package: str, extra: str, feature: str) -> None:
        self.package = package
        self.extra = extra
        self.feature = feature
        super().__init__(
            f"{feature} needs {package}, which is not installed; "
            f"install it with: pip install 'upspu-pin[{extra}]'"
        )


class MissingOptionError(ParameterError):
    """A required argument or option was not given.

    Attributes:
        name: The argument or option, for example ``"--joint-stiffness"``.
        value: None (nothing was given).
        expected: What it takes.
    """

    def __init__(self, name: str, expected: str) -> None:
        self.name = name
        self.value = None
        self.expected = expected
        UpspuError.__init__(self, f"{name} is required: give {expected}")


class SingularMassError(UpspuError):
    """The reduced mass matrix is singular: some motion of the closed chain has no inertia.

    Natural frequencies need a positive definite mass matrix; a model whose
    moving bodies have zero masses (or a massless direction) has none.

    Attributes:
        smallest: The smallest eigenvalue of M_red [kg, kg·m, kg·m²].
        largest: The largest eigenvalue of M_red.
        threshold: The value that ``smallest`` has to exceed.
        axes: The passive coordinates (rows of M_red).
    """

    def __init__(self, smallest: float, largest: float, threshold: float, axes: Sequence[str]) -> None:
        self.smallest = smallest
        self.largest = largest
        self.threshold = threshold
        self.axes = tuple(axes)
        super().__init__(
            f"the reduced mass matrix is singular: smallest eigenvalue {smallest:.3e} (largest "
            f"{largest:.3e}), needs to exceed {threshold:.3e}; give the moving bodies masses and "
            f"inertias in the URDF (passive coordinates: {', '.join(self.axes)})"
        )


class SizeLimitError(ParameterError):
    """A batch job is larger than its limit: refused before any work is done.

    Attributes:
        what: What is counted, for example ``"poses"``.
        count: How many were asked for.
        limit: The limit in force.
        keyword: The keyword (and option) that raises it, for example ``"max_poses"``.
        env_var: The environment variable that raises it.
        memory: Estimated memory [bytes].
        seconds: Estimated time [s].
    """

    def __init__(
        self, what: str, count: int, limit: int, *, keyword: str, memory: float, seconds: float,
        reason: str = "",
    ) -> None:
        self.what = what
        self.count = count
        self.limit = limit
        self.keyword = keyword
        self.env_var = limit_variable(keyword)
        self.memory = memory
        self.seconds = seconds
        option = "--" + keyword.replace("_", "-")
        why = reason or f"the limit is {limit:,} {what}"
        self.name, self.value = keyword, count
        self.expected = f"at most {limit:,} {what}"
        Exception.__init__(
            self,
            f"{count:,} {what} is too large: about {format_bytes(memory)} of memory and "
            f"{format_seconds(seconds)}; {why} (raise it on purpose with {keyword}= in Python, "
            f"{option} on the command line, or {self.env_var}=N)",
        )


def limit_variable(keyword: str) -> str:
    """The environment variable that sets the limit of ``keyword``: ``max_poses`` -> ``UPSPU_MAX_POSES``."""
    return "UPSPU_" + keyword.upper()


def format_bytes(value: float) -> str:
    """``value`` bytes as ``"25.6 GB"`` (powers of 1000)."""
    if not math.isfinite(value):
        return "an unbounded amount"
    for unit in ("B", "kB", "MB", "GB", "TB", "PB"):
        if value < 1000 or unit == "PB":
            return f"{value:.3g} {unit}" if unit != "B" else f"{value:.0f} B"
        value /= 1000
    return f"{value:.3g} PB"  # pragma: no cover


def format_seconds(value: float) -> str:
    """``value`` seconds as ``"3.3 min"``, ``"2.1 h"`` or ``"4.5 years"``."""
    if not math.isfinite(value):
        return "forever"
    for unit, size in (("years", 365.25 * 86400), ("days", 86400), ("h", 3600), ("min", 60)):
        if value >= size:
            return f"{value / size:.3g} {unit}"
    return f"{value:.2g} s"


class UnholdableTargetError(UpspuError):
    """A target of a path cannot be held under its load, so it cannot be compensated.

    Attributes:
        index: The point's index in the path (from 0).
        coordinates: The names of the target's coordinates.
        target: The target's values [m, rad].
        reason: ``"stroke"``, ``"U limits"``, ``"joint limit"``, ``"singular"``,
            ``"buckling (...)"`` (each ``"(under the load)"`` when it is met on
            the way from the commands to the target) or ``"no convergence"``.
        cause: The error that shows it, with its numbers (a ``LoadCapacityError``,
            ``UnreachablePoseError``, ``JointLimitError``,
            ``SingularConfigurationError`` or ``ConvergenceError``).
    """

    def __init__(
        self, index: int, coordinates: Sequence[str], target: Sequence[float], reason: str,
        cause: UpspuError,
    ) -> None:
        self.index = index
        self.coordinates = tuple(coordinates)
        self.target = tuple(float(v) for v in target)
        self.reason = reason
        self.cause = cause
        where = ", ".join(f"{c}={v:.6g}" for c, v in zip(self.coordinates, self.target))
        super().__init__(f"path point {index} ({where}) cannot be held under its load: {reason}: {cause}")


class MeasurementError(UpspuError, ValueError):
    """A table of measurements (a CSV file or arrays) has a bad row, column or value.

    Attributes:
        source: The file or table.
        row: The row, counted from 1 among the data rows (0: the whole table or its header).
        column: The column (or array) at fault.
        value: The value found.
        expected: What a valid value looks like.
    """

    def __init__(self, source: str, row: int, column: str, value: object, expected: str) -> None:
        self.source = source
        self.row = row
        self.column = column
        self.value = value
        self.expected = expected
        where = f"row {row}, column {column}" if row else f"column {column}"
        super().__init__(f"{source}: {where}: {value!r} is invalid: expected {expected}")


class UnidentifiableError(UpspuError):
    """The measurements cannot separate the parameters asked for: the fit is refused, not made.

    The weighted identification Jacobian (residuals per relative change of
    each parameter) has fewer independent columns than parameters.

    Attributes:
        parameters: The parameters asked for.
        rank: The number of parameter combinations the data identify.
        singular_values: The Jacobian's singular values, largest first.
        identified: The combinations the data identify (relative changes, ``"0.71 k[leg1] + ..."``).
        unidentified: The combinations they cannot see.
        condition: Largest over smallest singular value (inf when one is 0).
    """

    def __init__(self, parameters: Sequence[str], rank: int, singular_values: Sequence[float],
                 identified: Sequence[str], unidentified: Sequence[str], condition: float) -> None:
        self.parameters = tuple(parameters)
        self.rank = rank
        self.singular_values = tuple(singular_values)
        self.identified = tuple(identified)
        self.unidentified = tuple(unidentified)
        self.condition = condition
        super().__init__(
            f"the measurements identify {rank} of {len(self.parameters)} parameters "
            f"({', '.join(self.parameters)}; condition {condition:.3g}): they identify "
            f"{'; '.join(self.identified) or 'nothing'}, but cannot see {'; '.join(self.unidentified)} "
            "(relative changes); add measurements with loads along other directions or at other "
            "poses, or fit fewer parameters"
        )
