r"""The generated numba kernel of every variant: flops a pose (counted), throughput, fraction of peak.

Run: ``python benchmarks/bench_kernel.py [--poses 1000000] [--repeats 3] [--peak-gflops 83.2]``,
``python benchmarks/bench_kernel.py --ir [VARIANT...]`` for the check of the machine code,
``python benchmarks/bench_kernel.py --trig [--poses 1000000]`` for what polynomial sines and
cosines change, ``python benchmarks/bench_kernel.py --cold [VARIANT...] [--repeats 3]`` for the
cold compile times.

* **Flops, counted.** The generated module's functions are run as plain
  Python (their ``py_func``) on values that count every floating-point
  operation (:class:`Counted`): +, -, *, /, negation, square roots and
  ``abs`` are flops, comparisons (and max, min, floor, copysign) are counted
  apart. The control flow is the kernel's own (a block takes the exact
  Jacobi rotation, the series or nothing by its lanes' needs), so the count
  is what the compiled kernel executes for those poses, its SIMD lanes' work
  included; a fused multiply-add is two flops, as in the peak. Averaged over
  :data:`COUNT_POSES` random poses around home.
* **Throughput**: ``up.sweep(kernel="numba", workers=1)`` pinned to one CPU,
  best of ``--repeats``, the variants interleaved round by round.
* **Fraction of peak**: counted flops x poses/s over ``--peak-gflops``
  (default 83.2: 2.6 GHz x 2 FMA pipes x 8 doubles (AVX-512) x 2 flops, one
  core; give your CPU's).
* ``--ir``: compiles each variant's kernel in a private numba cache and lists
  the calls that its optimized LLVM IR makes inside basic blocks of SIMD
  code (``<N x double>``): the lane loops, which LLVM turns into straight
  SIMD code. ``llvm.*`` intrinsics that become instructions (sqrt, fabs,
  floor, copysign, fma) are not calls; ``llvm.sin`` and the like are.
* ``--cold``: the cold compile of each variant's two kernels, each in a fresh
  process with a private, empty numba cache and kernel folder: the first
  one-pose sweep with ``kernel="numba"`` (``kernel``: writes the module,
  compiles it and writes numba's cache), then the first with ``full=True``
  (``kernel_full``, compiled on its own), then the same two in a second fresh
  process on that cache (the load), best of ``--repeats``, the variants
  interleaved round by round. numba's own split of the first compile (its
  typing and lowering passes, and LLVM's optimisation, which runs under its
  "LLVM lock") is printed beside it.
* ``--trig``: the kernel's inline sines and cosines against the x87's
  80-bit ``np.sin``/``np.cos`` (ulps), and every output of the sweep with the
  kernel as it is against the same kernel with libm's ``math.sin``/``math.cos``:
  the worst relative difference over ``--poses`` random poses per variant.
"""

from __future__ import annotations

import argparse
import math
import os
import re
import subprocess
import sys
import tempfile
import time
from types import ModuleType, SimpleNamespace
from typing import Any

import numpy as np

import upspu_pin as up
from upspu_pin.batch import codegen, kernel_numba
from upspu_pin.batch.geometry import kernel_geometry
from upspu_pin.batch.kernels import actuators
from upspu_pin.batch.outputs import Outputs
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K

#: Poses whose flops are counted (a multiple of the kernel's 32 lanes).
COUNT_POSES = 256


class Tally:
    """The counts of one run."""

    flops = 0
    compares = 0


class Counted(float):
    """A float that counts the operations done on it in :class:`Tally`."""

    def _f(self, value: float) -> Counted:
        Tally.flops += 1
        return Counted(value)

    def __add__(self, o: Any) -> Counted: return self._f(float(self) + float(o))
    def __radd__(self, o: Any) -> Counted: return self._f(float(o) + float(self))
    def __sub__(self, o: Any) -> Counted: return self._f(float(self) - float(o))
    def __rsub__(self, o: Any) -> Counted: return self._f(float(o) - float(self))
    def __mul__(self, o: Any) -> Counted: return self._f(float(self) * float(o))
    def __rmul__(self, o: Any) -> Counted: return self._f(float(o) * float(self))

    def __truediv__(self, o: Any) -> Counted:
        return self._f(float(self) / float(o) if float(o) else math.copysign(math.inf, float(self)))

    def __rtruediv__(self, o: Any) -> Counted:
        return self._f(float(o) / float(self) if float(self) else math.inf)

    def __neg__(self) -> Counted: return self._f(-float(self))
    def __abs__(self) -> Counted: return self._f(abs(float(self)))

    def _c(self, result: bool) -> bool:
        Tally.compares += 1
        return result

    def __lt__(self, o: Any) -> bool: return self._c(float(self) < float(o))
    def __le__(self, o: Any) -> bool: return self._c(float(self) <= float(o))
    def __gt__(self, o: Any) -> bool: return self._c(float(self) > float(o))
    def __ge__(self, o: Any) -> bool: return self._c(float(self) >= float(o))
    def __eq__(self, o: object) -> bool: return self._c(float(self) == float(o))  # type: ignore[arg-type]
    def __ne__(self, o: object) -> bool: return self._c(float(self) != float(o))  # type: ignore[arg-type]
    __hash__ = float.__hash__


