"""The generated numba kernel: structures, the written module, and structures the family lacks.

The family's variants (coordinate axes, identity or moved placements) are
compared with the Pinocchio definition in ``test_sweep.py``. Here a kernel
geometry is built by hand with general joint axes, turned and shifted
placements, a turned platform and a single joint, and the generated kernel is
compared with the numpy kernel, which reads the same arrays with no
simplification at all.
"""

from __future__ import annotations

import os
import subprocess
import sys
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


@needs_numba
@pytest.mark.parametrize(("kinds", "m", "general", "placed"), [
    ([REVOLUTE, PRISMATIC, REVOLUTE], 4, True, True),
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
        np.testing.assert_allclose(our_vectors, ref_vectors, rtol=0, atol=1e-12)
        # The screen: the same flags, bit for bit (the rule's own functions in both kernels),
        # on poses that pass and fail each part.
        flags = {"u_near": (our_near, ref_near)} | {
            key: (getattr(ours, key), getattr(ref, key))
            for key in ("outside_joint_limits", "outside_strokes", "singular")}
        for key, (a, b) in flags.items():
            np.testing.assert_array_equal(a, b, err_msg=key)
            assert 0 < b.sum() < len(b) or key == "singular", (key, b.sum())
        regular = ref.sigma_min > 1e-4 * ref.sigma_max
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
    (tmp_path / f"{name}.py").write_text("raise RuntimeError('a damaged kernel')\n")
    module = kernel_numba.module_for(geom)
    assert (tmp_path / f"{name}.py").read_text() == source
    assert module.N == 3 and module.M == 3


@needs_numba
def test_a_cached_kernel_is_loaded_in_the_background_after_a_small_sweep(tmp_path: Path) -> None:
    compile_it = (
        "import numpy as np, upspu_pin as up\n"
        "from upspu_pin.batch import sweep\n"
        "sweep(up.load('3ups_pu'), np.tile(up.VARIANTS['3ups_pu'].home, (3, 1)), kernel='numba')\n"
    )
    small = (
        "import time, numpy as np, upspu_pin as up\n"
        "from upspu_pin.batch import kernels, sweep\n"
        "from upspu_pin.batch.geometry import kernel_geometry\n"
        "r = up.load('3ups_pu'); g = kernel_geometry(r.geometry)\n"
        "q = np.tile(up.VARIANTS['3ups_pu'].home, (101, 1))\n"
        "print(kernels.numba_state(g), sweep(r, q).kernel)\n"
        "for _ in range(600):\n"
        "    if kernels.numba_state(g) == 'loaded':\n"
        "        break\n"
        "    time.sleep(0.05)\n"
        "print(kernels.numba_state(g), sweep(r, q).kernel)\n"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    for code in (compile_it, small):
        done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=False, timeout=300)
        assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["cached", "numpy", "loaded", "numba"]
