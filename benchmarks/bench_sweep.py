"""Poses per second of the batch sweep, per variant and kernel, against the per-pose route.

Run: ``python benchmarks/bench_sweep.py [--poses 1000000] [--numpy-poses 200000]``, or
``python benchmarks/bench_sweep.py --compare OLD_SRC [--rounds 5]`` to time another tree's code
(for example an unpacked older commit's ``src``) against this one, alternately, or
``python benchmarks/bench_sweep.py --peer [--poses 2000000] [--rounds 5]`` to time ``up.sweep``
(default settings) against the hand-written numba peer of 3ups_pu (``benchmarks/peer_numba.py``)
in the same run, on one core and on every core (:func:`peer_table`).

The per-variant table runs on one core: the process pins itself to one CPU
and sweeps with ``workers=1``. The first-call (compile) time of the numba
kernel is measured in a fresh process with an empty numba cache; the
cached-load time in a second fresh process that reuses that cache. Then the
scaling table: poses per second of 3ups_pu with 1 and 2 workers (and every
core, if more), unpinned, in a child process so that the pinning does not
apply to it.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys

for _var in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    if _var != "NUMBA_NUM_THREADS" or "--peer" not in sys.argv:  # the peer's prange: every core
        os.environ.setdefault(_var, "1")

import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

import upspu_pin as up  # noqa: E402
from upspu_pin.batch import sweep  # noqa: E402
from upspu_pin.batch.kernels import numba_available  # noqa: E402
from upspu_pin.mechanics.actuators import DEFAULT_C, DEFAULT_K  # noqa: E402

_FIRST_CALL = (
    "import time, numpy as np; t = time.perf_counter(); "
    "import upspu_pin as up; from upspu_pin.batch import sweep; "
    "r = up.load('3ups_pu'); t1 = time.perf_counter(); "
    "sweep(r, np.array([up.VARIANTS['3ups_pu'].home]), kernel='numba'); "
    "print(time.perf_counter() - t1)"
)


def random_poses(robot: up.Robot, home: tuple[float, ...], count: int, seed: int) -> np.ndarray:
    """Uniform poses around home: +-0.2 m in z, +-0.04 m laterally, +-15 deg in rotation."""
    spread = np.array([
        {"passive_pz": 0.2, "passive_px": 0.04, "passive_py": 0.04}.get(j, np.radians(15))
        for j in robot.passive_joints
    ])
    rng = np.random.default_rng(seed)
    return np.asarray(home) + rng.uniform(-1, 1, size=(count, robot.n)) * spread


_SCALING = (
    "import sys, time, numpy as np, upspu_pin as up; from upspu_pin.batch import sweep; "
    "r = up.load('3ups_pu'); kernel, count, workers, repeats = sys.argv[1], int(sys.argv[2]), "
    "int(sys.argv[3]), int(sys.argv[4]); "
    "rng = np.random.default_rng(1); "
    "q = np.array(up.VARIANTS['3ups_pu'].home) + rng.uniform(-1, 1, (count, 3)) * [0.2, 0.26, 0.26]; "
    "sweep(r, q[:20000], kernel=kernel, workers=workers); best = float('inf')\n"
    "for _ in range(repeats):\n"
    "    t = time.perf_counter(); sweep(r, q, kernel=kernel, workers=workers); "
    "best = min(best, time.perf_counter() - t)\n"
    "print(count / best)"
)


def best_rate(robot: up.Robot, q: np.ndarray, kernel: str, repeats: int, workers: int = 1) -> float:
    """Best poses per second over ``repeats`` sweeps."""
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        sweep(robot, q, kernel=kernel, workers=workers)
        best = min(best, time.perf_counter() - start)
    return len(q) / best


def scaling(kernel: str, count: int, workers: int, repeats: int) -> float:
    """Poses per second of 3ups_pu with ``workers`` threads, in an unpinned child process."""
    env = {key: value for key, value in os.environ.items() if key != "NUMBA_NUM_THREADS"}
    run = [sys.executable, "-c", _SCALING, kernel, str(count), str(workers), str(repeats)]
    return float(subprocess.run(run, env=env, capture_output=True, text=True, check=True).stdout)


_ONE_CORE = (
    "import inspect, sys, time, numpy as np, upspu_pin as up; from upspu_pin.batch import sweep; "
    "name, count, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]); r = up.load(name); "
    "home = np.array(up.VARIANTS[name].home); rng = np.random.default_rng(1); "
    "spread = np.array([{'passive_pz': 0.2, 'passive_px': 0.04, 'passive_py': 0.04}.get(j, "
    "np.radians(15)) for j in r.passive_joints]); "
    "q = home + rng.uniform(-1, 1, (count, r.n)) * spread; kw = {'kernel': 'numba'}; "
    "kw.update({'workers': 1} if 'workers' in inspect.signature(sweep).parameters else {}); "
    "sweep(r, q[:20000], **kw); best = float('inf')\n"
    "for _ in range(repeats):\n"
    "    t = time.perf_counter(); sweep(r, q, **kw); best = min(best, time.perf_counter() - t)\n"
    "print(count / best)"
)


def compare(old_src: str, rounds: int, repeats: int) -> None:
    """One-core numba poses/s of ``old_src``'s code and this tree's, alternately, in child processes.

    Each child is pinned to one CPU, gets its own numba cache folder (so the
    two trees' kernels never share one), and sweeps random poses around home
    (the same seed for both); the order of the two trees alternates per round.
    """
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src")
    trees = {"old": os.path.abspath(old_src), "new": os.path.abspath(here)}
    cpu = [str(min(os.sched_getaffinity(0)))] if hasattr(os, "sched_getaffinity") else []
    with tempfile.TemporaryDirectory() as caches:
        for name, count in (("3ups_pu", 1_000_000), ("6ups_ppps", 200_000)):
            rates: dict[str, list[float]] = {key: [] for key in trees}
            for index in range(rounds + 1):  # round 0 compiles both trees' kernels: not counted
                order = list(trees) if index % 2 else list(reversed(trees))
                for key in order:
                    env = dict(os.environ, PYTHONPATH=trees[key],
                               NUMBA_CACHE_DIR=os.path.join(caches, key),
                               UPSPU_KERNEL_DIR=os.path.join(caches, key, "kernels"))
                    run = (["taskset", "-c", cpu[0]] if cpu else []) + [
                        sys.executable, "-c", _ONE_CORE, name, str(count), str(repeats)]
                    rate = float(subprocess.run(run, env=env, capture_output=True, text=True,
                                                check=True).stdout)
                    if index:
                        rates[key].append(rate)
            print(f"{name:<10} " + "  ".join(
                f"{key} {min(v) / 1e6:.2f}-{max(v) / 1e6:.2f} M poses/s (median {np.median(v) / 1e6:.2f})"
                for key, v in rates.items()))


def per_pose_rate(robot: up.Robot, q: np.ndarray) -> float:
    """Poses per second of ``up.stiffness_models`` in a Python loop."""
    start = time.perf_counter()
    for qi in q:
        up.stiffness_models(robot, qi)
    return len(q) / (time.perf_counter() - start)


def compile_times() -> tuple[float, float]:
    """(first call with an empty cache, first call with the cache filled) [s], fresh processes."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        run = [sys.executable, "-c", _FIRST_CALL]
        cold = float(subprocess.run(run, env=env, capture_output=True, text=True, check=True).stdout)
        warm = float(subprocess.run(run, env=env, capture_output=True, text=True, check=True).stdout)
    return cold, warm

#: The pose box of the peer comparison (the 10^7-pose grid of issue 12; bench_peer.py's).
PEER_BOX = ((0.2, 1.2), (-0.3, 0.3), (-0.3, 0.3))


def peer_outputs(result: up.SweepResult) -> np.ndarray:
    """``result``'s figures in the peer's row order (14, N): see ``peer_numba.peer``."""
    return np.vstack([result.tsm_C_diag.T, result.kcm_C_diag.T, result.tsm_C_trace,
                      result.kcm_C_trace, result.sigma_sq_sum, result.sigma_min, result.condition])


def peer_table(count: int, rounds: int) -> None:
    """``up.sweep`` (default settings) against the hand-written numba peer, one core and every core.

    The same ``count`` random poses in :data:`PEER_BOX` for both. First the
    check: at the sweep's valid poses of 20 000, the worst difference of each
    of the peer's 14 rows, relative to that row's largest value. Then, for one
    core (this process pinned to one CPU, numba's pool at 1 thread) and for
    every core, ``rounds`` rounds that time the peer, ``up.sweep`` with
    default settings and ``up.sweep(workers=1)`` alternately (the order turns
    each round); the best of each, and the ratios.
    """
    import numba

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from peer_numba import peer

    robot = up.load("3ups_pu")
    g = robot.geometry
    base, socket = np.ascontiguousarray(g.base_points), np.ascontiguousarray(g.socket_points)
    low, high = np.array(PEER_BOX).T
    rng = np.random.default_rng(1)
    q = low + rng.uniform(size=(count, 3)) * (high - low)
    out = np.empty((14, count))
    k, c = DEFAULT_K, DEFAULT_C

    def run_peer() -> None:
        peer(q, base, socket, k, c, out)

    sample = q[:20_000]
    res = up.sweep(robot, sample)
    mine = np.empty((14, len(sample)))
    peer(sample, base, socket, k, c, mine)
    theirs = peer_outputs(res)[:, res.valid]
    ours = mine[:, res.valid]
    scale = np.maximum(np.abs(theirs).max(axis=1), 1e-300)
    worst = np.abs(ours - theirs).max(axis=1) / scale
    print(f"peer vs up.sweep at {int(res.valid.sum()):,} valid of {len(sample):,} poses: worst "
          f"relative difference {worst.max():.1e} (rows: " + ", ".join(f"{w:.0e}" for w in worst) + ")")
    cpus = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    cores = len(cpus) or (os.cpu_count() or 1)
    print(f"3ups_pu, {count:,} poses in {PEER_BOX}; best of {rounds} alternate rounds; "
          f"{os.cpu_count()} cores (shared machine: noisy, only ratios within one run count)")
    for label, use in (("one core", 1), ("all cores", cores)):
        if cpus:
            pin_threads(set(cpus[:use]))
        numba.set_num_threads(use)
        jobs = {"peer": run_peer,
                "sweep": lambda: up.sweep(robot, q, max_poses=count),
                "sweep1": lambda: up.sweep(robot, q, max_poses=count, workers=1)}
        for job in jobs.values():
            job()  # compile, load, warm up
        best = dict.fromkeys(jobs, float("inf"))
        for index in range(rounds):
            order = list(jobs) if index % 2 else list(reversed(list(jobs)))
            for name in order:
                start = time.perf_counter()
                jobs[name]()
                best[name] = min(best[name], time.perf_counter() - start)
        rate = {name: count / seconds / 1e6 for name, seconds in best.items()}
        print(f"  {label:<9} ({use} CPU): peer {rate['peer']:6.2f} M poses/s, up.sweep default "
              f"{rate['sweep']:6.2f} ({rate['sweep'] / rate['peer']:.2f}x peer), workers=1 "
              f"{rate['sweep1']:6.2f} ({rate['sweep1'] / rate['peer']:.2f}x)")
    if cpus:
        pin_threads(set(cpus))


def pin_threads(cpus: set[int]) -> None:
    """Pin every thread of this process to ``cpus`` (Linux: affinity is per thread)."""
    for tid in os.listdir("/proc/self/task"):
        with contextlib.suppress(OSError):  # the thread ended meanwhile
            os.sched_setaffinity(int(tid), cpus)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--poses", type=int, default=1_000_000, help="poses per sweep (numba)")
    parser.add_argument("--numpy-poses", type=int, default=200_000, help="poses per numpy sweep")
    parser.add_argument("--per-pose", type=int, default=3000, help="poses for the per-pose loop")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--only-scaling", action="store_true", help="only the scaling table")
    parser.add_argument("--compare", metavar="OLD_SRC", help="time OLD_SRC's code against this tree's")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of --compare and --peer")
    parser.add_argument("--peer", action="store_true",
                        help="up.sweep against the hand-written numba peer (benchmarks/peer_numba.py)")
    args = parser.parse_args()
    if args.peer:
        peer_table(args.poses, args.rounds)
        return
    if args.compare:
        print(f"one core, numba, random poses around home; {args.rounds} rounds, old and new "
              f"alternately, best of {args.repeats} sweeps each")
        compare(args.compare, args.rounds, args.repeats)
        return
    kernels = ["numba", "numpy"] if numba_available() else ["numpy"]
    cores = os.cpu_count() or 1
    print(f"scaling, 3ups_pu, {cores} cores (shared machine: noisy); poses/s by workers")
    counts = sorted({1, 2, cores})
    for kernel in kernels:
        count = args.poses if kernel == "numba" else args.numpy_poses
        by_workers = {w: scaling(kernel, count, w, args.repeats) for w in counts}
        cells = [f"{w} workers: {by_workers[w]:>12,.0f} ({by_workers[w] / by_workers[1]:.2f}x)"
                 for w in counts]
        print(f"  {kernel:<6} " + "  ".join(cells))
    if args.only_scaling:
        return
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    print(f"one core; poses: {args.poses} (numba), {args.numpy_poses} (numpy), "
          f"{args.per_pose} (per-pose loop); best of {args.repeats}")
    if "numba" in kernels:
        cold, warm = compile_times()
        print(f"numba first call: {cold:.2f} s compiling (empty cache), {warm:.2f} s from cache")
    print(f"{'variant':<11} {'n':>2} {'m':>2} " + " ".join(f"{k + ' poses/s':>17}" for k in kernels)
          + f" {'per-pose/s':>11} " + " ".join(f"{'x ' + k:>9}" for k in kernels))
    for name, variant in up.VARIANTS.items():
        robot = up.load(name)
        rates = {}
        for kernel in kernels:
            count = args.poses if kernel == "numba" else args.numpy_poses
            q = random_poses(robot, variant.home, count, seed=1)
            sweep(robot, q[:10], kernel=kernel, workers=1)  # warm up
            rates[kernel] = best_rate(robot, q, kernel, args.repeats)
        single = per_pose_rate(robot, random_poses(robot, variant.home, args.per_pose, seed=2))
        print(f"{name:<11} {robot.n:>2} {robot.m:>2} "
              + " ".join(f"{rates[k]:>17,.0f}" for k in kernels)
              + f" {single:>11,.0f} " + " ".join(f"{rates[k] / single:>9.0f}" for k in kernels))


if __name__ == "__main__":
    main()
