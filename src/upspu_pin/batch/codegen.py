r"""The source of the compiled kernel of one robot structure: straight-line code, one lane a pose.

:mod:`upspu_pin.batch.kernel_numba` compiles, with numba, a module that this
file writes for each *structure* (:class:`Structure`): the number of legs and
of passive joints, each joint's kind, whether its axis is a coordinate axis,
and whether its placement (and the platform's) moves or turns. The numbers
(axes, placements, attachment points, k, c) stay data: one compiled kernel
serves every geometry of a structure, for example every design of a design
sweep.

Why generate code: a kernel written for any n and m must keep every
intermediate (the 3 × 3 rotations, J_s, J_rigid, the Jacobi SVD's A) in
arrays and loop over their entries, loading and storing each value for every
operation. Here every step of a block of :data:`LANES` poses is one loop over
the lanes whose body is straight-line code on scalar locals, so the
intermediates live in registers and LLVM runs the loop on SIMD lanes. The
scratch of a block is one 1-D array whose rows sit at constant offsets (row r
of lane l at ``r * LANES + l``), which lets LLVM prove that the rows do not
overlap. Products with the constants 0 and 1 of coordinate axes and identity
placements are simplified away while the code is written.

The algorithm is the numpy kernel's (:mod:`upspu_pin.batch.kernel_numpy`),
step by step: forward kinematics, J_s, J_rigid, the one-sided Jacobi SVD
(the same rotation, or its series where the angle is small, the same
tolerance, at most the same number of sweeps), but of :math:`R^T` from a QR
factorization of J, which gives V without
accumulating it (see :func:`_init_function`); then the models from V and
the singular values, then the validity rule's
screen (:class:`upspu_pin.kinematics.validity.Screen`) by the rule's own
functions, which the module compiles with it. The tests compare both kernels
with the Pinocchio definition at random geometries.
"""

from __future__ import annotations

import hashlib
import inspect
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from upspu_pin.batch.geometry import REVOLUTE, KernelGeometry
from upspu_pin.kinematics import validity as _validity

#: Poses per block (SIMD lanes of the loops).
LANES = 32
#: Version of the generated code; part of every module's name.
VERSION = 9
#: The largest ``|gamma / (beta - alpha)|`` of a Jacobi pair that a lane rotates by the series of
#: :func:`_series_rotation` (above it, by the exact rotation).
SMALL_ANGLE = 1e-3

#: Axis codes: a coordinate axis exactly, or a general unit vector (data).
_AXIS_CODES: dict[tuple[float, ...], str] = {(1.0, 0.0, 0.0): "x", (0.0, 1.0, 0.0): "y",
                                            (0.0, 0.0, 1.0): "z"}


@dataclass(frozen=True)
class Structure:
    """What the generated code depends on; everything else is data.

    Attributes:
        m: Legs.
        joints: One code per passive joint: ``"P"`` or ``"R"`` then the axis
            (``x``, ``y``, ``z``, or ``g`` for a general axis), then ``s`` if the
            placement has a translation and ``t`` if it has a rotation.
        platform: ``s`` / ``t`` likewise for the platform frame in the last joint's frame.
    """

    m: int
    joints: tuple[str, ...]
    platform: str

    @property
    def n(self) -> int:
        """Passive joints."""
        return len(self.joints)

    @property
    def key(self) -> str:
        """A file-name-safe name of the structure."""
        return f"m{self.m}_{'-'.join(self.joints)}_p{self.platform or '0'}"


def structure_of(geom: KernelGeometry) -> Structure:
    """The structure of the packed geometry ``geom``."""
    codes = []
    for j in range(geom.n):
        kind = "R" if int(geom.kinds[j]) == REVOLUTE else "P"
        axis = _AXIS_CODES.get(tuple(float(v) for v in geom.axes[j]), "g")
        codes.append(kind + axis + ("s" if geom.shifted[j] else "") + ("t" if geom.turned[j] else ""))
    platform = ("s" if np.any(geom.platform_translation != 0.0) else "") + (
        "t" if np.any(geom.platform_rotation != np.eye(3)) else "")
    return Structure(m=geom.m, joints=tuple(codes), platform=platform)


# ----------------------------------------------------------------------------- expressions
# A value is a float (a constant known while writing) or a str (a variable of the code).

Value = float | str


def _fmt(v: Value) -> str:
    return repr(float(v)) if isinstance(v, float) else v


class _Writer:
    """Lines of one function body, with constant folding of 0 and 1 and fresh temporaries."""

    def __init__(self, indent: str, prefix: str = "t") -> None:
        self.lines: list[str] = []
        self.indent = indent
        self._prefix = prefix  # of the temporaries: two writers of one function use two
        self._count = 0

    def line(self, text: str) -> None:
        self.lines.append(self.indent + text)

    def let(self, expr: str, name: str | None = None) -> str:
        if name is None:
            self._count += 1
            name = f"{self._prefix}{self._count}"
        self.line(f"{name} = {expr}")
        return name

    def mul(self, a: Value, b: Value) -> Value:
        if isinstance(a, float) and isinstance(b, float):
            return a * b
        if a == 0.0 or b == 0.0:
            return 0.0
        if a == 1.0:
            return b
        if b == 1.0:
            return a
        if a == -1.0:
            return self.neg(b)
        if b == -1.0:
            return self.neg(a)
        return f"({_fmt(a)} * {_fmt(b)})"

    def neg(self, a: Value) -> Value:
        return -a if isinstance(a, float) else f"(-{a})"

    def add(self, *terms: Value) -> Value:
        const = sum(t for t in terms if isinstance(t, float))
        names = [t for t in terms if isinstance(t, str)]
        if not names:
            return float(const)
        if const != 0.0:
            names.append(_fmt(float(const)))
        return "(" + " + ".join(names) + ")" if len(names) > 1 else names[0]

    def dot(self, a: Sequence[Value], b: Sequence[Value]) -> Value:
        return self.add(*(self.mul(x, y) for x, y in zip(a, b)))

    def bind(self, v: Value, name: str | None = None) -> Value:
        """``v`` as a variable (constants stay constants)."""
        if isinstance(v, float):
            return v
        if name is None and v.isidentifier():
            return v
        return self.let(v, name)


def _row(r: int) -> str:
    return f"W[{r * LANES} + lane]"


