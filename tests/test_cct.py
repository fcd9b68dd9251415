"""CCT: the TSM at zero load, the energy Hessian at the loaded equilibrium."""

from __future__ import annotations

import numpy as np
import pytest

import upspu_pin as up
from conftest import VARIANT_NAMES, regular_pose
from upspu_pin.statics import loaded_equilibrium
from upspu_pin.statics.energy import potential_energy
from upspu_pin.statics.equilibrium import elastic_system
from upspu_pin.stiffness.cct import congruence_stiffness


def _energy_hessian(system: object, x: np.ndarray, h: float = 1e-4) -> np.ndarray:
    n = len(x)
    H = np.empty((n, n))
    U = lambda y: potential_energy(system, y)  # type: ignore[arg-type]  # noqa: E731
    for a in range(n):
        for b in range(a, n):
            ea, eb = np.eye(n)[a] * h, np.eye(n)[b] * h
            H[a, b] = H[b, a] = (U(x + ea + eb) - U(x + ea - eb) - U(x - ea + eb)
                                 + U(x - ea - eb)) / (4 * h * h)
    return H


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_cct_at_zero_load_is_tsm(name: str) -> None:
    robot, q = regular_pose(name, 20)
    cct = congruence_stiffness(robot, q)
    tsm = up.traditional_stiffness(robot, q)
    np.testing.assert_allclose(cct.K, tsm.K, rtol=1e-12, atol=1e-12 * np.abs(tsm.K).max())
    assert not cct.K_g.any()


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_cct_is_the_energy_hessian_at_the_loaded_equilibrium(name: str) -> None:
    robot, q = regular_pose(name, 21)
    C = up.kinetostatic_compliance(robot, q).C
    force = np.array([0.4, -0.3, -1.0])
    force *= 0.02 / float(np.abs(C[:, :3] @ force).max())  # deflection about 2 cm or 0.02 rad
    eq = loaded_equilibrium(robot, q, force=force)
    cct = congruence_stiffness(robot, eq.q_loaded, force=force, actuator_forces=eq.actuator_forces)
    H = _energy_hessian(elastic_system(robot, q, force=force), eq.x_loaded)
    assert np.abs(cct.K - H).max() <= 1e-6 * np.abs(H).max()
    np.testing.assert_allclose(cct.K, eq.K_tangent, atol=1e-10 * np.abs(H).max())
    assert np.abs(cct.K_load).max() <= 1e-12 * np.abs(cct.K).max()  # P(q) is linear in q here
    assert np.abs(cct.K_g).max() > 1e-3 * np.linalg.eigvalsh(cct.K)[0]  # and the load matters
    if robot.m == robot.n:  # tau is fixed by statics alone
        balanced = congruence_stiffness(robot, eq.q_loaded, force=force)
        np.testing.assert_allclose(balanced.actuator_forces, eq.actuator_forces,
                                   atol=1e-9 * np.abs(eq.actuator_forces).max())


def test_cct_with_a_moment_plus_its_load_term_is_the_tangent() -> None:
    robot = up.load("3ups_pu")
    q = up.VARIANTS["3ups_pu"].home
    eq = loaded_equilibrium(robot, q, moment=[0.2, -0.1, 0.05], force=[0, 0, -20.0])
    cct = congruence_stiffness(robot, eq.q_loaded, moment=[0.2, -0.1, 0.05], force=[0, 0, -20.0],
                               actuator_forces=eq.actuator_forces)
    np.testing.assert_allclose(cct.K + cct.K_load, eq.K_tangent, atol=1e-10)
    assert np.abs(cct.K_load).max() > 1e-3


def test_a_buckling_load_is_refused_not_returned_as_an_indefinite_stiffness() -> None:
    robot = up.load("3ups_pu")
    with pytest.raises(up.LoadCapacityError) as info:
        up.congruence_stiffness(robot, up.VARIANTS["3ups_pu"].home, force=[0.0, 0.0, -1e5])
    assert info.value.reason == "unstable" and info.value.value < 0


def test_a_refused_load_says_no_equilibrium_was_solved_not_nan() -> None:
    robot = up.load("3ups_pu")
    with pytest.raises(up.LoadCapacityError) as info:
        up.congruence_stiffness(robot, (0.66, 0.0, 0.0), force=(0.0, 0.0, 1e6))
    message = str(info.value)
    assert "nan" not in message.lower()
    assert "no equilibrium was solved" in message and info.value.value < 0
