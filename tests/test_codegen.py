"""The generated numba kernel: structures, the written module, and structures the family lacks.

The family's variants (coordinate axes, identity or moved placements) are
compared with the Pinocchio definition in ``test_sweep.py``. Here a kernel
geometry is built by hand with general joint axes, turned and shifted
placements, a turned platform and a single joint, and the generated kernel is
compared with the numpy kernel, which reads the same arrays with no
simplification at all.
"""

from __future__ import annotations

import ast
import math
import os
from pathlib import Path

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.batch import codegen, kernel_numpy
from upspu_pin.batch.geometry import PRISMATIC, REVOLUTE, KernelGeometry, kernel_geometry
from upspu_pin.batch.kernels import actuators, numba_available
from upspu_pin.batch.outputs import Outputs

_NO_NUMBA = not numba_available() and not os.environ.get("CI")
needs_numba = pytest.mark.skipif(_NO_NUMBA, reason="no numba")


def _rotation(rng: np.random.Generator) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def hand_geometry(kinds: list[int], rng: np.random.Generator, *, m: int, general: bool,
                  placed: bool) -> KernelGeometry:
    """A kernel geometry no variant has: general axes and placements when asked."""
    n = len(kinds)
    axes = rng.normal(size=(n, 3)) if general else np.eye(3)[rng.integers(0, 3, n)]
    axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
    rotations = np.array([_rotation(rng) if placed else np.eye(3) for _ in range(n)])
    translations = rng.normal(scale=0.05, size=(n, 3)) if placed else np.zeros((n, 3))
    angles = np.linspace(0, 2 * np.pi, m, endpoint=False)
    base = np.stack([0.3 * np.cos(angles), 0.3 * np.sin(angles), np.zeros(m)], axis=1)
    socket = np.stack([0.1 * np.cos(angles + 0.4), 0.1 * np.sin(angles + 0.4),
                       np.full(m, 0.02)], axis=1)
    return KernelGeometry(
        kinds=np.array(kinds, dtype=np.int64),
        shifted=np.abs(translations).max(axis=1) > 0.0,
        turned=np.abs(rotations - np.eye(3)).reshape(-1, 9).max(axis=1) > 0.0,
        axes=axes,
        rotations=rotations,
        translations=translations,
        platform_rotation=_rotation(rng) if placed else np.eye(3),
        platform_translation=np.array([0.0, 0.01, 0.6]) if placed else np.array([0.0, 0.0, 0.6]),
        base_points=base,
        socket_points=socket,
        lower=np.full(n, -0.5),
        upper=np.full(n, 0.5),
        length_lower=np.full(m, 0.55),
        length_upper=np.full(m, 0.75),
        u_zero_directions=np.tile([0.0, 0.0, 1.0], (m, 1)),
        u_cone_cos=np.full(m, np.cos(0.3)),
    )


def run(module: object, geom: KernelGeometry, q: np.ndarray, k: np.ndarray, c: np.ndarray
        ) -> tuple[Outputs, np.ndarray]:
    out = Outputs.allocate(len(q), geom.n, geom.m, full=True)
    vectors = np.empty((len(q), geom.m, 3))
    near = np.empty(len(q), dtype=bool)
    out.outside_u_limits[:] = False  # the sweep's part, not a kernel's
    module.evaluate(geom, q, actuators(k, c), out, vectors, near)  # type: ignore[attr-defined]
    return out, vectors, near


def test_structures_name_what_the_code_depends_on() -> None:
    robot = up.load("3ups_pu")
    structure = codegen.structure_of(kernel_geometry(robot.geometry))
    assert structure == codegen.Structure(m=3, joints=("Pz", "Rx", "Ry"), platform="")
    assert structure.key == "m3_Pz-Rx-Ry_p0"
    rng = np.random.default_rng(0)
    geom = hand_geometry([REVOLUTE, PRISMATIC], rng, m=4, general=True, placed=True)
    assert codegen.structure_of(geom) == codegen.Structure(m=4, joints=("Rgst", "Pgst"), platform="st")
    # The numbers are data: another geometry of the same structure has the same source.
    other = up.load("3ups_pu", rb=0.2, rp=0.09)
    assert codegen.structure_of(kernel_geometry(other.geometry)) == structure