class _Layout:
    """Row offsets of a block's scratch ``W`` (rows of LANES values)."""

    def __init__(self, n: int, m: int) -> None:
        self.n, self.m = n, m
        self.size = 0
        self.TH = self._take(n)
        self.SN = self._take(n)
        self.CS = self._take(n)
        self.P = self._take(3)
        self.Q = self._take(9)
        self.JS = self._take(6 * n)
        self.J = self._take(m * n)
        self.D = self._take(3 * m)
        self.RHO = self._take(m)
        # A and its column norms, column by column: column j of A is the n + 2 rows from
        # COL + j (n + 2): its n entries, its squared norm, and g, a Jacobi pair's gamma from its
        # test to its rotation (:func:`_sweep_function` passes a column as one 1-D view)
        self.stride = n + 2
        self.COL = self._take(n * self.stride)
        self.TOT = self._take(1)
        self.SMIN = self._take(1)
        self.SMAX = self._take(1)
        self.TSM = self._take(n)
        self.KCM = self._take(6)
        self.TR = self._take(2)  # tsm, kcm traces (the DSM is the TSM's times TOT: SweepResult)
        self.TSM_C = self._take(n * n)
        self.TSM_K = self._take(n * n)
        self.KCM_C = self._take(36)
        self.COND = self._take(1)
        self.OJL = self._take(1)  # the screen: outside joint limits, strokes; U near; singular
        self.OST = self._take(1)
        self.UN = self._take(1)
        self.SG = self._take(1)

    def a(self, i: int, j: int) -> int:
        """The row of entry (i, j) of A."""
        return self.COL + j * self.stride + i

    def nrm(self, j: int) -> int:
        """The row of the squared norm of column j of A."""
        return self.COL + j * self.stride + self.n

    def _take(self, rows: int) -> int:
        start = self.size
        self.size += rows
        return start


_DECORATOR = '@numba.njit(cache=True, error_model="numpy", nogil=True, fastmath={"contract"})'

_SINCOS = """\
{k} = math.floor({x} * _TWO_OVER_PI + 0.5)
{y} = (({x} - {k} * _PIO2_1) - {k} * _PIO2_2) - {k} * _PIO2_3
{z} = {y} * {y}
{sp} = {y} + {z} * {y} * (_S1 + {z} * (_S2 + {z} * (_S3 + {z} * (_S4 + {z} * (_S5 + {z} * _S6)))))
{hz} = 0.5 * {z}
{w} = 1.0 - {hz}
{r} = {z} * {z} * (_C1 + {z} * (_C2 + {z} * (_C3 + {z} * (_C4 + {z} * (_C5 + {z} * _C6)))))
{cp} = {w} + (((1.0 - {w}) - {hz}) + {r})
{qd} = {k} - 4.0 * math.floor(0.25 * {k})
{odd} = ({qd} == 1.0) | ({qd} == 3.0)
{s0} = {cp} if {odd} else {sp}
{c0} = {sp} if {odd} else {cp}
{s} = -{s0} if {qd} >= 2.0 else {s0}
{c} = -{c0} if ({qd} == 1.0) | ({qd} == 2.0) else {c0}"""

_HEADER = '''\
"""Generated by upspu_pin.batch.codegen (version {version}) for the structure {key}. Do not edit."""

import math

import numba
import numpy as np

from upspu_pin.kinematics import validity as _validity

# The validity rule's own functions, compiled into the screen (the rule's source hash: {rule}).
_outside = numba.njit(inline="always")(_validity.outside)
_u_near = numba.njit(inline="always")(_validity.u_near)
_singular = numba.njit(inline="always")(_validity.singular)

L = {lanes}
N = {n}
M = {m}
SIZE = {size}
_TOL2 = {tol2!r}
_SMALL2 = {small2!r}
_MAX_SWEEPS = {max_sweeps}
_REDUCTION_LIMIT = 1e5
_S1, _S2, _S3 = -1.66666666666666324348e-01, 8.33333333332248946124e-03, -1.98412698298579493134e-04
_S4, _S5, _S6 = 2.75573137070700676789e-06, -2.50507602534068634195e-08, 1.58969099521155010221e-10
_C1, _C2, _C3 = 4.16666666666666019037e-02, -1.38888888888741095749e-03, 2.48015872894767294178e-05
_C4, _C5, _C6 = -2.75573143513906633035e-07, 2.08757232129817482790e-09, -1.13596475577881948265e-11
_PIO2_1, _PIO2_2, _PIO2_3 = 1.57079632673412561417e00, 6.07710050630396597660e-11, 2.02226624871116645580e-21
_TWO_OVER_PI = 6.36619772367581382433e-01
'''


def _geometry_scalars(w: _Writer, s: Structure) -> tuple[list[list[Value]], list[list[Value]],
                                                         list[list[list[Value]]]]:
    """Load the joint axes, translations and rotations that are data (before the lane loop)."""
    axes: list[list[Value]] = []
    shifts: list[list[Value]] = []
    turns: list[list[list[Value]]] = []
    for j, code in enumerate(s.joints):
        axis = code[1]
        if axis == "g":
            axes.append([w.let(f"geom.axes[{j}, {i}]", f"ax{j}_{i}") for i in range(3)])
        else:
            axes.append([1.0 if "xyz"[i] == axis else 0.0 for i in range(3)])
        shifts.append([w.let(f"geom.translations[{j}, {i}]", f"tr{j}_{i}") for i in range(3)]
                      if "s" in code[2:] else [0.0, 0.0, 0.0])
        turns.append([[w.let(f"geom.rotations[{j}, {a}, {b}]", f"ro{j}_{a}{b}") for b in range(3)]
                      for a in range(3)] if "t" in code[2:] else
                     [[1.0 if a == b else 0.0 for b in range(3)] for a in range(3)])
    return axes, shifts, turns


def _matmul(w: _Writer, A: list[list[Value]], B: list[list[Value]], name: str) -> list[list[Value]]:
    return [[w.bind(w.add(*(w.mul(A[i][k], B[k][j]) for k in range(3))), f"{name}{i}{j}")
             for j in range(3)] for i in range(3)]