def _sqrt(x: float) -> Counted:
    Tally.flops += 1
    return Counted(math.sqrt(float(x)))


def _counted(value: float) -> Counted:
    Tally.compares += 1
    return Counted(value)


_MATH = SimpleNamespace(
    sqrt=_sqrt, floor=lambda x: _counted(math.floor(float(x))),
    copysign=lambda x, y: _counted(math.copysign(float(x), float(y))),
    sin=lambda x: Counted(math.sin(float(x))), cos=lambda x: Counted(math.cos(float(x))),
    inf=math.inf,
)
_NP = SimpleNamespace(empty=lambda size: np.array([Counted(0.0)] * size, dtype=object),
                      ones=lambda size: np.ones(size))


def python_module(module: ModuleType) -> dict[str, Any]:
    """The generated module's namespace with every compiled function replaced by its Python source."""
    space = dict(vars(module))
    for name, value in list(space.items()):
        if hasattr(value, "py_func"):
            space[name] = value.py_func
    space["math"], space["np"] = _MATH, _NP
    for name, value in list(space.items()):
        if callable(value) and hasattr(value, "__code__") and value.__module__ == module.__name__:
            space[name] = type(value)(value.__code__, space, value.__name__, value.__defaults__,
                                      value.__closure__)
    return space


def random_poses(robot: up.Robot, count: int, seed: int) -> np.ndarray:
    """Uniform poses around home: +-0.2 m in z, +-0.04 m laterally, +-15 deg in rotation."""
    home = np.array(up.VARIANTS[robot_name(robot)].home)
    spread = np.array([{"passive_pz": 0.2, "passive_px": 0.04, "passive_py": 0.04}.get(j, np.radians(15))
                       for j in robot.passive_joints])
    rng = np.random.default_rng(seed)
    return home + rng.uniform(-1, 1, size=(count, robot.n)) * spread


_NAMES: dict[int, str] = {}


def robot_name(robot: up.Robot) -> str:
    return _NAMES[id(robot)]


def load(name: str) -> up.Robot:
    robot = up.load(name)
    _NAMES[id(robot)] = name
    return robot


def counted_flops(robot: up.Robot) -> tuple[float, float]:
    """(flops, comparisons) a pose of the generated kernel, counted at :data:`COUNT_POSES` poses."""
    geom = kernel_geometry(robot.geometry)
    space = python_module(kernel_numba.module_for(geom))
    q = random_poses(robot, COUNT_POSES, seed=5)
    qc = np.array([[Counted(v) for v in row] for row in q], dtype=object)
    act = actuators(np.full(robot.m, DEFAULT_K), np.full(robot.m, DEFAULT_C))
    out = Outputs.allocate(COUNT_POSES, robot.n, robot.m, full=False)
    legs = np.zeros((COUNT_POSES, robot.m, 3))
    near = np.zeros(COUNT_POSES, dtype=bool)
    Tally.flops = Tally.compares = 0
    space["kernel"](qc, geom, act, out, legs, near)
    check = Outputs.allocate(COUNT_POSES, robot.n, robot.m, full=False)
    kernel_numba.evaluate(geom, q, act, check, np.zeros_like(legs), np.zeros_like(near))
    # the compiled kernel fuses multiply-adds (fastmath "contract"): equal to rounding
    assert np.allclose(out.tsm_C_diag, check.tsm_C_diag, rtol=1e-12, atol=0), "not the kernel's run"
    return Tally.flops / COUNT_POSES, Tally.compares / COUNT_POSES


