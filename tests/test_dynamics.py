"""Mass matrix, natural frequencies and self-weight against independent computations.

* M_red against finite differences of the closed chain's kinetic energy
  (Pinocchio's ``computeKineticEnergy`` at velocities obtained by
  differentiating the inverse kinematics: no G, no CRBA);
* the frequencies against a time simulation of small free vibrations of the
  nonlinear closed chain (Pinocchio's ``constraintDynamics`` with its own
  rigid 3-D loop constraints and the actuators as springs);
* gravity's generalised force against finite differences of the potential
  energy (``computePotentialEnergy``), and the self-weight deflection against
  ``loaded_equilibrium`` under that force's platform wrench.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import upspu_pin as up
from conftest import regular_pose
from upspu_pin.dynamics import (
    frequency_map,
    gravity_load,
    natural_frequencies,
    reduced_mass_matrix,
    self_weight_deflection,
    self_weight_map,
)

#: Variants (with random geometry) for the checks; one with m > n.
CASES = ("3ups_pu", "4ups_pu", "4ups_ps", "5ups_pppu")


def _full_velocity(robot: up.Robot, qp: np.ndarray, rate: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Every joint's velocity for passive rates ``rate``, by central differences of the IK."""
    plus = up.inverse_kinematics(robot, qp + h * rate).q
    minus = up.inverse_kinematics(robot, qp - h * rate).q
    out: np.ndarray = (plus - minus) / (2 * h)  # every joint is 1-DOF: nq == nv, q differences are velocities
    return out


def _lopsided(robot: up.Robot, seed: int) -> up.Robot:
    """The robot with every body's centre of mass moved off its axes and its principal axes turned.

    The family's own bodies are symmetric about their joint axes, so that the
    open tree's M(q) is diagonal; these make it full.
    """
    rng = np.random.default_rng(seed)
    model = robot.model
    for jid in range(1, model.njoints):
        old = model.inertias[jid]
        if old.mass <= 0:
            continue
        shift = rng.uniform(-0.03, 0.03, 3)
        turn = pin.exp3(rng.uniform(-1.0, 1.0, 3))  # principal axes turned: still a physical inertia
        rotational = turn @ old.inertia @ turn.T
        model.inertias[jid] = pin.Inertia(old.mass, old.lever + shift, rotational)
    return robot.with_model(model)


@pytest.mark.parametrize("name", [*CASES, "lopsided"])
def test_reduced_mass_matches_kinetic_energy(name: str) -> None:
    if name == "lopsided":
        robot, q = regular_pose("3ups_pu", 31)
        robot = _lopsided(robot, 31)
        full_M = pin.crba(robot.model, robot.model.createData(), up.inverse_kinematics(robot, q).q)
        assert np.abs(np.triu(full_M, 1)).max() > 1e-3  # really not diagonal
    else:
        robot, q = regular_pose(name, 31)
    model = robot.model
    data = model.createData()
    full = up.inverse_kinematics(robot, q).q

    def energy(rate: np.ndarray) -> float:
        return float(pin.computeKineticEnergy(model, data, full, _full_velocity(robot, q, rate)))

    n = robot.n
    eye = np.eye(n)
    reference = np.empty((n, n))
    single = [energy(eye[i]) for i in range(n)]
    for i in range(n):
        reference[i, i] = 2 * single[i]
        for j in range(i + 1, n):
            reference[i, j] = reference[j, i] = energy(eye[i] + eye[j]) - single[i] - single[j]
    M = reduced_mass_matrix(robot, q).M
    scale = np.sqrt(np.outer(np.diag(reference), np.diag(reference)))
    assert np.abs(M - reference).max() / 1.0 <= 1e-6 * scale.max()
    assert (np.abs(M - reference) <= 1e-6 * scale).all(), np.abs(M - reference) / scale


def _rigid_closures(robot: up.Robot, model: pin.Model) -> tuple[object, object]:
    """The loop closures as rigid 3-D constraints of Pinocchio's constrained dynamics."""
    cms = pin.StdVec_RigidConstraintModel()
    for leg in robot.legs:
        tip, socket = model.frames[leg.tip_frame], model.frames[leg.socket_frame]
        cms.append(pin.RigidConstraintModel(
            pin.ContactType.CONTACT_3D, model, tip.parentJoint, tip.placement,
            socket.parentJoint, socket.placement, pin.ReferenceFrame.LOCAL,
        ))
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    return cms, cds