def _kinematics_function(s: Structure, lay: _Layout) -> list[str]:
    """Steps 1 to 3 for one block: TH, SN, CS rows -> P, Q, J_s, J_rigid, leg vectors, lengths."""
    n, m = s.n, s.m
    out = [_DECORATOR, "def _kinematics(W, geom):"]
    w = _Writer("    ")
    axes, shifts, turns = _geometry_scalars(w, s)
    ptr: list[Value] = ([w.let(f"geom.platform_translation[{i}]", f"pt{i}") for i in range(3)]
                        if "s" in s.platform else [0.0, 0.0, 0.0])
    prot: list[list[Value]] = ([[w.let(f"geom.platform_rotation[{a}, {b}]", f"pr{a}{b}")
                                 for b in range(3)] for a in range(3)] if "t" in s.platform else
                               [[1.0 if a == b else 0.0 for b in range(3)] for a in range(3)])
    bases = [[w.let(f"geom.base_points[{i}, {a}]", f"bs{i}_{a}") for a in range(3)] for i in range(m)]
    socks = [[w.let(f"geom.socket_points[{i}, {a}]", f"sk{i}_{a}") for a in range(3)] for i in range(m)]
    out += w.lines
    w = _Writer("        ", prefix="tl")
    R: list[list[Value]] = [[1.0 if a == b else 0.0 for b in range(3)] for a in range(3)]
    p: list[Value] = [0.0, 0.0, 0.0]
    origins: list[list[Value]] = []
    waxes: list[list[Value]] = []
    kinds = []
    for j, code in enumerate(s.joints):
        th = w.let(_row(lay.TH + j), f"th{j}")
        p = [w.bind(w.add(p[i], w.dot(R[i], shifts[j])), f"p{j}_{i}") for i in range(3)]
        if "t" in code[2:]:
            R = _matmul(w, R, turns[j], f"rt{j}_")
        ax = axes[j]
        wa = [w.bind(w.dot(R[i], ax), f"w{j}_{i}") for i in range(3)]
        waxes.append(wa)
        origins.append(list(p))
        kinds.append(code[0])
        if code[0] == "R":
            sn = w.let(_row(lay.SN + j), f"sn{j}")
            cs = w.let(_row(lay.CS + j), f"cs{j}")
            ve = w.let(f"1.0 - {cs}", f"ve{j}")
            # Rodrigues: Rot = cos I + sin [a]x + (1 - cos) a a^T
            rot: list[list[Value]] = [[0.0] * 3 for _ in range(3)]
            cross = {(0, 1): w.neg(ax[2]), (0, 2): ax[1], (1, 0): ax[2], (1, 2): w.neg(ax[0]),
                     (2, 0): w.neg(ax[1]), (2, 1): ax[0]}
            for a in range(3):
                for b in range(3):
                    term = w.add(cs if a == b else 0.0, w.mul(sn, cross.get((a, b), 0.0)),
                                 w.mul(w.mul(ax[a], ax[b]), ve))
                    rot[a][b] = w.bind(term, f"rr{j}_{a}{b}")
            R = _matmul(w, R, rot, f"r{j}_")
        else:
            p = [w.bind(w.add(p[i], w.mul(wa[i], th)), f"q{j}_{i}") for i in range(3)]
    P = [w.bind(w.add(p[i], w.dot(R[i], ptr)), f"P{i}") for i in range(3)]
    Q = _matmul(w, R, prot, "Q")
    for i in range(3):
        w.line(f"{_row(lay.P + i)} = {_fmt(P[i])}")
        for j in range(3):
            w.line(f"{_row(lay.Q + 3 * i + j)} = {_fmt(Q[i][j])}")
    # J_s columns: [w x (P - o); w] (revolute) or [w; 0] (prismatic)
    Js: list[list[Value]] = [[0.0] * n for _ in range(6)]
    for j in range(n):
        wa = waxes[j]
        if kinds[j] == "R":
            dP = [w.bind(w.add(P[i], w.neg(origins[j][i])), f"dp{j}_{i}") for i in range(3)]
            lin = [w.add(w.mul(wa[1], dP[2]), w.neg(w.mul(wa[2], dP[1]))),
                   w.add(w.mul(wa[2], dP[0]), w.neg(w.mul(wa[0], dP[2]))),
                   w.add(w.mul(wa[0], dP[1]), w.neg(w.mul(wa[1], dP[0])))]
            col = [w.bind(v, f"js{i}_{j}") for i, v in enumerate(lin)] + list(wa)
        else:
            col = [*wa, 0.0, 0.0, 0.0]
        for i in range(6):
            Js[i][j] = col[i]
            w.line(f"{_row(lay.JS + i * n + j)} = {_fmt(col[i])}")
    # Legs: d = P + Q r' - B, rho = |d|, u = d / rho, row [u; (Q r') x u] J_s
    for i in range(m):
        r = [w.bind(w.dot(Q[a], socks[i]), f"rq{i}_{a}") for a in range(3)]
        d = [w.let(f"{_fmt(P[a])} + {_fmt(r[a])} - {bases[i][a]}", f"d{i}_{a}") for a in range(3)]
        rho = w.let(f"math.sqrt({d[0]} * {d[0]} + {d[1]} * {d[1]} + {d[2]} * {d[2]})", f"rho{i}")
        inv = w.let(f"1.0 / {rho}", f"inv{i}")
        u = [w.let(f"{d[a]} * {inv}", f"u{i}_{a}") for a in range(3)]
        c = [w.bind(w.add(w.mul(r[1], u[2]), w.neg(w.mul(r[2], u[1]))), f"cx{i}_0"),
             w.bind(w.add(w.mul(r[2], u[0]), w.neg(w.mul(r[0], u[2]))), f"cx{i}_1"),
             w.bind(w.add(w.mul(r[0], u[1]), w.neg(w.mul(r[1], u[0]))), f"cx{i}_2")]
        rowv = u + c
        for a in range(3):
            w.line(f"{_row(lay.D + 3 * i + a)} = {d[a]}")
        w.line(f"{_row(lay.RHO + i)} = {rho}")
        for j in range(n):
            w.line(f"{_row(lay.J + i * n + j)} = {_fmt(w.dot(rowv, [Js[a][j] for a in range(6)]))}")
    out.append("    for lane in range(L):")
    out += w.lines
    return out


