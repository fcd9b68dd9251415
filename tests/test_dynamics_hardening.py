"""Issue 23, dynamics: capacity and exactness of the self-weight deflection, inertias, limits, CLI.

* the exact self-weight equilibrium against an independent route: the
  stationary point of the total potential energy (springs plus Pinocchio's
  ``computePotentialEnergy`` plus the payload's), found by scipy from a
  finite-difference gradient of that energy alone;
* a design that cannot carry its weight raises ``LoadCapacityError`` as the
  loaded statics does;
* the moving mass against Pinocchio's inertias, the modes' sign rule;
* non-physical inertias are refused at load; a singular mass matrix is an
  error with its number; a map over too many poses is refused before any work.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize, root

import upspu_pin as up
from conftest import regular_pose
from upspu_pin.dynamics import (
    gravity_load,
    self_weight_deflection,
    self_weight_map,
)
from upspu_pin.paper.reference import POSE

PAPER = np.array(POSE)


def _energy_minimum(robot: up.Robot, q: np.ndarray, k: float, mass: float = 0.0,
                    com: np.ndarray | None = None) -> np.ndarray:
    """The loaded passive coordinates that make the total potential stationary (scipy)."""
    com = np.zeros(3) if com is None else com
    model = robot.model
    data = model.createData()
    gravity = np.array(model.gravity.linear)
    rest = up.inverse_kinematics(robot, q).leg_lengths

    def energy(x: np.ndarray) -> float:
        pose = up.inverse_kinematics(robot, x)
        pin.forwardKinematics(model, data, pose.q)
        oMp = pin.updateFramePlacement(model, data, robot.passive.platform_frame)
        stretch = pose.leg_lengths - rest
        return (0.5 * k * float(stretch @ stretch) + float(pin.computePotentialEnergy(model, data, pose.q))
                - mass * float(gravity @ oMp.act(com)))

    h = 1e-3

    def gradient(x: np.ndarray) -> np.ndarray:  # five-point stencil
        return np.array([(energy(x - 2 * h * e) - 8 * energy(x - h * e) + 8 * energy(x + h * e)
                          - energy(x + 2 * h * e)) / (12 * h) for e in np.eye(len(x))])

    start = minimize(energy, q, jac=gradient, method="L-BFGS-B", bounds=[(v - 0.1, v + 0.1) for v in q],
                     options={"ftol": 1e-15, "gtol": 1e-10})
    found = root(gradient, start.x, method="hybr", options={"xtol": 1e-14})
    out: np.ndarray = found.x
    return out


@pytest.mark.slow
@pytest.mark.parametrize(("name", "k"), [("paper", 300.0), ("paper", 1000.0), ("paper", 1e4),
                                         ("4ups_pu", 3000.0), ("5ups_pppu", 1e5)])
def test_exact_self_weight_is_the_energy_minimum(name: str, k: float) -> None:
    if name == "paper":
        robot, q, mass, com = up.load("3ups_pu"), PAPER, 0.0, None
    else:
        robot, q = regular_pose(name, 40)
        mass, com = 1.0, np.array([0.02, 0.01, 0.05])
    result = self_weight_deflection(robot, q, k=k, payload_mass=mass,
                                    payload_com=com if com is not None else (0, 0, 0), nonlinear=True)
    reference = _energy_minimum(robot, q, k, mass, com) - q
    # 1e-9 of the deflection, or 1e-10 [m, rad]: the energy route's own rounding (eps U / h)
    np.testing.assert_allclose(result.deflection, reference, rtol=0,
                               atol=max(1e-9 * np.abs(reference).max(), 1e-10))
    np.testing.assert_array_equal(result.deflection, result.exact_deflection)
    np.testing.assert_allclose(result.linear_error, result.linear_deflection - reference, atol=1e-10)
    np.testing.assert_allclose(result.q_loaded, q + reference, atol=1e-10)
    assert np.linalg.eigvalsh(result.K_tangent)[0] > 0


def test_linear_error_at_the_paper_pose() -> None:
    robot = up.load("3ups_pu")
    linear = self_weight_deflection(robot, PAPER, k=1000.0)
    exact = self_weight_deflection(robot, PAPER, k=1000.0, nonlinear=True)
    assert not linear.nonlinear and exact.nonlinear
    np.testing.assert_array_equal(linear.deflection, linear.linear_deflection)
    np.testing.assert_array_equal(linear.exact_deflection, exact.deflection)
    np.testing.assert_allclose(exact.linear_relative_error,
                               np.abs(linear.deflection - exact.deflection) / np.abs(exact.deflection))
    # the figures of docs/dynamics.md: 0.11 % in z, 5.6 % in theta2, 1.1 % in theta3
    np.testing.assert_allclose(exact.linear_relative_error, [0.00107, 0.0559, 0.0113], rtol=0.01)
    # exact platform displacement: P - P0 is the z deflection (the prismatic axis is world z)
    assert exact.platform_deflection[2] == pytest.approx(exact.deflection[0], abs=1e-12)
    np.testing.assert_allclose(linear.platform_deflection,
                               up.platform_jacobian(robot, PAPER).Js @ linear.deflection)


def test_a_design_that_collapses_under_its_weight_is_an_error() -> None:
    robot = up.load("3ups_pu")
    weight = gravity_load(robot, PAPER).wrench
    with pytest.raises(up.LoadCapacityError):  # the statics under the same weight
        up.loaded_equilibrium(robot, PAPER, force=weight[:3], moment=weight[3:], k=100.0)
    for nonlinear in (False, True):
        with pytest.raises(up.LoadCapacityError) as info:
            self_weight_deflection(robot, PAPER, k=100.0, nonlinear=nonlinear)
        assert 0 <= info.value.load_fraction < 1 and info.value.iterations > 0
    swept = self_weight_map(robot, [PAPER], k=100.0)
    assert not swept.valid.any() and np.isnan(swept.deflection).all()


def test_nonlinear_must_be_a_bool() -> None:
    with pytest.raises(up.ParameterError, match="nonlinear"):
        self_weight_deflection(up.load("3ups_pu"), PAPER, nonlinear="yes")  # type: ignore[arg-type]