def throughput_table(count: int, repeats: int, peak: float) -> None:
    """Counted flops, one-core poses/s and the fraction of ``peak`` [GFLOP/s] of every variant."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    robots = {name: load(name) for name in up.VARIANTS}
    poses = {name: random_poses(r, count, seed=1) for name, r in robots.items()}
    for name, r in robots.items():
        up.sweep(r, poses[name][:1000], kernel="numba", workers=1)  # compile or load
    best = dict.fromkeys(robots, math.inf)
    for index in range(repeats):
        for name in (list(robots) if index % 2 else list(reversed(list(robots)))):
            start = time.perf_counter()
            up.sweep(robots[name], poses[name], kernel="numba", workers=1)
            best[name] = min(best[name], time.perf_counter() - start)
    print(f"one core, {count:,} random poses around home per variant, kernel='numba', "
          f"workers=1, best of {repeats} interleaved; peak {peak:.1f} GFLOP/s a core")
    print(f"{'variant':<10} {'n':>2} {'m':>2} {'flops/pose':>10} {'cmp/pose':>9} "
          f"{'M poses/s':>10} {'ns/pose':>8} {'GFLOP/s':>8} {'of peak':>8}")
    for name, r in robots.items():
        flops, compares = counted_flops(r)
        rate = count / best[name]
        gflops = rate * flops / 1e9
        print(f"{name:<10} {r.n:>2} {r.m:>2} {flops:>10.0f} {compares:>9.0f} {rate / 1e6:>10.2f} "
              f"{1e9 / rate:>8.1f} {gflops:>8.2f} {gflops / peak:>8.1%}")
    print("(flops: + - * / neg sqrt abs of the generated kernel's own run, its SIMD lanes' work "
          "included; the sweep's Python and numpy parts (masks, U angles at u_near poses) "
          "are in the time, not in the count)")


def _short(symbol: str) -> str:
    """A numba symbol's function name (``..._p0_<hash>6_sweepB3v15...`` -> ``_sweep``), else itself."""
    found = re.search(r"_[0-9a-f]{12}\d+(\w+?)B\d", symbol)
    return found.group(1) if found else symbol[:40]


#: LLVM intrinsics that become instructions, not calls (llvm.sin, llvm.cos, llvm.pow... are libm calls).
_INSTRUCTIONS = ("llvm.sqrt", "llvm.fabs", "llvm.floor", "llvm.ceil", "llvm.copysign", "llvm.fma",
                 "llvm.fmuladd", "llvm.minnum", "llvm.maxnum", "llvm.smin", "llvm.smax", "llvm.umin",
                 "llvm.umax", "llvm.lifetime", "llvm.assume", "llvm.vector.reduce")


def _blocks(ir: str) -> list[tuple[str, str, str]]:
    """(function, block label, block text) of every basic block of the IR."""
    out = []
    for chunk in re.split(r"\ndefine ", ir)[1:]:
        name = re.search(r"@\"?([^\"(\s]+)", chunk)
        fname = _short(name.group(1)) if name else "?"
        for block in re.split(r"\n(?=[\w.$\"-]+:)", chunk):
            out.append((fname, block.split(":", 1)[0].strip('"')[:30], block))
    return out


def _loop_calls(ir: str) -> list[tuple[str, str, str]]:
    """(function, block, callee) of every call made in a basic block of SIMD code (``<N x double>``).

    The lane loops have a constant trip count (32 poses), so LLVM turns each
    into straight-line SIMD code (8 doubles a register with AVX-512, 4
    iterations unrolled) with no back edge left: the pose code is the blocks
    with vector arithmetic. A call is any ``call`` but the intrinsics that
    become instructions (:data:`_INSTRUCTIONS`); the scalar fallback of the
    sines for |x| >= 1e5 calls libm in blocks of its own. numba's reference
    counts (``NRT_incref``/``NRT_decref`` of the scratch array, where a
    step's first or last SIMD code shares the block of its entry or exit: once
    per step and block of 32 poses) are listed apart by :func:`check_ir`.
    """
    found = []
    for fname, label, block in _blocks(ir):
        if not re.search(r"<\d+ x double>", block):
            continue
        for callee in re.findall(r"call [^@\n]*@\"?([\w.$]+)", block):
            if not callee.startswith(_INSTRUCTIONS):
                found.append((fname, label, _short(callee)))
    return sorted(set(found))


def _simd_loops(ir: str) -> int:
    """The number of basic blocks with SIMD code (see :func:`_loop_calls`)."""
    return sum(1 for _, _, block in _blocks(ir) if re.search(r"<\d+ x double>", block))