def _load_function(s: Structure, lay: _Layout) -> list[str]:
    """``_load``: TH <- the block's poses; ``_trig``: SN, CS <- sines and cosines of TH.

    fdlibm's polynomial kernels with a three-part (Cody-Waite) reduction,
    inline so that the lane loop vectorizes (no call in it: checked in the
    LLVM IR by ``benchmarks/bench_kernel.py --ir``); beyond
    ``_REDUCTION_LIMIT`` rad, where that reduction is not exact, libm. Error
    bound, measured (``bench_kernel.py --trig``, 10^6 points in [-pi, pi]
    against the x87's 80-bit sin and cos): at most 1.28 ulp for sin and 1.39
    ulp for cos (libm's: 0.52); the reduced argument is one double, not
    fdlibm's two, which costs the extra ulp.
    """
    revolute = [j for j, code in enumerate(s.joints) if code[0] == "R"]
    out = [_DECORATOR, "def _load(q, start, width, W):",
           "    for lane in range(L):",
           "        b = start + min(lane, width - 1)"]
    out += [f"        {_row(lay.TH + j)} = q[b, {j}]" for j in range(s.n)]
    out += ["", "", _DECORATOR, "def _trig(W):", "    large = 0", "    for lane in range(L):"]
    for j in revolute:
        names = {key: f"{key}_{j}" for key in
                 ("k", "y", "z", "sp", "hz", "w", "r", "cp", "qd", "odd", "s0", "c0", "s", "c")}
        out.append(f"        x{j} = {_row(lay.TH + j)}")
        out += ["        " + text for text in _SINCOS.format(x=f"x{j}", **names).splitlines()]
        out.append(f"        {_row(lay.SN + j)} = s_{j}")
        out.append(f"        {_row(lay.CS + j)} = c_{j}")
        out.append(f"        large += 0 if abs(x{j}) < _REDUCTION_LIMIT else 1")
    out += ["    if large:", "        for lane in range(L):"]
    for j in revolute:
        out += [f"            x = {_row(lay.TH + j)}",
                "            if not abs(x) < _REDUCTION_LIMIT:",
                f"                {_row(lay.SN + j)} = math.sin(x)",
                f"                {_row(lay.CS + j)} = math.cos(x)"]
    if not revolute:
        out.append("        pass")
    return out


def _init_function(s: Structure, lay: _Layout) -> list[str]:
    r"""A <- R^T of the QR factorization diag(scale) J = QR (Householder); TOT <- |J|_F^2 (unscaled).

    TOT is the same number at every call of a block (J itself is not
    scaled in place), so every call writes it: a flag saying which call
    should would be a literal ``True`` or ``False`` at its call sites, and
    numba compiles a function once for each literal (twice the time).

    Why :math:`R^T`: one-sided Jacobi on :math:`R^T` rotates its columns until
    :math:`R^T \tilde V = A` has orthogonal columns :math:`a_i`. Since
    :math:`J^T J = R^T R = A A^T`, the :math:`a_i` are :math:`\sigma_i v_i`, the
    singular values and right singular vectors of J, so V is not accumulated
    (half the work of a rotation), and :math:`C = V \Sigma^{-2} V^T =
    \sum_i a_i a_i^T / \sigma_i^4`. The QR step also makes the Jacobi sweeps
    converge at least as fast as on J itself (Drmač and Veselić's
    preconditioning; measured on the family, at most as many sweeps per block),
    and it makes A square (n x n) whatever m is.
    """
    n, m = s.n, s.m
    x = [[f"x{i}_{j}" for j in range(n)] for i in range(m)]
    out = [_DECORATOR, "def _init(W, scale):"]
    out += [f"    f{i} = scale[{i}]" for i in range(m)]
    out.append("    for lane in range(L):")
    out.append("        tot = 0.0")
    for i in range(m):
        for j in range(n):
            out.append(f"        e = {_row(lay.J + i * n + j)}")
            out.append("        tot += e * e")
            out.append(f"        {x[i][j]} = e * f{i}")
    r: list[list[str]] = [["0.0"] * n for _ in range(n)]
    for k in range(n):
        if k == m - 1:  # one entry left: R's last diagonal entry, no reflection
            r[k][k] = x[k][k]
            continue
        below = list(range(k + 1, m))
        out += [
            "        tail = " + " + ".join(f"{x[i][k]} * {x[i][k]}" for i in below),
            f"        nrm = math.sqrt({x[k][k]} * {x[k][k]} + tail)",
            f"        alpha{k} = -math.copysign(nrm, {x[k][k]})",
            f"        v0 = {x[k][k]} - alpha{k}",
            "        vtv = v0 * v0 + tail",
            "        beta = 2.0 / vtv if vtv > 0.0 else 0.0",  # a zero column: H = I
        ]
        r[k][k] = f"alpha{k}"
        for j in range(k + 1, n):
            dot = " + ".join([f"v0 * {x[k][j]}"] + [f"{x[i][k]} * {x[i][j]}" for i in below])
            out.append(f"        h = beta * ({dot})")
            out.append(f"        {x[k][j]} = {x[k][j]} - h * v0")
            out += [f"        {x[i][j]} = {x[i][j]} - h * {x[i][k]}" for i in below]
            r[k][j] = x[k][j]
    for i in range(n):  # A = R^T
        for j in range(n):
            out.append(f"        {_row(lay.a(i, j))} = {r[j][i]}")
    out.append(f"        {_row(lay.TOT)} = tot")
    return out


def _singular_vectors(s: Structure, lay: _Layout, weights: dict[str, str]) -> list[str]:
    """Lines that load the singular vectors and the weights of the models.

    ``v{j}_{a}`` is component j of sigma_a v_a (column a of A); for each
    ``prefix: scale`` of ``weights``, ``{prefix}{a}`` is ``scale / sigma_a^4``
    (sigma_a^2 being NRM; one division a column, whatever the number of
    scales), for :func:`_joint_lines` and :func:`_cartesian_lines`: then
    ``sum_a v{i}_a v{j}_a w{a}`` is ``scale`` times entry (i, j) of V Sigma^-2 V^T.
    """
    n = s.n
    lines = [f"        iw{a} = 1.0 / ({_row(lay.nrm(a))} * {_row(lay.nrm(a))})" for a in range(n)]
    lines += [f"        {prefix}{a} = {scale} * iw{a}" for prefix, scale in weights.items() for a in range(n)]
    return lines + [f"        v{i}_{a} = {_row(lay.a(i, a))}" for i in range(n) for a in range(n)]