def test_the_source_is_straight_line_and_named_by_its_hash() -> None:
    s = codegen.Structure(m=3, joints=("Pz", "Rx", "Ry"), platform="")
    source = codegen.module_source(s, tol=1e-14, max_sweeps=30)
    compile(source, "generated", "exec")
    name = codegen.module_name(s, source)
    assert name.startswith(f"upspu_kernel_v{codegen.VERSION}_m3_Pz_Rx_Ry_p0_")
    assert codegen.module_name(s, source + "\n") != name
    # Coordinate axes and identity placements are simplified away: no general axis is read.
    assert "geom.axes" not in source and "geom.rotations" not in source
    general = codegen.module_source(codegen.Structure(m=3, joints=("Rgst", "Pz", "Ry"), platform="s"),
                                    tol=1e-14, max_sweeps=30)
    assert "geom.axes[0, 2]" in general and "geom.rotations[0, 2, 1]" in general
    assert "geom.platform_translation[2]" in general and "geom.platform_rotation" not in general


def _calls(source: str) -> dict[str, list[ast.Call]]:
    """The calls each function of a generated module makes, by function name."""
    found: dict[str, list[ast.Call]] = {}
    for node in ast.parse(source).body:
        if isinstance(node, ast.FunctionDef):
            found[node.name] = [c for c in ast.walk(node) if isinstance(c, ast.Call)]
    return found


@pytest.mark.slow
@pytest.mark.parametrize("joints", [("Pz", "Rx", "Ry"), ("Px", "Py", "Pz", "Rx", "Ry", "Rz")])
def test_a_sweep_without_full_matrices_compiles_none_of_their_code(joints: tuple[str, ...]) -> None:
    """Two drivers, and no flag a call passes as a literal (numba compiles a function once per literal)."""
    source = codegen.module_source(codegen.Structure(m=len(joints), joints=joints, platform=""),
                                   tol=1e-14, max_sweeps=30)
    calls = _calls(source)

    def callees(name: str) -> set[str]:
        return {c.func.id for c in calls[name] if isinstance(c.func, ast.Name)}

    full = {"_joint_full", "_cartesian_full", "_store_full"}
    assert not callees("kernel") & full and full <= callees("kernel_full")
    assert callees("kernel") == callees("kernel_full") - full
    generated = set(calls)
    for name, made in calls.items():
        for call in made:
            if isinstance(call.func, ast.Name) and call.func.id in generated:
                literals = [a for a in call.args if isinstance(a, ast.Constant)]
                assert not literals, f"{name} calls {call.func.id} with a literal {literals[0].value!r}"


@pytest.mark.parametrize("joints", [("Pz", "Rx", "Ry"), ("Px", "Py", "Pz", "Rx", "Ry", "Rz")])
def test_the_code_numba_compiles_does_not_grow_with_the_jacobi_pairs(joints: tuple[str, ...]) -> None:
    """A cold compile is mostly numba typing and lowering each line, and LLVM optimizing a
    callee's code again in each caller: the Jacobi pair's code is written once (not once a
    pair), each output array is stored by one loop, and the drivers call the steps themselves."""
    source = codegen.module_source(codegen.Structure(m=len(joints), joints=joints, platform=""),
                                   tol=1e-14, max_sweeps=30)
    assert source.count("r = 1.0 / math.sqrt(2.0 * h * w)") == 1  # the exact rotation: 1 pair's
    assert source.count("u = g / d") == 2  # the series: in the exact pair's code and the series'
    calls = _calls(source)
    generated = set(calls)

    def callees(name: str) -> set[str]:
        return {c.func.id for c in calls[name] if isinstance(c.func, ast.Name) and c.func.id in generated}

    pair = {"_pair_test", "_pair_exact", "_pair_series"}
    assert callees("_sweep") == pair
    for driver in ("kernel", "kernel_full", "kinematics"):
        for step in callees(driver):
            assert callees(step) <= (pair if step == "_sweep" else set()), (driver, step)
    functions = {node.name: node for node in ast.parse(source).body if isinstance(node, ast.FunctionDef)}
    for name, targets in (("_store", 13), ("_store_full", 3), ("_store_kinematics", 6)):
        stores = [node for node in ast.walk(functions[name]) if isinstance(node, ast.Assign)
                  and isinstance(node.targets[0], ast.Subscript)]
        assert len(stores) == targets, name  # one store an output array


