"""Sweeps at scale: a streamed 10⁷-pose file, a 10⁸-pose reduction, the 6-D workspace.

Run: ``python benchmarks/bench_scale.py [--out-dir DIR] [--zarr] [--reduce-poses 100000000]
[--workspace 20]``, or ``python benchmarks/bench_scale.py --scaling [--rounds 5] [--old-src SRC]``
for the workers table alone (below).

Each job runs in a child process, which reports its own peak resident set
size (``resource.getrusage(RUSAGE_SELF).ru_maxrss``, and ``VmHWM`` of
``/proc/self/status``) and wall time. The read-back runs in a child of its
own too: Linux carries ``ru_maxrss`` across ``fork`` + ``exec``, so a child
started by a parent that had read 2 GB back reported the parent's peak
(715 MB instead of 265 MB, seen). The jobs:

1. the 10⁷-pose file of issue 12, ``upspu-pin sweep 3ups_pu --grid
   z=0.2:1.2:1000 theta2=-0.3:0.3:100 theta3=-0.3:0.3:100 --out big.npz
   --max-poses 10000000``; the file is then read back whole, array by array,
   and checked against its shape (and ``--zarr``: the same to a Zarr store);
2. a reduction (:func:`upspu_pin.batch.reduce.sweep_reduce`) over a grid of
   ``--reduce-poses`` poses of 3ups_pu (z × theta2 × theta3), no storage;
3. the 6-D workspace of issue 12: a ``sweep_reduce`` over the full grid of
   6ups_ppps at ``--workspace`` samples per axis (20: 6.4×10⁷ poses; x, y in
   ±0.1 m, z in 0.4..0.9 m, rx, ry, rz in ±0.3 rad).

``--scaling`` times, with 1 and with 2 workers, a streamed reduction (2·10⁶
poses of 3ups_pu, numba), an NPZ stream (5·10⁵ poses, numba, into ``--out-dir``)
and the in-memory sweep with the numpy kernel (2·10⁵ poses), each run in a
fresh child process (best of 3 runs after a warm-up), the 1- and 2-worker runs
(and, with ``--old-src``, another tree's code, e.g. ``/work/main/src``)
interleaved round by round so that a change of the machine's load hits them
alike. The first job, ``kernel``, is the control: the numba kernel called
from 1 or 2 plain threads with nothing between its calls, so its ratio is
what the machine gave a process at the time (2x at best; less under load).
It prints the median and the range of each, the median ratio of the rounds,
and the CPU time of the consuming thread with 2 workers (what runs outside
the workers, beside them), which the load changes less.

Figures are printed, not asserted: the machine may be shared and noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from typing import Any

import numpy as np

GRID = ["z=0.2:1.2:1000", "theta2=-0.3:0.3:100", "theta3=-0.3:0.3:100"]

_HWM = (
    "def hwm():\n"
    "    for line in open('/proc/self/status'):\n"
    "        if line.startswith('VmHWM:'):\n"
    "            return int(line.split()[1])\n"
    "    return -1\n"
)

_CLI = (
    "import json, resource, sys, time\n" + _HWM
    + "from upspu_pin.cli import main\n"
    "t = time.perf_counter(); code = main(json.loads(sys.argv[1]))\n"
    "print(json.dumps({'code': code, 'seconds': time.perf_counter() - t, 'hwm_kb': hwm(),\n"
    "                  'rss_kb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))\n"
)

_READ = (
    "import json, sys\n"
    "sys.path.insert(0, sys.argv[3])\n"
    "from bench_scale import read_back\n"
    "print(json.dumps(read_back(sys.argv[1], sys.argv[2] == 'zarr')))\n"
)

def _reduction(setup: str, bins: str) -> str:
    """A child that reduces over the robot ``r`` and grid ``g`` that ``setup`` makes, and prints its report.

    The reduction: ``kcm_C_trace``, ``sigma_min`` and ``condition``, with ``bins``
    (a dict literal) for its histograms; the report: the pose counts, the kernel,
    the seconds, the memory, the trace's min/max/mean and argmin, the largest condition.
    """
    return (
        "import json, resource, sys, time\n" + _HWM
        + "import numpy as np, upspu_pin as up\n"
        "from upspu_pin.batch import pose_grid\n"
        "from upspu_pin.batch.reduce import sweep_reduce\n"
        + setup
        + "t = time.perf_counter()\n"
        "red = sweep_reduce(r, g, quantities=['kcm_C_trace', 'sigma_min', 'condition'],\n"
        f"                   bins={bins}, max_poses=g.size)\n"
        "s = red['kcm_C_trace']\n"
        "print(json.dumps({'poses': red.poses, 'valid': red.valid, 'kernel': red.kernel,\n"
        "                  'seconds': time.perf_counter() - t, 'hwm_kb': hwm(),\n"
        "                  'rss_kb': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,\n"
        "                  'kcm_C_trace': [s.min, s.max, s.mean], 'argmin_q': s.q_argmin.tolist(),\n"
        "                  'condition_max': red['condition'].max}))\n"
    )


_REDUCE = _reduction(
    "count = int(sys.argv[1]); a = 1000; b = max(1, count // (a * 100))\n"
    "r = up.load('3ups_pu')\n"
    "g = pose_grid(r, {'z': f'0.2:1.2:{a}', 'theta2': f'-0.3:0.3:{b}', 'theta3': '-0.3:0.3:100'},\n"
    "              max_poses=a * b * 100, stored=False)\n",
    "{'kcm_C_trace': np.linspace(0, 2, 41)}",
)

_WORKSPACE = _reduction(
    "s = int(sys.argv[1]); r = up.load('6ups_ppps')\n"
    "axes = {'passive_px': f'-0.1:0.1:{s}', 'passive_py': f'-0.1:0.1:{s}',\n"
    "        'passive_pz': f'0.4:0.9:{s}', 'passive_rx': f'-0.3:0.3:{s}',\n"
    "        'passive_ry': f'-0.3:0.3:{s}', 'passive_rz': f'-0.3:0.3:{s}'}\n"
    "g = pose_grid(r, axes, max_poses=s ** 6, stored=False)\n",
    "{'condition': np.geomspace(1, 1e4, 41)}",
)


_SCALING = (
    "import json, os, shutil, sys, tempfile, threading, time\n"
    "import numpy as np, upspu_pin as up\n"
    "from upspu_pin.batch import pose_grid, sweep\n"
    "from upspu_pin.batch.reduce import sweep_reduce\n"
    "from upspu_pin.batch.stream import sweep_chunks\n"
    "from upspu_pin.batch.writers import write_stream\n"
    "job, workers, folder = sys.argv[1], int(sys.argv[2]), sys.argv[3]\n"
    "r = up.load('3ups_pu')\n"
    "def grid(count):\n"
    "    b = max(1, count // 100000)\n"
    "    return pose_grid(r, {'z': '0.2:1.2:1000', 'theta2': f'-0.3:0.3:{b}',\n"
    "                         'theta3': '-0.3:0.3:100'}, max_poses=10**8, stored=False)\n"
    "def run(g):\n"
    "    if job == 'reduce':\n"
    "        sweep_reduce(r, g, quantities=['kcm_C_trace', 'sigma_min', 'condition'],\n"
    "                     bins={'kcm_C_trace': np.linspace(0, 2, 41)}, kernel='numba',\n"
    "                     workers=workers, max_poses=g.size)\n"
    "    elif job == 'npz':\n"
    "        out = tempfile.mkdtemp(dir=folder)  # removed untimed, below\n"
    "        write_stream(sweep_chunks(r, g, kernel='numba', workers=workers, max_poses=g.size),\n"
    "                     os.path.join(out, 'out.npz'))\n"
    "        return out\n"
    "    elif job == 'kernel':  # the control: the numba kernel alone, no Python between calls\n"
    "        s = sweep_chunks(r, g, kernel='numba', workers=1, max_poses=g.size); p = s.pipeline\n"
    "        spans = [(i, min(g.size, i + s.chunk_size)) for i in range(0, g.size, s.chunk_size)]\n"
    "        def work(k):\n"
    "            for a, b in spans[k::workers]:\n"
    "                q = s.poses(a, b); out = p.allocate(b - a).out\n"
    "                p.evaluate(p.packed, q, p.actuators, out, np.empty((b - a, p.m, 3)),\n"
    "                           np.empty(b - a, dtype=bool))\n"
    "        threads = [threading.Thread(target=work, args=(k,)) for k in range(workers)]\n"
    "        [t.start() for t in threads]; [t.join() for t in threads]\n"
    "    else:\n"
    "        sweep(r, g, kernel='numpy', workers=workers, max_poses=g.size)\n"
    "count = {'kernel': 2_000_000, 'reduce': 2_000_000, 'npz': 500_000, 'numpy': 200_000}[job]\n"
    "warm = run(grid(100_000))\n"
    "if warm: shutil.rmtree(warm)\n"
    "best = mine = float('inf')\n"
    "for _ in range(3):\n"
    "    t, c = time.perf_counter(), time.thread_time(); out = run(grid(count))\n"
    "    best, mine = min(best, time.perf_counter() - t), min(mine, time.thread_time() - c)\n"
    "    if out: shutil.rmtree(out)\n"
    "print(json.dumps({'rate': count / best, 'consumer_ns': mine / count * 1e9}))\n"
)


def child(code: str, *args: str, env: dict[str, str] | None = None) -> Any:
    """Run ``code`` in a fresh Python; its last stdout line, as JSON."""
    run = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                         check=True, env=env)
    return json.loads(run.stdout.strip().splitlines()[-1])


def scaling(rounds: int, folder: str, old_src: str | None, jobs: list[str]) -> None:
    """The workers table: 1 against 2 workers (and ``old_src``'s code), interleaved; see the module."""
    here = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "src")
    trees = {"new": os.path.abspath(here)} | ({"old": os.path.abspath(old_src)} if old_src else {})
    print(f"{os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at the start (shared "
          f"machine: noisy); M poses/s, median [range] of {rounds} interleaved rounds")
    for job in jobs:
        runs = [(tree, workers) for tree in trees for workers in (1, 2)]
        rates: dict[tuple[str, int], list[float]] = {run: [] for run in runs}
        consumer: dict[str, list[float]] = {tree: [] for tree in trees}  # CPU of the 2-worker consumer
        for index in range(rounds):
            for tree, workers in runs if index % 2 == 0 else runs[::-1]:
                env = dict(os.environ, PYTHONPATH=trees[tree])
                report = child(_SCALING, job, str(workers), folder, env=env)
                rates[(tree, workers)].append(float(report["rate"]) / 1e6)
                if workers == 2:
                    consumer[tree].append(float(report["consumer_ns"]))
        cells = []
        for tree in trees:
            one, two = np.asarray(rates[(tree, 1)]), np.asarray(rates[(tree, 2)])
            cells.append(f"{tree}: 1 worker {np.median(one):.2f} [{one.min():.2f}-{one.max():.2f}], "
                         f"2 workers {np.median(two):.2f} [{two.min():.2f}-{two.max():.2f}], "
                         f"ratio {np.median(two / one):.2f}x, consumer thread "
                         f"{np.median(consumer[tree]):.0f} ns CPU a pose")
        print(f"  {job:<6} " + "; ".join(cells))
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