def _off(a: int, b: int) -> str:
    """``off``: whether the pair a, b of a lane is off-diagonal (must rotate)."""
    return f"off = g * g > _TOL2 * (n{a} * n{b})"


#: Whether an off-diagonal pair's angle is small enough for :func:`_series_rotation` (d = n_b - n_a).
_SMALL = "g * g <= _SMALL2 * (d * d)"


def _exact_rotation() -> list[str]:
    """The exact Jacobi rotation of columns a, b: ``tg0``, ``co0``, ``si0`` from g, d and the norms."""
    # t = tan(theta) = sign(d) g2 / w, d = beta - alpha, g2 = 2 gamma, h = sqrt(d^2 + g2^2),
    # w = |d| + h; 1 + t^2 = 2h / w, so with r = 1 / sqrt(2 h w): cos = w r,
    # sin = sign(d) g2 r, t gamma = sign(d) 4 h gamma^2 r^2.
    return [
        "g2 = 2.0 * g",
        "h = math.sqrt(d * d + g2 * g2)",
        "w = abs(d) + h",
        "r = 1.0 / math.sqrt(2.0 * h * w)",
        "sg = math.copysign(1.0, d)",
        "tg0 = sg * 4.0 * h * g * g * r * r",
        "co0 = w * r",
        "si0 = sg * g2 * r",
    ]


def _series_rotation() -> list[str]:
    r"""The same rotation by series, for a small angle: ``tg1``, ``co1``, ``si1``.

    With :math:`u = \gamma / d` (:math:`d = \beta - \alpha`), the exact
    rotation has :math:`\tan\theta = 2u / (1 + \sqrt{1 + 4u^2}) = u - u^3 + 2u^5 - \dots`
    and :math:`\cos\theta = (1 + \tan^2\theta)^{-1/2} = 1 - t^2/2 + 3t^4/8 - \dots`.
    At :math:`|u| \le` :data:`SMALL_ANGLE` (1e-3) the terms left out
    (:math:`5u^7`, :math:`5t^6/16`) are below 1e-18: the exact rotation to
    rounding, with one division instead of two square roots and a division.
    """
    return [
        "u = g / d",
        "uu = u * u",
        "t1 = u * (1.0 - uu * (1.0 - 2.0 * uu))",
        "tt = t1 * t1",
        "co1 = 1.0 - tt * (0.5 - 0.375 * tt)",
        "tg1 = t1 * g",
        "si1 = t1 * co1",
    ]


def _rotation_lines(a: int, b: int, column: list[list[str]], indent: str, *, large: bool) -> list[str]:
    """One Jacobi rotation of columns a and b (locals ``column[i][j]``, norms ``n{a}``, ``n{b}``).

    ``g`` (their dot product) must be set. Each lane's rotation depends on its
    own pair only, so a pose's values do not depend on the other poses of its
    block (nor on the chunking):

    * the identity (the columns stay as they are, exactly) unless the pair is
      off-diagonal: ``g^2 > tol^2 n_a n_b``;
    * :func:`_series_rotation` where ``|g / (n_b - n_a)| <=`` :data:`SMALL_ANGLE`;
    * else :func:`_exact_rotation`.

    With ``large`` False, the caller has checked that no lane of the block
    needs the exact rotation, and it is left out.
    """
    lines = [_off(a, b), f"d = n{b} - n{a}", *_series_rotation()]
    if large:
        lines += [
            *_exact_rotation(),
            f"small = {_SMALL}",
            "tg = (tg1 if small else tg0) if off else 0.0",
            "co = (co1 if small else co0) if off else 1.0",
            "si = (si1 if small else si0) if off else 0.0",
        ]
    else:
        lines += ["tg = tg1 if off else 0.0", "co = co1 if off else 1.0", "si = si1 if off else 0.0"]
    lines += [f"n{a} = n{a} - tg", f"n{b} = n{b} + tg"]
    for row in column:
        xa, xb = row[a], row[b]
        lines += [f"x = {xa}", f"{xa} = co * x - si * {xb}", f"{xb} = si * x + co * {xb}"]
    return [indent + line for line in lines]