_IR_CHILD = (
    "import sys, numpy as np, upspu_pin as up\n"
    "sys.path.insert(0, sys.argv[2]); import bench_kernel as b\n"
    "from upspu_pin.batch import kernel_numba\n"
    "from upspu_pin.batch.geometry import kernel_geometry\n"
    "r = up.load(sys.argv[1]); up.sweep(r, np.zeros((1, r.n)) + b.middle(r), kernel='numba', workers=1)\n"
    "d = kernel_numba.module_for(kernel_geometry(r.geometry)).kernel\n"
    "ir = next(iter(d.inspect_llvm().values()))\n"
    "widths = sorted(set(int(w) for w in __import__('re').findall(r'<(\\d+) x double>', ir)))\n"
    "calls = b._loop_calls(ir); nrt = [c for c in calls if c[2].startswith('NRT_')]\n"
    "other = [c for c in calls if not c[2].startswith('NRT_')]\n"
    "print(sys.argv[1], 'SIMD widths (doubles):', widths, '; basic blocks of SIMD code:', b._simd_loops(ir),"
    " '; calls in them:', other or 'none', '; reference counts at step entry/exit:', len(nrt))\n"
)


def middle(robot: up.Robot) -> np.ndarray:
    g = robot.geometry
    return np.where(np.isfinite(g.lower + g.upper), 0.5 * (g.lower + g.upper), 0.0)


def check_ir(names: list[str]) -> None:
    """Compile each variant in a private numba cache (inspection needs a fresh compile) and list."""
    here = os.path.dirname(os.path.abspath(__file__))
    for name in names:
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache, UPSPU_KERNEL_DIR=os.path.join(cache, "k"))
            run = subprocess.run([sys.executable, "-c", _IR_CHILD, name, here], env=env,
                                 capture_output=True, text=True, check=True)
            print(run.stdout.strip())


_COLD_CHILD = (
    "import sys, time, numpy as np, upspu_pin as up\n"
    "from numba.core import event\n"
    "sys.path.insert(0, sys.argv[2]); import bench_kernel as b\n"
    "r = up.load(sys.argv[1]); q = np.zeros((1, r.n)) + b.middle(r)\n"
    "up.sweep(r, q, kernel='numpy', workers=1)\n"
    "times = []\n"
    "for full in (False, True):\n"
    "    with event.install_recorder('numba:llvm_lock') as rec:\n"
    "        start = time.perf_counter()\n"
    "        up.sweep(r, q, kernel='numba', workers=1, full=full)\n"
    "        times.append(time.perf_counter() - start)\n"
    "    depth, since, held = 0, 0.0, 0.0\n"
    "    for stamp, e in rec.buffer:  # the lock is reentrant: the outermost holds only\n"
    "        if e.is_start:\n"
    "            depth, since = depth + 1, (stamp if depth == 0 else since)\n"
    "        else:\n"
    "            depth -= 1\n"
    "            held += (stamp - since) if depth == 0 else 0.0\n"
    "    times.append(held)\n"
    "print(' '.join(f'{t:.3f}' for t in times))\n"
)


def cold_table(names: list[str], repeats: int) -> None:
    """Cold compile and cache load of each variant's two kernels, in fresh processes (see ``--cold``)."""
    here = os.path.dirname(os.path.abspath(__file__))
    best: dict[str, list[float]] = {name: [math.inf] * 6 for name in names}
    for index in range(repeats):
        for name in (names if index % 2 == 0 else list(reversed(names))):
            with tempfile.TemporaryDirectory() as cache:
                env = dict(os.environ, NUMBA_CACHE_DIR=cache, UPSPU_KERNEL_DIR=os.path.join(cache, "k"))
                figures = []
                for _ in ("compile", "load"):
                    run = subprocess.run([sys.executable, "-c", _COLD_CHILD, name, here], env=env,
                                         capture_output=True, text=True, check=True)
                    figures.append([float(v) for v in run.stdout.split()])
            cold, load = figures
            row = [cold[0], cold[1], cold[2], cold[3], load[0], load[2]]
            best[name] = [min(a, b) for a, b in zip(best[name], row)]
    print(f"cold compile [s] in a fresh process and an empty numba cache, best of {repeats} "
          "interleaved (LLVM: the part under numba's LLVM lock); load: a second process on that cache")
    print(f"{'variant':<10} {'kernel':>7} {'(LLVM)':>7} {'full':>7} {'(LLVM)':>7} {'load':>6} "
          f"{'load full':>9}")
    for name in names:
        b = best[name]
        print(f"{name:<10} {b[0]:>7.2f} {b[1]:>7.2f} {b[2]:>7.2f} {b[3]:>7.2f} {b[4]:>6.2f} {b[5]:>9.2f}")


_LIBM = "{s} = math.sin({x})\n{c} = math.cos({x})"


