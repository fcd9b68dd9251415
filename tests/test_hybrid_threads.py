"""The hybrid functions give the serial answer bit for bit from many threads on one machine."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.hybrid import (
    hybrid_equilibrium,
    mount,
    tool_compliance,
    tool_congruence_stiffness,
    tool_jacobian,
)


@pytest.mark.slow
def test_threads_agree_with_serial() -> None:
    hybrid = mount(up.load("3ups_pu"), "asr_twodof", at=(0, 0, 0.03, np.pi / 2, 0, 0), joint_stiffness=20.0)
    rng = np.random.default_rng(8)
    poses = [(np.array([0.66, 0.17, 0.0]) + rng.uniform(-1, 1, 3) * [0.1, 0.15, 0.15],
              rng.uniform(-1.2, 1.2, 2)) for _ in range(40)]

    def work(pose: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        q, a = pose
        return np.concatenate([
            tool_jacobian(hybrid, q, a).J.ravel(),
            tool_compliance(hybrid, q, a).C.ravel(),
            tool_congruence_stiffness(hybrid, q, a, force=(1.0, 2.0, -3.0)).K.ravel(),
            hybrid_equilibrium(hybrid, q, a, force=(0.1, 0.2, -0.3)).x_loaded,
        ])

    serial = [work(p) for p in poses]
    with ThreadPoolExecutor(4) as pool:
        parallel = list(pool.map(work, poses * 3))
    for i, got in enumerate(parallel):
        np.testing.assert_array_equal(got, serial[i % len(poses)])