def _simulated_period(
    robot: up.Robot, q0: np.ndarray, shape: np.ndarray, k: float, period_guess: float
) -> tuple[float, float]:
    """Period [s] of the free vibration started at rest from q0 + a small ``shape``; closure drift [m]."""
    model = robot.model
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    cms, cds = _rigid_closures(robot, model)
    pin.initConstraintDynamics(model, data, cms, cds)
    settings = pin.ProximalSettings(1e-14, 0.0, 1)
    rest = up.inverse_kinematics(robot, q0).q
    prism_q = [leg.idx_q[2] for leg in robot.legs]
    prism_v = [leg.idx_v[2] for leg in robot.legs]

    def acceleration(q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = np.zeros(model.nv)
        tau[prism_v] = -k * (q[prism_q] - rest[prism_q])  # the actuators: springs at rest at q0
        return np.array(pin.constraintDynamics(model, data, q, v, tau, cms, cds, settings))

    amplitude = 1e-4 / float(np.abs(shape).max())
    q = up.inverse_kinematics(robot, q0 + amplitude * shape).q
    v = np.zeros(model.nv)
    watch = list(robot.passive.idx_q)[int(np.argmax(np.abs(shape)))]
    dt = period_guess / 400
    ys = []
    for _ in range(3 * 400):  # three periods, RK4
        ys.append(q[watch] - rest[watch])
        a1 = acceleration(q, v)
        a2 = acceleration(q + dt / 2 * v, v + dt / 2 * a1)
        a3 = acceleration(q + dt / 2 * (v + dt / 2 * a1), v + dt / 2 * a2)
        a4 = acceleration(q + dt * (v + dt / 2 * a2), v + dt * a3)
        q, v = (q + dt * v + dt**2 / 6 * (a1 + a2 + a3),
                v + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4))
    y = np.array(ys)
    t = dt * np.arange(len(y))
    s = np.nonzero(np.sign(y[:-1]) != np.sign(y[1:]))[0]
    crossings = t[s] - y[s] * dt / (y[s + 1] - y[s])
    assert len(crossings) >= 5
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    drift = max(
        float(np.linalg.norm(data.oMf[leg.tip_frame].translation - data.oMf[leg.socket_frame].translation))
        for leg in robot.legs
    )
    return 2 * float(np.mean(np.diff(crossings))), drift


@pytest.mark.parametrize("name", ["3ups_pu", "4ups_ps", "lopsided"])
def test_frequencies_match_free_vibration(name: str) -> None:
    robot, q = regular_pose("3ups_pu" if name == "lopsided" else name, 32)
    if name == "lopsided":
        robot = _lopsided(robot, 32)
    k = 2000.0
    result = natural_frequencies(robot, q, k=k)
    for j in range(robot.n):
        period, drift = _simulated_period(robot, q, result.modes[:, j], k, 1 / result.frequencies[j])
        assert abs(period * result.frequencies[j] - 1) < 1e-4, (j, period, result.frequencies)
        assert drift < 1e-9


@pytest.mark.parametrize("name", CASES)
def test_modes_diagonalise_mass_and_stiffness(name: str) -> None:
    robot, q = regular_pose(name, 33)
    result = natural_frequencies(robot, q, k=[1e6 * (1 + 0.1 * i) for i in range(robot.m)])
    Phi = result.modes
    np.testing.assert_allclose(Phi.T @ result.M @ Phi, np.eye(robot.n), atol=1e-9)
    np.testing.assert_allclose(Phi.T @ result.K @ Phi, np.diag(result.omega**2), rtol=1e-9,
                               atol=1e-9 * result.omega[-1] ** 2)
    assert (np.diff(result.frequencies) >= 0).all()
    np.testing.assert_allclose(result.omega, 2 * math.pi * result.frequencies)
    np.testing.assert_allclose(result.K, up.traditional_stiffness(robot, q, k=result.k.tolist()).K)
    assert result.axes == robot.passive_joints
    assert max(result.mode(0).values()) == 1.0


def test_frequencies_scale_with_root_k_and_vjm_limits() -> None:
    robot, q = regular_pose("3ups_pu", 34)
    soft = natural_frequencies(robot, q, k=1e4)
    stiff = natural_frequencies(robot, q, k=4e4)
    np.testing.assert_allclose(stiff.frequencies, 2 * soft.frequencies, rtol=1e-12)
    rigid = natural_frequencies(robot, q, k=1e7, stiffness="VJM", links=up.LinkStiffness(E=math.inf))
    tsm = natural_frequencies(robot, q, k=1e7)
    np.testing.assert_allclose(rigid.frequencies, tsm.frequencies, rtol=1e-9)
    flexible = natural_frequencies(robot, q, k=1e7, stiffness="vjm")
    assert flexible.stiffness == "VJM"
    assert (flexible.frequencies < tsm.frequencies).all()


def test_bad_stiffness_name_is_an_error() -> None:
    robot, q = regular_pose("3ups_pu", 35)
    with pytest.raises(up.UnknownNameError, match="TSM, VJM"):
        natural_frequencies(robot, q, stiffness="KCM")


