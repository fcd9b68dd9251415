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

import json
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import minimize, root

import upspu_pin as up
from conftest import regular_pose
from upspu_pin.cli import main
from upspu_pin.dynamics import (
    frequency_map,
    gravity_load,
    natural_frequencies,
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


@pytest.mark.parametrize(("name", "k"), [
    pytest.param("paper", 300.0, marks=pytest.mark.slow), ("paper", 1000.0),
    pytest.param("paper", 1e4, marks=pytest.mark.slow),
    pytest.param("4ups_pu", 3000.0, marks=pytest.mark.slow),
    pytest.param("5ups_pppu", 1e5, marks=pytest.mark.slow),
])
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


@pytest.mark.slow
def test_a_design_that_collapses_under_its_weight_is_an_error() -> None:
    robot = up.load("3ups_pu")
    weight = gravity_load(robot, PAPER).wrench
    with pytest.raises(up.LoadCapacityError):  # the statics under the same weight
        up.loaded_equilibrium(robot, PAPER, force=weight[:3], moment=weight[3:], k=100.0)
    with pytest.raises(up.LoadCapacityError) as info:
        self_weight_deflection(robot, PAPER, k=100.0)
    assert 0 <= info.value.load_fraction < 1 and info.value.iterations > 0


@pytest.mark.slow
def test_a_collapsing_design_is_an_error_with_nonlinear_and_invalid_in_a_map() -> None:
    robot = up.load("3ups_pu")
    with pytest.raises(up.LoadCapacityError) as info:
        self_weight_deflection(robot, PAPER, k=100.0, nonlinear=True)
    assert 0 <= info.value.load_fraction < 1
    swept = self_weight_map(robot, [PAPER, [0.8, 0.0, 0.0]], k=100.0)
    assert not swept.valid[0] and np.isnan(swept.deflection[0]).all()


def test_nonlinear_must_be_a_bool() -> None:
    with pytest.raises(up.ParameterError, match="nonlinear"):
        self_weight_deflection(up.load("3ups_pu"), PAPER, nonlinear="yes")  # type: ignore[arg-type]


# ------------------------------------------------------------ inertias and the mass matrix


def _with_inertia(robot: up.Robot, link: str, **moments: float) -> str:
    """The robot's URDF with ``link``'s <inertia> attributes replaced."""
    urdf = robot.urdf
    start = urdf.index(f'<link name="{link}">')
    at = urdf.index("<inertia ", start)
    end = urdf.index("/>", at)
    attributes = dict(re.findall(r'(\w+)="([^"]*)"', urdf[at:end]))
    attributes |= {name: repr(value) for name, value in moments.items()}
    text = "<inertia " + " ".join(f'{name}="{value}"' for name, value in attributes.items())
    return urdf[:at] + text + urdf[end:]


@pytest.mark.parametrize(("link", "moments", "rule"), [
    ("leg2_housing", {"ixx": -1e-3}, "expected every principal moment >= 0"),
    ("platform", {"ixx": 0.01, "iyy": 0.01, "izz": 0.05}, "triangle inequality"),
])
def test_a_non_physical_inertia_is_refused_at_load(
    tmp_path: Path, link: str, moments: dict[str, float], rule: str
) -> None:
    robot = up.load("3ups_pu")
    path = tmp_path / "bad_inertia.urdf"
    path.write_text(_with_inertia(robot, link, **moments), encoding="utf-8")  # test fixture
    with pytest.raises(up.ModelFileError, match=rule) as info:
        up.load(path)
    assert link in info.value.reason and info.value.path == str(path)
    code = main(["dynamics", str(path), "--q", "0.66", "10deg", "0"])
    assert code == 1


def test_a_non_physical_inertia_is_refused_by_with_model() -> None:
    robot = up.load("3ups_pu")
    model = robot.model
    jid = model.getJointId("leg1_u2")
    mass = model.inertias[jid].mass  # pin.Inertia() itself refuses; dynamic parameters do not
    model.inertias[jid] = pin.Inertia.FromDynamicParameters(
        np.array([mass, 0, 0, 0, -1e-4, 0, 1e-3, 0, 0, 1e-3]))
    with pytest.raises(up.ModelFileError, match="leg1_housing"):
        robot.with_model(model)


@pytest.mark.parametrize("entry", [6, 4])
def test_a_non_finite_inertia_is_refused_by_with_model_not_a_lapack_error(entry: int) -> None:
    """A NaN inertia entry: LAPACK does not converge on one (entry 6, Iyy: numpy raised its
    LinAlgError out of ``with_model``) and gives finite moments of the other (entry 4, Ixx:
    it was accepted). Both are a ModelFileError naming the body; a body before it that breaks
    a rule is still the one reported.
    """
    robot = up.load("3ups_pu")
    model = robot.model
    jid = model.getJointId("leg2_u2")
    params = np.array(model.inertias[jid].toDynamicParameters())
    params[entry] = np.nan
    model.inertias[jid] = pin.Inertia.FromDynamicParameters(params)
    with pytest.raises(up.ModelFileError,
                       match=r"leg2_housing.*expected a finite mass >= 0 and a finite inertia"):
        robot.with_model(model)
    first = model.getJointId("leg1_u2")
    mass = model.inertias[first].mass
    model.inertias[first] = pin.Inertia.FromDynamicParameters(
        np.array([mass, 0, 0, 0, -1e-4, 0, 1e-3, 0, 0, 1e-3]))
    with pytest.raises(up.ModelFileError, match=r"leg1_housing.*expected every principal moment >= 0"):
        robot.with_model(model)


def test_every_variant_has_physical_inertias() -> None:
    for name in up.VARIANTS:
        up.load(name)  # check_inertias runs in assemble: no error


def test_massless_bodies_make_the_frequencies_an_error() -> None:
    robot = up.load("3ups_pu")
    model = robot.model
    for jid in range(1, model.njoints):
        model.inertias[jid] = pin.Inertia.Zero()
    massless = robot.with_model(model)  # zero masses are physical (virtual links)
    with pytest.raises(up.SingularMassError) as info:
        natural_frequencies(massless, PAPER)
    assert info.value.smallest <= info.value.threshold and info.value.axes == robot.passive_joints
    with pytest.raises(up.SingularMassError):
        frequency_map(massless, [PAPER])  # not a pose error: the model is wrong everywhere


# ------------------------------------------------------------ the maps' size limit


def test_a_map_over_too_many_poses_is_refused_before_any_work() -> None:
    from upspu_pin.errors import SizeLimitError

    robot = up.load("3ups_pu")
    many = np.broadcast_to(PAPER, (20_000_000, 3))  # a view: no memory
    for function, seconds in ((frequency_map, 1e-3), (self_weight_map, 25e-3)):
        with pytest.raises(SizeLimitError) as info:
            function(robot, many)
        assert info.value.count == 20_000_000 and info.value.keyword == "max_poses"
        assert info.value.seconds == pytest.approx(20_000_000 * seconds)
    with pytest.raises(SizeLimitError) as info:
        frequency_map(robot, np.broadcast_to(PAPER, (5, 3)), max_poses=4)
    assert info.value.limit == 4
    assert frequency_map(robot, np.broadcast_to(PAPER, (4, 3)), max_poses=4).valid.all()


def test_a_map_has_its_own_default_limit(monkeypatch: pytest.MonkeyPatch) -> None:
    from upspu_pin.dynamics.maps import MAP_POSES
    from upspu_pin.errors import SizeLimitError

    monkeypatch.delenv("UPSPU_MAX_POSES", raising=False)
    robot = up.load("3ups_pu")
    count = MAP_POSES["self_weight_map"] + 1  # ten minutes' worth: far below a sweep's 10,000,000
    with pytest.raises(SizeLimitError, match="the limit of self_weight_map") as info:
        self_weight_map(robot, np.broadcast_to(PAPER, (count, 3)))
    assert info.value.limit == MAP_POSES["self_weight_map"]
    with pytest.raises(SizeLimitError):
        frequency_map(robot, np.broadcast_to(PAPER, (MAP_POSES["frequency_map"] + 1, 3)))


def test_the_map_limit_follows_the_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    from upspu_pin.errors import SizeLimitError

    robot = up.load("3ups_pu")
    monkeypatch.setenv("UPSPU_MAX_POSES", "2")
    with pytest.raises(SizeLimitError, match="UPSPU_MAX_POSES"):
        self_weight_map(robot, [PAPER, PAPER, PAPER])
    with pytest.raises(up.ParameterError, match="max_poses"):
        frequency_map(robot, [PAPER], max_poses=0)


# ------------------------------------------------------------ the moving mass and the modes' signs


def test_moving_mass_is_every_moving_body_plus_the_payload() -> None:
    for name in ("3ups_pu", "6ups_ppps"):
        robot = up.load(name)
        q = np.array(up.VARIANTS[name].home)
        model = robot.model
        # Pinocchio's own sum, and the URDF's <mass> of every link but the base (fixed to the world)
        total = float(pin.computeTotalMass(model))
        masses = dict(re.findall(r'<link name="([^"]+)">.*?<mass value="([^"]+)"', robot.urdf, re.S))
        base = float(masses.pop("base_link"))
        from_urdf = sum(float(v) for v in masses.values())
        assert total == pytest.approx(from_urdf, rel=1e-12)
        assert gravity_load(robot, q).moving_mass == pytest.approx(from_urdf, rel=1e-12)
        loaded = gravity_load(robot, q, payload_mass=2.5)
        assert loaded.moving_mass == pytest.approx(from_urdf + 2.5, rel=1e-12)
        assert base > 0  # the base really is left out


@pytest.mark.parametrize("name", ["3ups_pu", "4ups_pu", "6ups_ppps"])
@pytest.mark.parametrize("stiffness", ["TSM", "VJM"])
def test_every_mode_has_its_largest_entry_positive(name: str, stiffness: str) -> None:
    negative_before_the_rule = 0
    for seed in range(4):
        robot, q = regular_pose(name, 50 + seed)
        result = natural_frequencies(robot, q, k=2e3, stiffness=stiffness)
        for j in range(robot.n):
            column = result.modes[:, j]
            assert column[np.argmax(np.abs(column))] > 0, (seed, j)
            assert max(result.mode(j).values()) == 1.0
        # the rule did work: eigh's raw modes have negative largest entries somewhere
        mass = up.reduced_mass_matrix(robot, q).M
        raw = np.linalg.eigh(np.linalg.inv(np.linalg.cholesky(mass)) @ result.K
                             @ np.linalg.inv(np.linalg.cholesky(mass)).T)[1]
        negative_before_the_rule += int((raw[np.argmax(np.abs(raw), axis=0), range(robot.n)] < 0).sum())
        np.testing.assert_allclose(result.modes.T @ mass @ result.modes, np.eye(robot.n), atol=1e-9)
    assert negative_before_the_rule > 0


# ------------------------------------------------------------ the CLI

CLI_POSE = ["--q", "z=0.66", "theta2=10deg"]


def test_cli_json_is_the_api(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["dynamics", "3ups_pu", *CLI_POSE, "--k", "1000", "--payload", "2",
                 "--payload-com", "0", "0", "0.05", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    robot = up.load("3ups_pu")
    freq = natural_frequencies(robot, PAPER, k=1000.0)
    weight = self_weight_deflection(robot, PAPER, k=1000.0, payload_mass=2.0, payload_com=(0, 0, 0.05))
    np.testing.assert_allclose(out["q"], PAPER, rtol=0, atol=1e-15)
    assert out["frequencies"]["frequencies_hz"] == freq.frequencies.tolist()
    assert out["frequencies"]["modes"] == freq.modes.tolist()
    assert out["self_weight"]["deflection"] == weight.linear_deflection.tolist()
    assert out["self_weight"]["linear_error"] == weight.linear_error.tolist()
    assert out["self_weight"]["moving_mass_kg"] == pytest.approx(weight.load.moving_mass)
    assert out["self_weight"]["nonlinear"] is False and out["payload_kg"] == 2.0


def test_cli_text_shows_the_json_content(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["dynamics", "3ups_pu", *CLI_POSE, "--nonlinear", "--stiffness", "vjm"]
    assert main([*argv, "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert out["self_weight"]["nonlinear"] is True and out["frequencies"]["stiffness"] == "VJM"
    assert out["self_weight"]["deflection"] == out["self_weight"]["exact_deflection"]
    for key in ("frequencies.frequencies_hz:", "frequencies.modes:", "self_weight.linear_error:",
                "self_weight.exact_deflection:", "self_weight.moving_mass_kg:", "units.frequencies: Hz"):
        assert key in text
    line = text.splitlines()[text.splitlines().index("frequencies.frequencies_hz:") + 2]
    assert [float(v) for v in line.split()] == pytest.approx(out["frequencies"]["frequencies_hz"], rel=1e-5)
    assert "mode1" in text and "passive_rx" in text


def test_cli_parts(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["dynamics", "3ups_pu", *CLI_POSE, "--parts", "frequencies", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert "frequencies" in out and "self_weight" not in out
    # k = 100: the weights are too much, but the frequencies alone are fine
    assert main(["dynamics", "3ups_pu", *CLI_POSE, "--k", "100", "--parts", "frequencies"]) == 0


@pytest.mark.parametrize(("argv", "code", "message"), [
    (["--k", "100"], 1, "the load cannot be carried"),
    (["--payload", "-1"], 2, "payload_mass"),
    (["--parts", "modes"], 2, "unknown part 'modes'"),
    (["--stiffness", "ksm"], 2, "invalid choice"),
    (["--k", "0"], 2, "parameter k="),
])
def test_cli_errors_are_one_line(capsys: pytest.CaptureFixture[str], argv: list[str], code: int,
                                 message: str) -> None:
    assert main(["dynamics", "3ups_pu", *CLI_POSE, *argv]) == code
    captured = capsys.readouterr()
    assert captured.out == "" and len(captured.err.splitlines()) == 1 and message in captured.err
    assert "Traceback" not in captured.err


def test_the_exact_self_weight_is_thread_safe() -> None:
    from concurrent.futures import ThreadPoolExecutor

    robot = up.load("3ups_pu")
    poses = PAPER + np.random.default_rng(60).uniform(-0.05, 0.05, (8, 3))
    serial = [self_weight_deflection(robot, q, k=2e3, nonlinear=True).deflection for q in poses]
    with ThreadPoolExecutor(4) as pool:
        parallel = list(pool.map(lambda q: self_weight_deflection(robot, q, k=2e3, nonlinear=True).deflection,
                                 poses))
    for a, b in zip(serial, parallel):
        np.testing.assert_array_equal(a, b)


def test_a_pose_within_a_difference_step_of_a_limit_is_solved() -> None:
    robot = up.load("3ups_pu")
    q = np.array([0.66, robot.passive.upper[1] - 5e-7, 0.0])  # dQ/dq's step (1e-6) crosses the limit
    # the payload turns the platform back from the limit, so the weights can be carried
    load = {"k": 1e5, "payload_mass": 5.0, "payload_com": (0, 0.1, 0), "nonlinear": True}
    result = self_weight_deflection(robot, q, **load)  # type: ignore[arg-type]
    assert result.deflection[1] < -1e-3 and result.q_loaded[1] < robot.passive.upper[1]
    inside = self_weight_deflection(robot, q - [0, 1e-4, 0], **load)  # type: ignore[arg-type]
    np.testing.assert_allclose(result.deflection, inside.deflection, rtol=1e-2)