def _sweep_function(s: Structure, lay: _Layout) -> list[str]:
    """``_sweep``: one cyclic Jacobi sweep of a block, each pair rotated only where it must be.

    It rotates the n columns of A = R^T (length n), pair by pair in cyclic
    order, each lane by its own rule (:func:`_rotation_lines`: the identity,
    the series or the exact rotation). For each pair it first tests every lane
    of the block, and leaves out the work that no lane needs:

    * no lane off-diagonal (``g^2 <= tol^2 n_a n_b``): the pair is left alone;
    * every off-diagonal lane's angle small (``|g / (n_b - n_a)| <=``
      :data:`SMALL_ANGLE`): the series only;
    * else both, and each lane takes its own.

    It returns the number of (lane, pair) rotations, so 0 means that every
    pair of every lane is orthogonal to the tolerance: converged.

    The pair's code is written once, not once a pair: ``_pair_test``,
    ``_pair_exact`` and ``_pair_series`` take the two columns as 1-D views of
    the scratch (:class:`_Layout`: a column's entries, its squared norm and
    the pair's g are rows of one view, at constant offsets), and ``_sweep``
    loops over the pairs. The lane loops, and so the numbers, are those of
    one pair's code written out, but numba types and lowers about n^3 lines
    fewer (its front end, not LLVM, is most of a cold compile). Measured
    (8192 random poses around each variant's home, 32-pose blocks): after the
    QR step, 3ups_pu's second sweep has angles below 1e-7, and 89-100 % of the
    (block, pair) cases of the third and later sweeps of the other variants
    take the series; a sweep that rotates nothing costs about 1 ns a pose and
    pair (the test). Sweeps that rotate every pair of every lane first (the
    version before) were measured 0-8 % slower overall, so there are none.
    """
    n = s.n
    col = [[f"a{i}_{c}" for c in range(2)] for i in range(n)]
    views = ("X", "Y")
    load = [f"{col[i][c]} = {views[c]}[{i * LANES} + lane]" for i in range(n) for c in (0, 1)]
    load += [f"n{c} = {views[c]}[{n * LANES} + lane]" for c in (0, 1)]
    store = [f"{views[c]}[{i * LANES} + lane] = {col[i][c]}" for i in range(n) for c in (0, 1)]
    store += [f"{views[c]}[{n * LANES} + lane] = n{c}" for c in (0, 1)]
    g_row = f"Y[{(n + 1) * LANES} + lane]"
    out = [_DECORATOR, "def _pair_test(X, Y):", "    count = 0", "    large = 0", "    for lane in range(L):"]
    out += ["        " + line for line in load]
    out += ["        g = " + " + ".join(f"{col[i][0]} * {col[i][1]}" for i in range(n)),
            f"        {g_row} = g", f"        {_off(0, 1)}", "        d = n1 - n0",
            "        count += 1 if off else 0",
            f"        large += 1 if off and not ({_SMALL}) else 0",
            "    return count, large"]
    for name, large in (("_pair_exact", True), ("_pair_series", False)):
        out += ["", "", _DECORATOR, f"def {name}(X, Y):", "    for lane in range(L):"]
        out += ["        " + line for line in load]
        out += [f"        g = {g_row}"]
        out += _rotation_lines(0, 1, col, "        ", large=large)
        out += ["        " + line for line in store]
    first, step = lay.COL * LANES, lay.stride * LANES
    out += ["", "", _DECORATOR, "def _sweep(W):", "    rotated = 0", "    for lane in range(L):"]
    for j in range(n):
        out.append(f"        {_row(lay.nrm(j))} = " + " + ".join(
            f"{_row(lay.a(i, j))} * {_row(lay.a(i, j))}" for i in range(n)))
    out += [
        "    for a in range(N - 1):",
        f"        X = W[{first} + a * {step}:{first} + (a + 1) * {step}]",
        "        for b in range(a + 1, N):",
        f"            Y = W[{first} + b * {step}:{first} + (b + 1) * {step}]",
        "            count, large = _pair_test(X, Y)",
        "            if large:",
        "                rotated += count",
        "                _pair_exact(X, Y)",
        "            elif count:",
        "                rotated += count",
        "                _pair_series(X, Y)",
        "    return rotated",
    ]
    return out


def _sigma_function(s: Structure, lay: _Layout) -> list[str]:
    """NRM (sigma^2 of the plain SVD) -> SMIN, SMAX.

    The extremes of sigma^2, then two square roots, not n: a correctly rounded
    square root is monotonic, so ``sqrt(max(x))`` is ``max(sqrt(x))`` bit for bit.
    """
    n = s.n
    out = [_DECORATOR, "def _extremes(W):", "    for lane in range(L):"]
    out += [f"        s{j} = {_row(lay.nrm(j))}" for j in range(n)]
    out.append("        hi = s0")
    out.append("        lo = s0")
    for j in range(1, n):
        out.append(f"        hi = max(hi, s{j})")
        out.append(f"        lo = min(lo, s{j})")
    out.append(f"        {_row(lay.SMAX)} = math.sqrt(hi)")
    out.append(f"        {_row(lay.SMIN)} = math.sqrt(lo)")
    return out


def _screen_function(s: Structure, lay: _Layout) -> list[str]:
    """The validity rule's screen and the condition number, with the rule's own functions.

    Parts 1 and 2 (:func:`~upspu_pin.kinematics.validity.outside` on every
    passive coordinate and leg length), part 4
    (:func:`~upspu_pin.kinematics.validity.singular`), and whether a leg
    lies outside its U's safe cone (:func:`~upspu_pin.kinematics.validity.u_near`
    of the cosine ``(d_i . z_i) / rho_i``): the sweep solves those poses' U angles.
    """
    n, m = s.n, s.m
    out = [_DECORATOR, "def _screen(W, geom):"]
    out += [f"    lo{j} = geom.lower[{j}]\n    hi{j} = geom.upper[{j}]" for j in range(n)]
    out += [f"    ll{i} = geom.length_lower[{i}]\n    lu{i} = geom.length_upper[{i}]\n"
            f"    cn{i} = geom.u_cone_cos[{i}]" for i in range(m)]
    out += [f"    z{i}_{a} = geom.u_zero_directions[{i}, {a}]" for i in range(m) for a in range(3)]
    out.append("    for lane in range(L):")
    out.append("        bad = False")
    out += [f"        bad = bad | _outside({_row(lay.TH + j)}, lo{j}, hi{j})" for j in range(n)]
    out.append(f"        {_row(lay.OJL)} = 1.0 if bad else 0.0")
    out.append("        bad = False")
    for i in range(m):
        out.append(f"        bad = bad | _outside({_row(lay.RHO + i)}, ll{i}, lu{i})")
    out.append(f"        {_row(lay.OST)} = 1.0 if bad else 0.0")
    out.append("        bad = False")
    for i in range(m):
        dot = " + ".join(f"z{i}_{a} * {_row(lay.D + 3 * i + a)}" for a in range(3))
        out.append(f"        bad = bad | _u_near(({dot}) / {_row(lay.RHO + i)}, cn{i})")
    out.append(f"        {_row(lay.UN)} = 1.0 if bad else 0.0")
    out.append(f"        {_row(lay.SG)} = 1.0 if _singular({_row(lay.SMIN)}, {_row(lay.SMAX)}) else 0.0")
    out.append(f"        {_row(lay.COND)} = {_row(lay.SMAX)} / {_row(lay.SMIN)}")
    return out


def _joint_lines(s: Structure, lay: _Layout, full: bool, w: str) -> list[str]:
    """TSM (diagonal and trace, or full) of one lane, weights ``{w}{a}``."""
    n, m = s.n, s.m
    if not full:
        out = ["        tr = 0.0"]
        for i in range(n):
            out.append("        e = " + " + ".join(f"v{i}_{a} * v{i}_{a} * {w}{a}" for a in range(n)))
            out.append(f"        {_row(lay.TSM + i)} = e")
            out.append("        tr += e")
        out.append(f"        {_row(lay.TR + 0)} = tr")
        return out
    out = [f"        j{r}_{i} = {_row(lay.J + r * n + i)}" for r in range(m) for i in range(n)]
    for i in range(n):
        for j in range(n):
            out.append("        e = " + " + ".join(f"v{i}_{a} * v{j}_{a} * {w}{a}" for a in range(n)))
            out.append(f"        {_row(lay.TSM_C + i * n + j)} = e")
            out.append("        e = " + " + ".join(f"j{r}_{i} * k{r} * j{r}_{j}" for r in range(m)))
            out.append(f"        {_row(lay.TSM_K + i * n + j)} = e")
    return out


