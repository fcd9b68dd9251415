"""KSM: full rank, the limit KCM, and agreement with the nonlinear statics at small loads."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import upspu_pin as up
from conftest import VARIANT_NAMES, regular_pose
from upspu_pin.statics import PassiveLegStiffness, loaded_equilibrium
from upspu_pin.stiffness.ksm import kinetostatic_stiffness, ksm_compliance

# Five evenly spaced legs on a PPPU leg have a soft lateral-tilt mode (about
# 5e-3 N/m at the home pose, against 1e4 in torsion) whose linearisation holds
# only for deflections below about 1e-12; paired points, as for the PS and
# PPPS variants, make the small-load comparison meaningful at 1e-6.
_PAIRED = {"base_stagger": -40.0, "platform_stagger": 40.0}


def _robot_and_pose(name: str, seed: int, *, paired: bool = False) -> tuple[up.Robot, np.ndarray]:
    pair = paired and up.VARIANTS[name].params.m >= 5
    return regular_pose(name, seed, params=_PAIRED if pair else None)


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_ksm_is_full_rank_symmetric_positive_definite(name: str) -> None:
    robot, q = _robot_and_pose(name, 10)
    ksm = kinetostatic_stiffness(robot, q)
    assert ksm.K.shape == ksm.C.shape == (6, 6)
    np.testing.assert_allclose(ksm.K, ksm.K.T, atol=1e-9)
    assert np.linalg.eigvalsh(ksm.K)[0] > 0
    np.testing.assert_allclose(ksm.K @ ksm.C, np.eye(6), atol=1e-8)
    assert np.linalg.matrix_rank(ksm.K_passive, tol=1e-6) == 6 - robot.n
    np.testing.assert_allclose(ksm_compliance(robot, q), ksm.C)
    assert ksm.axes == up.TWIST_AXES


def test_pu_compliant_directions_are_lateral_and_torsion() -> None:
    ksm = kinetostatic_stiffness(up.load("3ups_pu"), up.VARIANTS["3ups_pu"].home)
    assert ksm.virtual_coordinates == ("virtual_px", "virtual_py", "virtual_rz")


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_ksm_tends_to_kcm_as_one_over_the_passive_stiffness(name: str) -> None:
    robot, q = _robot_and_pose(name, 11)
    kcm = up.kinetostatic_compliance(robot, q, c=1e-3).C
    errors = []
    for scale in (1.0, 10.0, 100.0):
        passive = PassiveLegStiffness(lateral=1e6 * scale, torsion=1e4 * scale)
        C = kinetostatic_stiffness(robot, q, k=1000.0, passive=passive).C
        errors.append(float(np.abs(C - kcm).max() / np.abs(kcm).max()))
    if robot.n == 6:  # nothing is constrained: KSM is KCM
        assert max(errors) < 1e-10
        return
    assert errors[2] < 1e-3
    for coarse, fine in itertools.pairwise(errors):
        assert fine == pytest.approx(coarse / 10, rel=0.05)  # error proportional to 1/k_p


@pytest.mark.parametrize("name", VARIANT_NAMES)
def test_small_load_statics_agree_with_ksm(name: str) -> None:
    robot, q = _robot_and_pose(name, 12, paired=True)
    passive = PassiveLegStiffness()
    ksm = kinetostatic_stiffness(robot, q, passive=passive)
    rng = np.random.default_rng(13)
    wrench = rng.standard_normal(6)
    wrench *= 1e-8 / np.linalg.norm(ksm.C @ wrench)  # a random wrench that deflects by 1e-8
    eq = loaded_equilibrium(robot, q, force=wrench[:3], moment=wrench[3:], passive=passive)
    linear = ksm.C @ wrench
    assert np.linalg.norm(eq.deflection - linear) <= 1e-6 * np.linalg.norm(linear)
    # and the tangent at (almost) zero load is the KSM itself
    Js = eq.C_tangent_cartesian
    np.testing.assert_allclose(Js, ksm.C, rtol=1e-5, atol=1e-6 * np.abs(ksm.C).max())


def test_extra_model_payload_for_the_stiffness_cli() -> None:
    import argparse
    import json

    from upspu_pin.cli._extra_models import add_extra_model_options, extra_model_payload

    parser = argparse.ArgumentParser()
    parser.add_argument("--k", type=float, default=1000.0)
    add_extra_model_options(parser)
    args = parser.parse_args(["--models", "ksm,cct,vjm", "--force", "0", "0", "-50",
                              "--passive-stiffness", "lateral=2e6", "torsion=3e4",
                              "--link", "E=70e9", "d=0.02"])
    robot = up.load("4ups_pu")
    payload = json.loads(json.dumps(extra_model_payload(robot, up.VARIANTS["4ups_pu"].home, args, k=args.k)))
    assert set(payload) == {"ksm", "cct", "vjm"}
    assert np.asarray(payload["ksm"]["C"]).shape == (6, 6)
    assert payload["ksm"]["passive_stiffness"] == {"lateral": 2e6, "torsion": 3e4}
    assert np.asarray(payload["cct"]["K"]).shape == (3, 3)
    assert payload["cct"]["wrench"] == [0, 0, -50, 0, 0, 0]
    assert payload["vjm"]["links"]["E"] == 70e9 and payload["vjm"]["links"]["diameter"] == 0.02
    for entry in payload.values():
        assert "axes" in entry
    bad = parser.parse_args(["--models", "ksm,fem"])
    with pytest.raises(up.UnknownNameError):
        extra_model_payload(robot, up.VARIANTS["4ups_pu"].home, bad, k=bad.k)


def test_ksm_with_stiffnesses_too_far_apart_for_double_precision() -> None:
    robot = up.load("3ups_pu")
    with pytest.raises(up.ParameterError) as info:
        up.kinetostatic_stiffness(robot, up.VARIANTS["3ups_pu"].home, k=1e100)
    assert info.value.name == "k"


def test_near_a_singularity_the_ksm_blames_the_pose_not_k() -> None:
    robot = up.load("4ups_ps")
    rng = np.random.default_rng(1)
    for _ in range(4000):  # the first regular pose with cond(J) > 1e5 (about 2.5e5)
        q = rng.uniform(robot.geometry.lower, robot.geometry.upper)
        try:
            models = up.stiffness_models(robot, q)
        except up.UpspuError:
            continue
        if models.condition > 1e5:
            break
    else:
        raise AssertionError("no ill-conditioned regular pose found")
    with pytest.raises(up.PrecisionError) as info:
        up.kinetostatic_stiffness(robot, q)
    assert info.value.condition == pytest.approx(models.condition, rel=1e-6)
    assert "k=" not in str(info.value) and "near a singularity" in str(info.value)