def _run_lines(lines: list[str], x: np.ndarray, y: np.ndarray) -> dict[str, object]:
    """Run generated lines of one lane on scalars: columns x, y as x0.. and y0.., their norms and g."""
    scope: dict[str, object] = {"math": math, "_TOL2": 1e-28, "_SMALL2": codegen.SMALL_ANGLE ** 2,
                                "n0": float(x @ x), "n1": float(y @ y), "g": float(x @ y)}
    scope.update({f"x{i}": float(v) for i, v in enumerate(x)})
    scope.update({f"y{i}": float(v) for i, v in enumerate(y)})
    exec("\n".join(lines), scope)
    return scope


def _rotate(x: np.ndarray, y: np.ndarray, *, large: bool
            ) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """One generated rotation of columns x, y: the new columns and norms, and t gamma."""
    column = [[f"x{i}", f"y{i}"] for i in range(len(x))]
    scope = _run_lines(codegen._rotation_lines(0, 1, column, "", large=large), x, y)
    return (np.array([scope[f"x{i}"] for i in range(len(x))], dtype=float),
            np.array([scope[f"y{i}"] for i in range(len(x))], dtype=float),
            float(scope["n0"]), float(scope["n1"]), float(scope["tg"]))  # type: ignore[arg-type]


def _pair(rng: np.random.Generator, u: float) -> tuple[np.ndarray, np.ndarray]:
    """Columns x, y (2 to 6 rows) whose Jacobi angle g / (|y|^2 - |x|^2) is about u."""
    rows = int(rng.integers(2, 7))
    basis = np.linalg.qr(rng.normal(size=(rows, rows)))[0]
    x = basis[:, 0] * np.exp(rng.uniform(-2, 2))
    y0 = basis[:, 1] * np.exp(rng.uniform(-2, 2))
    return x, y0 + u * (y0 @ y0 - x @ x) / (x @ x) * x  # y = y0 + e x: gamma = e |x|^2


def test_the_series_rotation_is_the_exact_rotation_to_rounding() -> None:
    """At |gamma / (beta - alpha)| up to SMALL_ANGLE, the series' cos, sin and t gamma are the exact ones.

    The exact rotation is the reference: written with two square roots and a
    division, it shares no line with the series.
    """
    rng = np.random.default_rng(7)
    worst = 0.0
    tested = 0
    for _ in range(400):
        x, y = _pair(rng, codegen.SMALL_ANGLE * np.exp(rng.uniform(np.log(1e-9), 0.0)) * rng.choice([-1, 1]))
        if abs((x @ y) / (y @ y - x @ x)) > codegen.SMALL_ANGLE:
            continue
        both = _run_lines([codegen._off(0, 1), "d = n1 - n0", *codegen._exact_rotation(),
                           *codegen._series_rotation()], x, y)
        for series, exact in (("co1", "co0"), ("si1", "si0"), ("tg1", "tg0")):
            a, b = float(both[series]), float(both[exact])  # type: ignore[arg-type]
            worst = max(worst, abs(a - b) / abs(b))
        tested += 1
    assert tested > 300 and worst < 1e-15, (tested, worst)


@pytest.mark.slow
def test_each_lane_rotates_by_its_own_rule_whether_the_block_needs_the_exact_rotation_or_not() -> None:
    """A small-angle pair gets the same bits from the sweep's two branches; a large one the exact rotation."""
    rng = np.random.default_rng(8)
    for _ in range(200):
        u = codegen.SMALL_ANGLE * np.exp(rng.uniform(np.log(1e-6), 0.0))
        x, y = _pair(rng, u)
        if abs((x @ y) / (y @ y - x @ x)) > codegen.SMALL_ANGLE:
            continue
        by_block = _rotate(x, y, large=True)
        alone = _rotate(x, y, large=False)
        for a, b in zip(by_block, alone):
            assert np.array_equal(a, b)
        # and the rotation makes the pair orthogonal
        rx, ry = by_block[0], by_block[1]
        assert abs(rx @ ry) <= 1e-15 * np.sqrt((rx @ rx) * (ry @ ry))
    large = 0
    for _ in range(200):
        x, y = _pair(rng, np.exp(rng.uniform(np.log(2 * codegen.SMALL_ANGLE), np.log(50.0))))
        large += abs((x @ y) / (y @ y - x @ x)) > codegen.SMALL_ANGLE
        if abs((x @ y) / (y @ y - x @ x)) <= codegen.SMALL_ANGLE:
            continue
        rx, ry, *_ = _rotate(x, y, large=True)
        exact = _run_lines([codegen._off(0, 1), "d = n1 - n0", *codegen._exact_rotation()], x, y)
        co, si = float(exact["co0"]), float(exact["si0"])  # type: ignore[arg-type]
        np.testing.assert_array_equal(rx, co * x - si * y)
        np.testing.assert_array_equal(ry, si * x + co * y)
    assert large > 150, large


