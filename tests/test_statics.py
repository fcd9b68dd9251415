"""Nonlinear statics: derivatives against finite differences, convergence, capacity errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

import upspu_pin as up
from conftest import VARIANT_NAMES, regular_pose
from upspu_pin.cli import main
from upspu_pin.errors import LoadCapacityError
from upspu_pin.mechanics.chain_kinematics import chain_kinematics
from upspu_pin.statics import PassiveLegStiffness, loaded_equilibrium
from upspu_pin.statics.energy import potential_energy, residual, tangent
from upspu_pin.statics.equilibrium import elastic_system

HOME_3 = up.VARIANTS["3ups_pu"].home


@pytest.mark.parametrize("compliant", [False, True])
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_kinematic_hessians_match_finite_differences(name: str, compliant: bool) -> None:
    robot, q = regular_pose(name, 1, max_condition=1e4)
    chain = robot.chain(compliant=compliant)
    rng = np.random.default_rng(2)
    x = chain.coordinates_from(q, 0.01 * rng.standard_normal(len(chain.virtual)))
    kin = chain_kinematics(chain, x)
    h = 1e-6
    for b in range(chain.size):
        e = np.zeros(chain.size)
        e[b] = h
        plus = chain_kinematics(chain, x + e, hessians=False)
        minus = chain_kinematics(chain, x - e, hessians=False)
        np.testing.assert_allclose(kin.H[:, :, b], (plus.J - minus.J) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(kin.Js_dx[:, :, b], (plus.Js - minus.Js) / (2 * h), atol=1e-8)
        np.testing.assert_allclose(kin.J[:, b], (plus.lengths - minus.lengths) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(kin.H, kin.H.transpose(0, 2, 1), atol=1e-14)


@pytest.mark.parametrize("compliant", [False, True])
@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_the_legs_at_once_are_each_legs_own_products_bit_for_bit(name: str, compliant: bool) -> None:
    """chain_kinematics batches the legs; each leg's numbers are the single-leg calls' exactly.

    The reference is one leg at a time with the calls the statics was checked with: the norm as
    the square root of d . d, ``u @ Jp``, ``np.outer`` and ``np.tensordot(u, Hp, axes=1)``.
    """
    import pinocchio as pin

    from upspu_pin.mechanics.chain_kinematics import kinematic_hessian

    robot, q = regular_pose(name, 3, max_condition=1e4)
    chain = robot.chain(compliant=compliant)
    rng = np.random.default_rng(4)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(5):
        x = chain.coordinates_from(q + 0.02 * rng.standard_normal(len(q)),
                                   0.01 * rng.standard_normal(len(chain.virtual)))
        kin = chain_kinematics(chain, x)
        model, data = chain.model, chain.model.createData()
        pin.computeJointJacobians(model, data, x)
        pin.updateFramePlacements(model, data)
        pin.computeJointKinematicHessians(model, data, x)
        for i, fid in enumerate(chain.socket_frames):
            d = data.oMf[fid].translation - chain.base_points[i]
            rho = np.sqrt(d.dot(d))
            u = d / rho
            Jp = pin.getFrameJacobian(model, data, fid, lwa)[:3]
            Ji = u @ Jp
            transverse = Jp - np.outer(u, Ji)
            Hp = kinematic_hessian(model, data, fid)[:3]
            Hi = (transverse.T @ transverse) / rho + np.tensordot(u, Hp, axes=1)
            np.testing.assert_array_equal(kin.vectors[i], d)
            np.testing.assert_array_equal(kin.lengths[i], rho)
            np.testing.assert_array_equal(kin.J[i], Ji)
            np.testing.assert_array_equal(kin.H[i], Hi)


def test_rigid_chain_matches_the_closed_chain_jacobian(robots: dict[str, up.Robot]) -> None:
    for name, robot in robots.items():
        q = np.asarray(up.VARIANTS[name].home)
        kin = chain_kinematics(robot.chain(), q, hessians=False)
        jac = up.parallel_jacobians(robot, q)
        np.testing.assert_allclose(kin.J, jac.J_rigid, atol=1e-14)
        np.testing.assert_allclose(kin.lengths, jac.B, atol=1e-14)


@pytest.mark.parametrize("compliant", [False, True])
def test_gradient_and_tangent_match_finite_differences(compliant: bool) -> None:
    robot = up.load("4ups_pu")
    passive = PassiveLegStiffness() if compliant else None
    system = elastic_system(robot, HOME_3, force=[3.0, -2.0, -40.0], passive=passive)
    x = system.x0 + 0.01 * np.random.default_rng(3).standard_normal(system.chain.size)
    kin = chain_kinematics(system.chain, x)
    r, K = residual(system, kin), tangent(system, kin)
    h = 1e-6
    for b in range(len(x)):
        e = np.zeros(len(x))
        e[b] = h
        dU = (potential_energy(system, x + e) - potential_energy(system, x - e)) / (2 * h)
        assert dU == pytest.approx(r[b], rel=1e-6, abs=1e-6)
        dr = (residual(system, chain_kinematics(system.chain, x + e))
              - residual(system, chain_kinematics(system.chain, x - e))) / (2 * h)
        np.testing.assert_allclose(K[:, b], dr, rtol=1e-6, atol=1e-5)
    np.testing.assert_allclose(K, K.T, atol=1e-9)  # a force has a potential


def test_a_moment_gives_a_nonsymmetric_tangent() -> None:
    robot = up.load("3ups_pu")
    system = elastic_system(robot, HOME_3, moment=[0.5, -0.3, 0.2])
    assert not system.conservative
    with pytest.raises(ValueError, match="no potential"):
        potential_energy(system, system.x0)
    kin = chain_kinematics(system.chain, system.x0)
    K = tangent(system, kin)
    h = 1e-6
    for b in range(3):
        e = np.zeros(3)
        e[b] = h
        dr = (residual(system, chain_kinematics(system.chain, system.x0 + e))
              - residual(system, chain_kinematics(system.chain, system.x0 - e))) / (2 * h)
        np.testing.assert_allclose(K[:, b], dr, atol=1e-6)
    assert np.abs(K - K.T).max() > 1e-3


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_equilibrium_balances_the_load(name: str) -> None:
    robot, q = regular_pose(name, 4, max_condition=1e4)
    C = up.kinetostatic_compliance(robot, q).C
    force = np.array([0.3, -0.2, -1.0])
    force *= 0.01 / max(float(np.abs(C[:, :3] @ force).max()), 1e-12)  # about 1 cm or 0.01 rad
    eq = loaded_equilibrium(robot, q, force=force)
    jac = up.parallel_jacobians(robot, eq.q_loaded)
    generalised = jac.Js.T @ np.concatenate([force, np.zeros(3)])
    np.testing.assert_allclose(jac.J_rigid.T @ eq.actuator_forces, generalised,
                               atol=1e-12 * np.abs(generalised).max() + 1e-12)
    np.testing.assert_allclose(eq.actuator_forces, eq.k * (eq.leg_lengths - eq.rest_lengths))
    np.testing.assert_allclose(eq.K_tangent, eq.K_tangent.T, atol=1e-9)
    assert np.linalg.eigvalsh(eq.K_tangent)[0] > 0


def test_zero_load_leaves_the_pose() -> None:
    eq = loaded_equilibrium(up.load("3ups_pu"), HOME_3)
    np.testing.assert_array_equal(eq.q_loaded, HOME_3)
    np.testing.assert_allclose(eq.deflection, 0.0, atol=1e-15)
    np.testing.assert_allclose(eq.K_tangent, up.traditional_stiffness(up.load("3ups_pu"), HOME_3).K,
                               rtol=1e-12)


@pytest.mark.slow
def test_buckling_load_raises_with_the_fraction_carried() -> None:
    with pytest.raises(LoadCapacityError) as info:
        loaded_equilibrium(up.load("3ups_pu"), HOME_3, force=[0, 0, -5000.0])
    assert info.value.reason.startswith("divergence")
    assert 0 < info.value.load_fraction < 0.2  # it buckles near 350 N
    assert info.value.value < 1.0  # the tangent is nearly singular there


def test_leaving_the_stroke_raises() -> None:
    with pytest.raises(LoadCapacityError) as info:
        loaded_equilibrium(up.load("3ups_pu"), HOME_3, force=[0, 0, 4000.0])
    assert info.value.reason == "stroke"
    assert info.value.value > 1.45  # leg_max


@pytest.mark.slow
def test_cli_statics_json(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["statics", "3ups_pu", "--q", *map(str, HOME_3), "--force", "0", "0", "-50", "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    for key in ("q_loaded", "deflection", "actuator_forces", "tangent_K"):
        assert key in out
    assert out["deflection"][2] < 0
    assert np.asarray(out["tangent_K"]).shape == (3, 3)
    assert main([*argv, "--compliant-passive"]) == 0
    assert np.asarray(json.loads(capsys.readouterr().out)["tangent_K"]).shape == (6, 6)
    assert main(["statics", "3ups_pu", "--q", *map(str, HOME_3), "--force", "0", "0", "-5000"]) == 1


_CLI_CASES = {
    "rigid": ([], {}),
    "moment and k": (["--moment", "0.2", "-0.1", "0.05", "--k", "2500"],
                     {"moment": [0.2, -0.1, 0.05], "k": 2500.0}),
    "compliant": (["--compliant-passive"], {"passive": PassiveLegStiffness()}),
    "passive stiffness": (["--passive-stiffness", "lateral=2e5", "torsion=3e3"],
                          {"passive": PassiveLegStiffness(lateral=2e5, torsion=3e3)}),
}


@pytest.mark.parametrize("case", list(_CLI_CASES))
def test_cli_statics_json_is_loaded_equilibrium(case: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Every number of ``statics --json`` equals ``loaded_equilibrium`` called directly, bit for bit."""
    options, kwargs = _CLI_CASES[case]
    q = (0.62, 0.12, -0.05)
    force = [3.0, -2.0, -40.0]
    argv = ["statics", "4ups_pu", "--q", *map(repr, q), "--force", *map(repr, force), *options, "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    robot = up.load("4ups_pu")
    eq = loaded_equilibrium(robot, q, force=force, **kwargs)  # type: ignore[arg-type]
    assert out["model"] == "4ups_pu" and out["passive_joints"] == list(robot.passive_joints)
    pairs = {"q": eq.q, "q_loaded": eq.q_loaded, "deflection": eq.deflection,
             "actuator_forces": eq.actuator_forces, "leg_lengths": eq.leg_lengths,
             "rest_lengths": eq.rest_lengths, "tangent_K": eq.K_tangent,
             "tangent_C_cartesian": eq.C_tangent_cartesian, "wrench": eq.wrench, "k": eq.k,
             "passive_forces": eq.passive_forces}
    for key, value in pairs.items():
        np.testing.assert_array_equal(np.asarray(out[key], dtype=float), value, err_msg=key)
    assert out["residual"] == eq.residual and out["iterations"] == eq.iterations
    np.testing.assert_array_equal(out["wrench"], [*force, *kwargs.get("moment", [0.0] * 3)])
    np.testing.assert_array_equal(out["k"], [kwargs.get("k", 1000.0)] * robot.m)
    passive = kwargs.get("passive")
    if passive is None:
        assert out["passive_stiffness"] is None and len(out["tangent_K"]) == robot.n
    else:
        assert (out["passive_stiffness"]["lateral"], out["passive_stiffness"]["torsion"]) == (
            passive.lateral, passive.torsion)
        assert len(out["tangent_K"]) == 6


@pytest.mark.slow
def test_deflection_curve_shows_where_linear_models_stop(tmp_path: object) -> None:
    from pathlib import Path

    from upspu_pin.figures.deflection import deflection_curve, plot_deflection_curve

    robot = up.load("3ups_pu")
    curve = deflection_curve(robot, HOME_3, direction=[0, 0, 0, 1, 0, 0],
                             magnitudes=np.linspace(0.0, 4.0, 9))
    rigid = curve.curves["nonlinear statics, rigid passive leg"]
    linear = curve.curves["KCM = TSM (linear, rigid passive leg)"]
    assert curve.capacity is not None and 2.0 <= curve.capacity < 4.0
    assert np.isnan(rigid[-1])
    assert rigid[1] == pytest.approx(linear[1], rel=0.05)  # 0.5 N m: close to linear
    assert abs(rigid[5] - linear[5]) > 0.2 * abs(linear[5])  # 2.5 N m: far from it
    out = Path(str(tmp_path)) / "deflection.png"
    plot_deflection_curve(curve, out)
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(up.ParameterError):
        deflection_curve(robot, HOME_3, direction=[1, 0, 0, 1, 0, 0], magnitudes=[1.0])