def _cartesian_lines(s: Structure, lay: _Layout, full: bool, w: str) -> list[str]:
    """KCM (diagonal and trace, or full) of one lane, M = J_s V, weights ``{w}{a}``."""
    n = s.n
    out = [f"        js{i}_{j} = {_row(lay.JS + i * n + j)}" for i in range(6) for j in range(n)]
    for i in range(6):
        for a in range(n):
            out.append(f"        m{i}_{a} = " + " + ".join(f"js{i}_{j} * v{j}_{a}" for j in range(n)))
    if not full:
        out.append("        tr = 0.0")
        for i in range(6):
            out.append("        e = " + " + ".join(f"m{i}_{a} * m{i}_{a} * {w}{a}" for a in range(n)))
            out.append(f"        {_row(lay.KCM + i)} = e")
            out.append("        tr += e")
        out.append(f"        {_row(lay.TR + 1)} = tr")
        return out
    for i in range(6):
        for j in range(6):
            out.append("        e = " + " + ".join(f"m{i}_{a} * m{j}_{a} * {w}{a}" for a in range(n)))
            out.append(f"        {_row(lay.KCM_C + 6 * i + j)} = e")
    return out


def _joint_function(s: Structure, lay: _Layout, full: bool) -> list[str]:
    """TSM and DSM from C = V diag(scale / sigma^2) V^T (sigma^2: NRM of the last SVD)."""
    name = "_joint_full" if full else "_joint"
    out = [_DECORATOR, f"def {name}(W, scale, k):"]
    if full:
        out += [f"    k{i} = k[{i}]" for i in range(s.m)]
    out.append("    for lane in range(L):")
    return out + _singular_vectors(s, lay, {"w": "scale"}) + _joint_lines(s, lay, full, "w")


def _cartesian_function(s: Structure, lay: _Layout, full: bool) -> list[str]:
    """KCM from C_c = M diag(scale / sigma^2) M^T, M = J_s V."""
    name = "_cartesian_full" if full else "_cartesian"
    out = [_DECORATOR, f"def {name}(W, scale):", "    for lane in range(L):"]
    return out + _singular_vectors(s, lay, {"w": "scale"}) + _cartesian_lines(s, lay, full, "w")


def _models_function(s: Structure, lay: _Layout) -> list[str]:
    """``_models``: :func:`_joint_function` and :func:`_cartesian_function` (diagonals) from one SVD.

    For one k and one c (the SVD of J itself serves both): one loop, one
    load of the singular vectors and one division a column for both.
    """
    out = [_DECORATOR, "def _models(W, scale_k, scale_c):", "    for lane in range(L):"]
    out += _singular_vectors(s, lay, {"wk": "scale_k", "wc": "scale_c"})
    return out + _joint_lines(s, lay, False, "wk") + _cartesian_lines(s, lay, False, "wc")


def _copy_lines(target: str, first: int, shape: tuple[int, ...], *, flag: bool = False,
                indent: str = "        ") -> list[str]:
    """Lines that copy rows from ``first`` (row-major over ``shape``) to ``target[b, ...]``, at ``lane``.

    A loop over each axis, not a line per entry: numba types and lowers one
    store, whatever the shape. ``flag``: the row is a 0.0 / 1.0 flag, stored
    as a bool.
    """
    value = f"W[{first * LANES}{{}} + lane]" + (" != 0.0" if flag else "")
    if not shape:
        return [f"{indent}{target}[b] = {value.format('')}"]
    if len(shape) == 1:
        return [f"{indent}for i in range({shape[0]}):",
                f"{indent}    {target}[b, i] = {value.format(' + i * L')}"]
    return [f"{indent}for i in range({shape[0]}):", f"{indent}    for j in range({shape[1]}):",
            f"{indent}        {target}[b, i, j] = {value.format(f' + (i * {shape[1]} + j) * L')}"]


def _store_function(s: Structure, lay: _Layout) -> list[str]:
    """The block's results -> the output arrays (lanes below ``width``; leg vectors at u_near lanes only).

    ``_store_full``: the full matrices (``kernel_full`` only).
    """
    n, m = s.n, s.m
    out = [_DECORATOR, "def _store(W, start, width, out, leg_vectors, u_near):",
           "    for lane in range(width):", "        b = start + lane"]
    out += _copy_lines("out.leg_lengths", lay.RHO, (m,))
    out += _copy_lines("out.tsm_C_diag", lay.TSM, (n,))
    out += _copy_lines("out.kcm_C_diag", lay.KCM, (6,))
    for key, row in (("tsm_C_trace", lay.TR), ("kcm_C_trace", lay.TR + 1), ("sigma_sq_sum", lay.TOT),
                     ("sigma_min", lay.SMIN), ("condition", lay.COND)):
        out += _copy_lines(f"out.{key}", row, ())
    for key, row in (("out.outside_joint_limits", lay.OJL), ("out.outside_strokes", lay.OST),
                     ("out.singular", lay.SG), ("u_near", lay.UN)):
        out += _copy_lines(key, row, (), flag=True)
    # the leg vectors of the poses whose U angles the sweep solves only (few)
    out.append(f"        if {_row(lay.UN)} != 0.0:")
    out += _copy_lines("leg_vectors", lay.D, (m, 3), indent="            ")
    out += ["", "", _DECORATOR, "def _store_full(W, start, width, out):",
            "    for lane in range(width):", "        b = start + lane"]
    out += _copy_lines("out.tsm_C", lay.TSM_C, (n, n))
    out += _copy_lines("out.tsm_K", lay.TSM_K, (n, n))
    out += _copy_lines("out.kcm_C", lay.KCM_C, (6, 6))
    return out