def test_both_rotations_leave_an_orthogonal_pair_exactly_as_it_is() -> None:
    x = np.array([1.0, 2.0, 0.0])
    y = np.array([-2.0, 1.0, 3.0])  # x . y = 0
    for large in (True, False):
        rx, ry, n0, n1, tg = _rotate(x, y, large=large)
        assert np.array_equal(rx, x) and np.array_equal(ry, y) and (n0, n1, tg) == (5.0, 14.0, 0.0)


@pytest.mark.slow
@needs_numba
@pytest.mark.parametrize(("kinds", "m", "general", "placed"), [
    # Redundant legs at four joints: the numba tests of test_sweep take the registered variants'
    # leg counts only (m = n, and 4 legs on 3 joints), so m > n at n >= 4 is compiled here.
    ([REVOLUTE, PRISMATIC, REVOLUTE, REVOLUTE], 5, True, True),
    ([REVOLUTE], 2, True, False),
])
def test_generated_kernel_equals_the_numpy_kernel_on_structures_the_family_lacks(
    kinds: list[int], m: int, general: bool, placed: bool, tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from upspu_pin.batch import kernel_numba

    monkeypatch.setenv("UPSPU_KERNEL_DIR", str(tmp_path))
    rng = np.random.default_rng(len(kinds) * 10 + m)
    geom = hand_geometry(kinds, rng, m=m, general=general, placed=placed)
    q = rng.uniform(-0.6, 0.6, size=(300, geom.n))
    q[7, 0] = 3.0e5  # beyond the polynomial's reduction: libm (or a prismatic 300 km)
    # Bounds that half the poses pass: the median leg length and cosine with +z, per leg.
    kin = kernel_numpy.jacobians(geom, q)
    cosines = kin.leg_vectors[..., 2] / kin.lengths
    geom = geom._replace(
        length_lower=np.full(m, -np.inf), length_upper=np.median(kin.lengths, axis=0),
        u_cone_cos=np.median(cosines, axis=0))
    for k, c in ((np.full(m, 1500.0), np.full(m, 2e-3)),
                 (rng.uniform(500, 2000, m), rng.uniform(5e-4, 2e-3, m))):
        ours, our_vectors, our_near = run(kernel_numba, geom, q, k, c)
        ref, ref_vectors, ref_near = run(kernel_numpy, geom, q, k, c)
        # The leg vectors of the poses whose U angles the sweep solves (the numba kernel writes
        # only those; the poses in the cones are about half of these, see the bounds above).
        np.testing.assert_array_equal(our_near, ref_near)
        np.testing.assert_allclose(our_vectors[ref_near], ref_vectors[ref_near], rtol=0, atol=1e-12)
        # The screen: the same flags, bit for bit (the rule's own functions in both kernels),
        # on poses that pass and fail each part.
        flags = {"u_near": (our_near, ref_near)} | {
            key: (getattr(ours, key), getattr(ref, key))
            for key in ("outside_joint_limits", "outside_strokes", "singular")}
        for key, (a, b) in flags.items():
            np.testing.assert_array_equal(a, b, err_msg=key)
            assert 0 < b.sum() < len(b) or key == "singular", (key, b.sum())
        regular = ref.condition < 1e4  # sigma_min > 1e-4 sigma_max
        assert regular.sum() >= 100, regular.sum()
        for key, ours_array, ref_array in zip(Outputs._fields, ours, ref):
            if ours_array.dtype == bool:
                continue
            a, b = ours_array[regular], ref_array[regular]
            scale = np.max(np.abs(b), axis=tuple(range(1, b.ndim)), keepdims=True) if b.ndim > 1 \
                else np.abs(b)
            bound = np.broadcast_to(1e-10 * scale + 1e-300, a.shape)
            np.testing.assert_array_less(np.abs(a - b), bound, err_msg=key)
    assert list(tmp_path.glob("upspu_kernel_*.py")), "the module is written where it was told"


@needs_numba
def test_a_module_that_differs_from_its_source_is_written_again(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from upspu_pin.batch import kernel_numba

    geom = kernel_geometry(up.load("3ups_pu").geometry)
    structure = codegen.structure_of(geom)
    name, source = kernel_numba._source_of(structure)
    monkeypatch.setenv("UPSPU_KERNEL_DIR", str(tmp_path))
    monkeypatch.setattr(kernel_numba, "_MODULES", {})
    monkeypatch.setattr(kernel_numba, "_LAST", None)
    (tmp_path / f"{name}.py").write_text("raise RuntimeError('a damaged kernel')\n")
    module = kernel_numba.module_for(geom)
    assert (tmp_path / f"{name}.py").read_text() == source
    assert module.N == 3 and module.M == 3


@needs_numba
def test_each_geometry_gets_the_module_of_its_own_structure_whatever_was_asked_before() -> None:
    from upspu_pin.batch import kernel_numba

    three = kernel_geometry(up.load("3ups_pu").geometry)
    six = kernel_geometry(up.load("6ups_ppps").geometry)
    other_three = kernel_geometry(up.load("3ups_pu", rb=0.2).geometry)
    seen = [(kernel_numba.module_for(g).N, kernel_numba.module_for(g).M)
            for g in (three, six, three, other_three, six, six, three)]
    assert seen == [(3, 3), (6, 6), (3, 3), (3, 3), (6, 6), (6, 6), (3, 3)]
    assert kernel_numba.module_for(other_three) is kernel_numba.module_for(three)


# The pose code of 3ups_pu's kernel, in its optimized LLVM IR (a fresh compile: numba gives no IR
# for cached code): every lane loop is SIMD code, and none of it calls a function. The argument
# of the child says what to do first ("libm": generate the sines with libm's, a kernel that
# must fail the check).
_IR_CHILD = """
import json, re, sys, numpy as np, upspu_pin as up
from upspu_pin.batch import codegen, kernel_numba
from upspu_pin.batch.geometry import kernel_geometry
if sys.argv[1] == "libm":
    codegen._SINCOS = "{s} = math.sin({x})\\n{c} = math.cos({x})"
r = up.load("3ups_pu")
up.sweep(r, np.array([up.VARIANTS["3ups_pu"].home]), kernel="numba", workers=1)
ir = next(iter(kernel_numba.module_for(kernel_geometry(r.geometry)).kernel.inspect_llvm().values()))
instructions = ("llvm.sqrt", "llvm.fabs", "llvm.floor", "llvm.copysign", "llvm.fma", "llvm.fmuladd",
                "llvm.minnum", "llvm.maxnum", "llvm.smin", "llvm.smax", "llvm.lifetime", "llvm.assume",
                "llvm.vector.reduce", "NRT_incref", "NRT_decref", "NRT_MemInfo_call_dtor")
simd, calls = 0, set()
for block in re.split(r"\\n(?=[\\w.$\\"-]+:)", ir):
    if re.search(r"<\\d+ x double>", block):
        simd += 1
        calls |= {c for c in re.findall(r"call [^@\\n]*@\\"?([\\w.$]+)", block)
                  if not c.startswith(instructions)}
sines = len(re.findall(r"<\\d+ x double> @llvm\\.(?:sin|cos)\\.v|call [^@\\n]*@llvm\\.(?:sin|cos)\\.f64", ir))
print(json.dumps({"simd": simd, "calls": sorted(calls), "sines": sines}))
"""


@pytest.mark.slow
@needs_numba
@pytest.mark.parametrize("sines", ["inline", "libm"])
def test_the_pose_code_is_simd_code_without_calls(sines: str, tmp_path: Path) -> None:
    """No call in the lane loops (numba's reference counts of the scratch array at a step's entry
    and exit share their blocks, once per step and 32 poses); libm's sines would be calls."""
    import json
    import subprocess
    import sys

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba"),
               UPSPU_KERNEL_DIR=str(tmp_path / "kernels"))
    run = subprocess.run([sys.executable, "-c", _IR_CHILD, sines], env=env, capture_output=True,
                         text=True, check=True, timeout=900)
    found = json.loads(run.stdout)
    assert found["simd"] > 10, found  # the steps' lane loops, vectorized
    if sines == "inline":
        assert found["calls"] == [], found  # libm's sines: only in the scalar fallback (> 1e5 rad)
    else:  # the planted version: libm's sines are calls in the SIMD code
        # (llvm.sin.v8f64 and the like: with no vector libm, 8 scalar calls each)
        assert {c.split(".")[1] for c in found["calls"] if c.startswith("llvm.")} >= {"sin", "cos"}, found