def trig_table(count: int) -> None:
    """Ulps of the inline sin/cos, and what they change in the sweep against libm's, per variant."""
    x = np.random.default_rng(3).uniform(-math.pi, math.pi, 1_000_000)
    robot = load("3ups_pu")
    space = vars(kernel_numba.module_for(kernel_geometry(robot.geometry)))
    lay = codegen._Layout(robot.n, robot.m)
    lanes = codegen.LANES
    sines, cosines = np.empty_like(x), np.empty_like(x)
    w = np.zeros(lay.size * lanes)
    for start in range(0, len(x), lanes):
        w[lay.TH * lanes + lanes: lay.TH * lanes + 2 * lanes] = x[start:start + lanes]  # joint 1: R
        space["_trig"](w)
        sines[start:start + lanes] = w[(lay.SN + 1) * lanes:(lay.SN + 2) * lanes]
        cosines[start:start + lanes] = w[(lay.CS + 1) * lanes:(lay.CS + 2) * lanes]
    xl = x.astype(np.longdouble)
    for label, ours, ref in (("sin", sines, np.sin(xl)), ("cos", cosines, np.cos(xl))):
        ulp = np.spacing(np.abs(ref.astype(float)))
        err = np.abs((ours.astype(np.longdouble) - ref) / ulp).astype(float)
        plain = np.sin(x) if label == "sin" else np.cos(x)
        libm = np.abs((plain.astype(np.longdouble) - ref) / ulp).astype(float)
        print(f"{label}: inline polynomial {err.max():.3f} ulp worst over 1e6 points in [-pi, pi] "
              f"(libm {libm.max():.3f}); bit-equal to libm's at {np.mean(ours == plain):.1%}")
    print(f"the sweep with inline sin/cos against the same kernel with libm's, {count:,} random poses "
          "around home each: worst |difference| / |libm value| over the valid poses")
    for name in up.VARIANTS:
        r = load(name)
        q = random_poses(r, count, seed=7)
        ours = up.sweep(r, q, kernel="numba", workers=1)
        theirs = _libm_sweep(r, q)
        worst, key = 0.0, ""
        valid = ours.valid & theirs.valid
        for k in ("tsm_C_diag", "kcm_C_diag", "tsm_C_trace", "kcm_C_trace", "sigma_min",
                  "condition", "leg_lengths", "sigma_sq_sum"):
            a, b = getattr(ours, k)[valid], getattr(theirs, k)[valid]
            nz = b != 0
            rel = float(np.max(np.abs(a[nz] - b[nz]) / np.abs(b[nz]))) if nz.any() else 0.0
            if rel > worst:
                worst, key = rel, k
        same = np.array_equal(ours.valid, theirs.valid)
        print(f"  {name:<10} {worst:.1e} ({key}; {worst / 2.0 ** -52:.0f} ulp of 1), "
              f"masks {'identical' if same else 'DIFFER'}")


def _libm_sweep(robot: up.Robot, q: np.ndarray) -> Any:
    """The sweep with the kernel's sin/cos from libm (a second module; its own compile)."""
    original = codegen._SINCOS
    geom = kernel_geometry(robot.geometry)
    structure = codegen.structure_of(geom)
    kept = kernel_numba._MODULES.pop(structure, None)
    try:
        codegen._SINCOS = _LIBM
        module = kernel_numba._module_of(structure)
    finally:
        codegen._SINCOS = original
        kernel_numba._MODULES.pop(structure, None)
        if kept is not None:
            kernel_numba._MODULES[structure] = kept
        kernel_numba._LAST = None
    saved = kernel_numba.module_for
    kernel_numba.module_for = lambda g: module  # type: ignore[assignment]
    try:
        return up.sweep(robot, q, kernel="numba", workers=1)
    finally:
        kernel_numba.module_for = saved  # type: ignore[assignment]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--poses", type=int, default=1_000_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--peak-gflops", type=float, default=83.2)
    parser.add_argument("--ir", nargs="*", metavar="VARIANT")
    parser.add_argument("--trig", action="store_true")
    parser.add_argument("--cold", nargs="*", metavar="VARIANT")
    args = parser.parse_args()
    if args.ir is not None:
        check_ir(args.ir or list(up.VARIANTS))
    elif args.cold is not None:
        cold_table(args.cold or list(up.VARIANTS), args.repeats)
    elif args.trig:
        trig_table(args.poses)
    else:
        throughput_table(args.poses, args.repeats, args.peak_gflops)


if __name__ == "__main__":
    main()