def _flat(lines: list[str]) -> list[str]:
    """A driver's lines with its steps written out: ``_block_kinematics(...)`` and ``_svd(W)``.

    ``_svd(W)`` is :func:`_sweep_function`'s sweeps until one rotates nothing
    (at most ``_MAX_SWEEPS``). The drivers call the steps themselves, not
    functions that call them: numba links a callee's code into its caller's
    and LLVM optimizes it again there, once a level of calls.
    """
    out = []
    for line in lines:
        indent = line[:len(line) - len(line.lstrip())]
        step = line.strip()
        if step == "_block_kinematics(q, start, width, W, geom)":
            out += [indent + "_load(q, start, width, W)", indent + "_trig(W)",
                    indent + "_kinematics(W, geom)"]
        elif step == "_svd(W)":
            out += [indent + "for _ in range(_MAX_SWEEPS):", indent + "    if _sweep(W) == 0:",
                    indent + "        break"]
        else:
            out.append(line)
    return out


def _store_kinematics_function(s: Structure, lay: _Layout) -> list[str]:
    n, m = s.n, s.m
    out = [_DECORATOR, "def _store_kinematics(W, start, width, P, Q, Js, J, lengths, leg_vectors):",
           "    for lane in range(width):", "        b = start + lane"]
    for target, row, shape in (("P", lay.P, (3,)), ("Q", lay.Q, (3, 3)), ("Js", lay.JS, (6, n)),
                               ("lengths", lay.RHO, (m,)), ("leg_vectors", lay.D, (m, 3)),
                               ("J", lay.J, (m, n))):
        out += _copy_lines(target, row, shape)
    return out


_KINEMATICS = '''\
@numba.njit(cache=True, error_model="numpy", nogil=True)
def kinematics(q, geom, P, Q, Js, J, lengths, leg_vectors):
    """Steps 1 to 3 at every pose of q, pose index first."""
    count = q.shape[0]
    W = np.empty(SIZE * L)
    for start in range(0, count, L):
        width = min(L, count - start)
        _block_kinematics(q, start, width, W, geom)
        _store_kinematics(W, start, width, P, Q, Js, J, lengths, leg_vectors)
'''


def _driver(name: str, *, full: bool) -> str:
    """The kernel's driver: ``kernel`` (diagonals and traces) or ``kernel_full`` (the full matrices too).

    Two drivers, not one with a run-time flag: a sweep without full matrices
    (the default) then never compiles the functions of the full matrices
    (about a quarter of the generated code).
    """
    def only(line: str) -> list[str]:
        return [line] if full else []

    what = "and the full matrices " if full else ""
    lines = [
        '@numba.njit(cache=True, error_model="numpy", nogil=True)',
        f"def {name}(q, geom, act, out, leg_vectors, u_near):",
        f'    """Fill ``out`` (but outside_u_limits; its diagonals {what}), ``leg_vectors`` and ``u_near``'
        ' from q (B, n), by blocks."""',
        "    count = q.shape[0]",
        "    W = np.empty(SIZE * L)",
        "    ones = np.ones(M)",
        "    for start in range(0, count, L):",
        "        width = min(L, count - start)",
        "        _block_kinematics(q, start, width, W, geom)",
        "        _init(W, ones)",
        "        _svd(W)",
        "        _extremes(W)",
        "        _screen(W, geom)",
        "        # TSM: V diag(1 / (k sigma^2)) V^T with one k, else the SVD of K^1/2 J.",
        "        if act.uniform_k:",
        "            scale_k = 1.0 / act.k[0]",
        "        else:",
        "            scale_k = 1.0",
        "        if act.uniform_c:",
        "            scale_c = act.c[0]",
        "        else:",
        "            scale_c = 1.0",
        "        if act.uniform_c and act.uniform_k:  # one SVD serves both models",
        *only("            _cartesian_full(W, scale_c)"),
        *only("            _joint_full(W, scale_k, act.k)"),
        "            _models(W, scale_k, scale_c)",
        "        else:",
        "            if act.uniform_c:",
        *only("                _cartesian_full(W, scale_c)"),
        "                _cartesian(W, scale_c)",
        "            if not act.uniform_k:",
        "                _init(W, act.sqrt_k)",
        "                _svd(W)",
        *only("            _joint_full(W, scale_k, act.k)"),
        "            _joint(W, scale_k, act.k)",
        "            if not act.uniform_c:",
        "                _init(W, act.inv_sqrt_c)",
        "                _svd(W)",
        *only("                _cartesian_full(W, scale_c)"),
        "                _cartesian(W, scale_c)",
        "        _store(W, start, width, out, leg_vectors, u_near)",
        *only("        _store_full(W, start, width, out)"),
    ]
    return "\n".join(_flat(lines)) + "\n"


def module_source(s: Structure, *, tol: float, max_sweeps: int) -> str:
    """The Python source of the compiled kernel of structure ``s``."""
    lay = _Layout(s.n, s.m)
    parts = [
        _load_function(s, lay),
        _kinematics_function(s, lay),
        _init_function(s, lay),
        _sweep_function(s, lay),
        _sigma_function(s, lay),
        _screen_function(s, lay),
        _joint_function(s, lay, full=False),
        _joint_function(s, lay, full=True),
        _cartesian_function(s, lay, full=False),
        _cartesian_function(s, lay, full=True),
        _models_function(s, lay),
        _store_function(s, lay),
        _store_kinematics_function(s, lay),
    ]
    head = _HEADER.format(version=VERSION, key=s.key, lanes=LANES, n=s.n, m=s.m, size=lay.size,
                          tol2=tol * tol, small2=SMALL_ANGLE * SMALL_ANGLE, max_sweeps=max_sweeps,
                          rule=rule_hash())
    body = "\n\n\n".join("\n".join(part) for part in parts)
    drivers = [_driver("kernel", full=False), _driver("kernel_full", full=True),
               "\n".join(_flat(_KINEMATICS.splitlines())) + "\n"]
    return head + "\n\n" + body + "\n\n\n" + "\n\n".join(drivers)


def rule_hash() -> str:
    """A hash of the validity rule's module, written into the generated source.

    The screen compiles the rule's functions into the kernel, and numba's
    cache knows only the generated file: a new rule must make a new file.
    """
    return hashlib.sha256(inspect.getsource(_validity).encode()).hexdigest()[:16]


def module_name(s: Structure, source: str) -> str:
    """The module's name: the structure and a hash of its source (a new source, a new name)."""
    digest = hashlib.sha256(source.encode()).hexdigest()[:12]
    return f"upspu_kernel_v{VERSION}_{s.key.replace('-', '_')}_{digest}"