def _potential_gradient(robot: up.Robot, q: np.ndarray, mass: float, com: np.ndarray) -> np.ndarray:
    """-dV/dq_p by central differences of Pinocchio's potential energy plus the payload's."""
    model = robot.model
    data = model.createData()
    gravity = np.array(model.gravity.linear)

    def potential(qp: np.ndarray) -> float:
        full = up.inverse_kinematics(robot, qp).q
        bodies = float(pin.computePotentialEnergy(model, data, full))
        pin.forwardKinematics(model, data, full)
        oMp = pin.updateFramePlacement(model, data, robot.passive.platform_frame)
        return bodies - mass * float(gravity @ oMp.act(com))

    h = 1e-6
    return np.array([-(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(robot.n)])


@pytest.mark.parametrize("name", CASES)
def test_gravity_matches_potential_energy(name: str) -> None:
    robot, q = regular_pose(name, 36)
    com = np.array([0.03, -0.02, 0.08])
    load = gravity_load(robot, q, payload_mass=1.5, payload_com=com)
    reference = _potential_gradient(robot, q, 1.5, com)
    np.testing.assert_allclose(load.generalized_force, reference, rtol=1e-6,
                               atol=1e-6 * np.abs(reference).max())
    Js = up.platform_jacobian(robot, q).Js
    np.testing.assert_allclose(Js.T @ load.wrench, load.generalized_force, atol=1e-9)
    assert load.moving_mass > 1.5


@pytest.mark.parametrize("name", ["3ups_pu", "4ups_pu", "5ups_pppu", "6ups_ppps"])
def test_self_weight_matches_loaded_equilibrium(name: str) -> None:
    robot, q = regular_pose(name, 37)
    com = np.array([0.02, 0.01, 0.05])
    k = 1e6
    result = self_weight_deflection(robot, q, payload_mass=2.0, payload_com=com, k=k)
    force = _potential_gradient(robot, q, 2.0, com)  # independent of the code under test
    Js = up.platform_jacobian(robot, q).Js
    wrench = Js @ np.linalg.lstsq(Js.T @ Js, force, rcond=None)[0]
    eq = up.loaded_equilibrium(robot, q, force=wrench[:3], moment=wrench[3:], k=k)
    exact = eq.q_loaded - q
    # The CCT is the linear answer: its relative error is of order |dq| / L (L ~ 1 m); the
    # TSM's (no geometric stiffness) is 3 to 60 times larger at these poses.
    size = np.abs(exact).max()
    assert np.abs(result.deflection - exact).max() <= size * size / 1.0
    np.testing.assert_allclose(result.platform_deflection, Js @ result.deflection)
    assert result.axes == robot.passive_joints


@pytest.mark.parametrize("mass", [-1.0, math.nan, math.inf, True])
def test_bad_payload_is_an_error(mass: float) -> None:
    robot, q = regular_pose("3ups_pu", 38)
    with pytest.raises(up.ParameterError, match="payload_mass"):
        gravity_load(robot, q, payload_mass=mass)
    with pytest.raises(up.ParameterError, match="payload_com"):
        gravity_load(robot, q, payload_com=(0.0, 1.0))


def test_maps_follow_the_validity_rule_and_the_per_pose_values() -> None:
    robot = up.load("3ups_pu")
    rng = np.random.default_rng(39)
    lo, hi = robot.passive.lower, robot.passive.upper
    q = (lo + hi) / 2 + rng.uniform(-1.1, 1.1, (40, robot.n)) * (hi - lo) / 2
    swept = up.sweep(robot, q, kernel="numpy")
    freq = frequency_map(robot, q, k=3e3)
    weight = self_weight_map(robot, q, k=1e6, payload_mass=1.0)
    assert 0 < swept.valid.sum() < len(q)
    np.testing.assert_array_equal(freq.valid, swept.valid)
    np.testing.assert_array_equal(weight.valid, swept.valid)
    assert np.isnan(freq.frequencies[~freq.valid]).all() and np.isnan(weight.deflection[~weight.valid]).all()
    for i in np.flatnonzero(freq.valid)[:5]:
        expected = natural_frequencies(robot, q[i], k=3e3).frequencies
        np.testing.assert_array_equal(freq.frequencies[i], expected)
        one = self_weight_deflection(robot, q[i], k=1e6, payload_mass=1.0)
        np.testing.assert_array_equal(weight.deflection[i], one.deflection)
        np.testing.assert_array_equal(weight.platform_deflection[i], one.platform_deflection)
    assert freq.lowest_over_workspace == np.nanmin(freq.frequencies)


def test_maps_refuse_bad_input_before_any_pose() -> None:
    robot = up.load("3ups_pu")
    with pytest.raises(up.ConfigurationError):
        frequency_map(robot, [[0.8, 0.0]])
    for not_real in ([[0.8, True, 0.0]], [[0.8, 0.1j, 0.0]]):  # the sweeps' rule: never converted
        with pytest.raises(up.ConfigurationError, match="real numbers"):
            frequency_map(robot, not_real)
        with pytest.raises(up.ConfigurationError, match="real numbers"):
            self_weight_map(robot, not_real)
    with pytest.raises(up.UnknownNameError):
        frequency_map(robot, [[0.8, 0.0, 0.0]], stiffness="KSM")
    with pytest.raises(up.ParameterError, match="k"):
        self_weight_map(robot, [[0.8, 0.0, 0.0]], k=-1.0)
    empty = frequency_map(robot, [[5.0, 0.0, 0.0]])
    with pytest.raises(up.ParameterError, match="at least one"):
        empty.lowest_over_workspace  # noqa: B018