def read_back(path: str, zarr_store: bool) -> tuple[int, float]:
    """Read every array of ``path`` whole, one at a time; (arrays, seconds)."""
    start = time.perf_counter()
    if zarr_store:
        import zarr

        group = zarr.open_group(path, mode="r")
        keys = list(group.array_keys())
        for key in keys:
            array = np.asarray(group[key][:])  # type: ignore[index]
            # a grid store: one dimension per axis (1000 x 100 x 100), and the coordinates
            assert array.shape[:3] == (1000, 100, 100) or array.ndim == 1, key
    else:
        with np.load(path) as data:
            keys = list(data.keys())
            for key in keys:
                array = data[key]
                assert array.shape[0] == 10**7 or array.ndim == 1, key
    return len(keys), time.perf_counter() - start


def mb(kb: object) -> str:
    """Kilobytes as ``"251 MB"``."""
    return f"{int(str(kb)) / 1024:.0f} MB"


def reduction_summary(report: dict[str, Any]) -> str:
    """A reduction child's report as ``N poses (V valid, kernel K): T s (R M poses/s), memory; trace``."""
    rate = int(report["poses"]) / float(report["seconds"])
    return (f"{report['poses']:,} poses ({report['valid']:,} valid, kernel {report['kernel']}): "
            f"{report['seconds']:.1f} s ({rate / 1e6:.2f} M poses/s), "
            f"peak RSS {mb(report['rss_kb'])} (VmHWM {mb(report['hwm_kb'])}); "
            f"kcm_C_trace min/max/mean {report['kcm_C_trace']}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out-dir", default=None, help="where the big files go (default: a temp dir)")
    parser.add_argument("--zarr", action="store_true", help="also the Zarr store")
    parser.add_argument("--reduce-poses", type=int, default=10**8, help="poses of the reduction (0: skip)")
    parser.add_argument("--workspace", type=int, default=20,
                        help="samples per axis of the 6-D workspace of 6ups_ppps (0: skip)")
    parser.add_argument("--skip-file", action="store_true", help="skip the 10^7-pose file")
    parser.add_argument("--scaling", action="store_true", help="only the 1 against 2 workers table")
    parser.add_argument("--rounds", type=int, default=5, help="rounds of --scaling")
    parser.add_argument("--old-src", default=None, help="--scaling: also time this tree's code")
    parser.add_argument("--jobs", default="kernel,reduce,npz,numpy",
                        help="--scaling: which (comma-separated)")
    args = parser.parse_args()
    if args.scaling:
        with tempfile.TemporaryDirectory(dir=args.out_dir) as folder:
            scaling(args.rounds, folder, args.old_src, args.jobs.split(","))
        return
    print(f"{os.cpu_count()} cores; shared machine, so timings are noisy")
    with tempfile.TemporaryDirectory(dir=args.out_dir) as folder:
        outs = [] if args.skip_file else ["big.npz"] + (["big.zarr"] if args.zarr else [])
        for name in outs:
            out = os.path.join(folder, name)
            command = ["sweep", "3ups_pu", "--grid", *GRID, "--out", out, "--max-poses", "10000000",
                       "--no-progress"]
            report = child(_CLI, json.dumps(command))
            size = (os.path.getsize(out) if os.path.isfile(out) else
                    sum(os.path.getsize(os.path.join(d, f)) for d, _, fs in os.walk(out) for f in fs))
            arrays, seconds = child(_READ, out, "zarr" if name.endswith(".zarr") else "npz",
                                    os.path.dirname(os.path.abspath(__file__)))
            print(f"10^7 poses -> {name}: exit {report['code']}, {report['seconds']:.1f} s, "
                  f"peak RSS {mb(report['rss_kb'])} (VmHWM {mb(report['hwm_kb'])}), "
                  f"{size / 1e9:.2f} GB on disk; read back {arrays} arrays in {seconds:.1f} s "
                  "(in a child of its own)")
            if os.path.isfile(out):
                os.unlink(out)
    if args.reduce_poses:
        report = child(_REDUCE, str(args.reduce_poses))
        print(f"reduction over {reduction_summary(report)}")
    if args.workspace:
        report = child(_WORKSPACE, str(args.workspace))
        print(f"6-D workspace of 6ups_ppps, {args.workspace}^6 = {reduction_summary(report)}, "
              f"condition max {report['condition_max']}")

if __name__ == "__main__":
    main()
