"""VJM: rigid links give TSM and KCM; straight legs are two-force members; steel numbers."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

import upspu_pin as up
from conftest import VARIANT_NAMES, regular_pose
from upspu_pin.statics import PassiveLegStiffness
from upspu_pin.stiffness.ksm import kinetostatic_stiffness
from upspu_pin.stiffness.vjm import LinkStiffness, beam_compliance, virtual_joint_stiffness


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_rigid_links_give_tsm_kcm_and_ksm(name: str) -> None:
    robot, q = regular_pose(name, 30)
    tsm = up.traditional_stiffness(robot, q, k=1000.0)
    kcm = up.kinetostatic_compliance(robot, q, c=1e-3).C
    for links in (None, LinkStiffness(E=math.inf)):
        vjm = virtual_joint_stiffness(robot, q, k=1000.0, links=links)
        np.testing.assert_allclose(vjm.K, tsm.K, rtol=1e-12, atol=1e-12 * np.abs(tsm.K).max())
        np.testing.assert_allclose(vjm.C_cartesian, kcm, atol=1e-10 * np.abs(kcm).max())
    ksm = kinetostatic_stiffness(robot, q)
    with_leg = virtual_joint_stiffness(robot, q, passive=PassiveLegStiffness())
    np.testing.assert_allclose(with_leg.C_cartesian, ksm.C, atol=1e-10 * np.abs(ksm.C).max())


def test_flexible_links_converge_to_tsm_as_one_over_E() -> None:
    robot, q = regular_pose("4ups_pu", 31)
    tsm = up.traditional_stiffness(robot, q).K
    errors = [float(np.abs(virtual_joint_stiffness(robot, q, links=LinkStiffness(E=E)).K - tsm).max())
              for E in (1e11, 1e12, 1e13)]
    for coarse, fine in itertools.pairwise(errors):
        assert fine == pytest.approx(coarse / 10, rel=1e-3)


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_straight_legs_are_two_force_members(name: str) -> None:
    robot, q = regular_pose(name, 32)
    links = LinkStiffness(E=70e9, diameter=0.02)
    vjm = virtual_joint_stiffness(robot, q, k=1000.0, links=links)
    p = robot.params
    assert p is not None
    area = math.pi * 0.02**2 / 4
    k_eff = 1 / (1 / 1000.0 + (p.housing_length + p.rod_length) / (70e9 * area))
    jac = up.parallel_jacobians(robot, q)
    u = jac.A[:, :3] / jac.B[:, None]
    for K_S, ui in zip(vjm.leg_stiffness, u):
        np.testing.assert_allclose(K_S, k_eff * np.outer(ui, ui), atol=1e-9 * k_eff)
    np.testing.assert_allclose(vjm.effective_k, k_eff, rtol=1e-12)


def test_steel_legs_of_the_papers_size() -> None:
    robot = up.load("3ups_pu")
    q = up.VARIANTS["3ups_pu"].home
    steel = virtual_joint_stiffness(robot, q, links=LinkStiffness())  # E 210 GPa, d 32 mm
    tsm = up.traditional_stiffness(robot, q)
    added = np.diag(steel.C) / np.diag(tsm.C) - 1
    expected = 1000.0 * 0.84 / (210e9 * math.pi * 0.032**2 / 4)
    np.testing.assert_allclose(added, expected, rtol=1e-6)
    assert 4e-6 < expected < 6e-6


def test_beam_compliance_is_symmetric_positive_definite() -> None:
    C = beam_compliance(0.4, E=210e9, G=80e9, diameter=0.03)
    np.testing.assert_allclose(C, C.T)
    assert np.linalg.eigvalsh(C)[0] > 0


def _cantilever_tip_compliance(length: float, *, E: float, G: float, diameter: float) -> np.ndarray:
    """Tip compliance of a solid round cantilever, integrated from its sections (virtual work).

    Under a tip wrench (f, m) in beam axes (axis 1 along the beam, clamped
    at s = 0), the section at s carries the axial force f_1 and the moment
    M(s) = m + (L - s) e_1 x f. Its strain is f_1 / EA along e_1 and its
    curvature (M_1 / GJ, M_2 / EI, M_3 / EI); the tip turns by the integral of
    the curvature and moves by the integral of the strain plus curvature x
    (L - s) e_1. Gauss-Legendre with 4 points is exact for these polynomials.
    """
    area = math.pi * diameter**2 / 4
    bending = math.pi * diameter**4 / 64
    torsion = math.pi * diameter**4 / 32
    nodes, weights = np.polynomial.legendre.leggauss(4)
    s_points, w_points = length * (nodes + 1) / 2, length * weights / 2
    e1 = np.array([1.0, 0.0, 0.0])
    C = np.zeros((6, 6))
    for col in range(6):
        wrench = np.eye(6)[col]
        f, m = wrench[:3], wrench[3:]
        tip = np.zeros(6)
        for s, w in zip(s_points, w_points):
            M = m + np.cross((length - s) * e1, f)
            curvature = M / np.array([G * torsion, E * bending, E * bending])
            strain = f[0] / (E * area) * e1
            tip[:3] += w * (strain + np.cross(curvature, (length - s) * e1))
            tip[3:] += w * curvature
        C[:, col] = tip
    return C


@pytest.mark.parametrize(("length", "E", "G", "diameter"),
                         [(0.4, 210e9, 80e9, 0.03), (0.42, 70e9, 26e9, 0.032), (1.3, 2e11, 7.7e10, 0.011)])
def test_beam_compliance_is_the_cantilevers(length: float, E: float, G: float, diameter: float) -> None:
    """Against the section-by-section integral, and the textbook tip formulas one by one."""
    C = beam_compliance(length, E=E, G=G, diameter=diameter)
    expected = _cantilever_tip_compliance(length, E=E, G=G, diameter=diameter)
    np.testing.assert_allclose(C, expected, rtol=1e-12, atol=1e-14 * np.abs(expected).max())
    I = math.pi * diameter**4 / 64
    A, J, L = math.pi * diameter**2 / 4, math.pi * diameter**4 / 32, length
    # a force P across the beam bends the tip by P L^3 / 3EI and turns it by P L^2 / 2EI ...
    assert C[1, 1] == pytest.approx(L**3 / (3 * E * I), rel=1e-12)
    assert C[2, 2] == pytest.approx(L**3 / (3 * E * I), rel=1e-12)
    assert C[5, 1] == pytest.approx(L**2 / (2 * E * I), rel=1e-12)  # force along y turns it about +z
    assert C[4, 2] == pytest.approx(-(L**2) / (2 * E * I), rel=1e-12)  # force along z turns it about -y
    # ... a moment M turns it by M L / EI; a pull stretches it by P L / EA; a torque twists it by T L / GJ
    assert C[4, 4] == C[5, 5] == pytest.approx(L / (E * I), rel=1e-12)
    assert C[0, 0] == pytest.approx(L / (E * A), rel=1e-12)
    assert C[3, 3] == pytest.approx(L / (G * J), rel=1e-12)
    for i, j in ((0, 1), (0, 3), (1, 2), (1, 4), (3, 4), (3, 5), (0, 5)):
        assert C[i, j] == C[j, i] == 0.0


def test_bad_link_parameters_raise() -> None:
    with pytest.raises(up.ParameterError):
        LinkStiffness(E=-1.0)
    with pytest.raises(up.ParameterError):
        LinkStiffness(diameter=0.0)
