"""The compliance-ellipsoid geometry (pure numpy: no server, no browser)."""

from __future__ import annotations

import numpy as np
import pytest

import upspu_pin as up
from upspu_pin.viewer import ellipsoids as el

PAPER_Q = (0.66, np.radians(10), 0.0)


def random_psd(rng: np.random.Generator, rank: int = 3) -> np.ndarray:
    A = rng.normal(size=(3, rank))
    return A @ A.T * rng.uniform(1e-4, 1.0)


@pytest.mark.parametrize("seed", range(5))
def test_radii_and_axes_follow_the_definition(seed: int) -> None:
    rng = np.random.default_rng(seed)
    C = random_psd(rng)
    scale = float(rng.uniform(0.1, 10.0))
    center = rng.normal(size=3)
    e = el.ellipsoid_from_block(C, model="kcm", kind="translational", center=center, scale=scale,
                                min_radius=1e-6)
    lam = np.linalg.eigvalsh(C)[::-1]
    np.testing.assert_allclose(e.eigenvalues, lam, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(e.radii, np.maximum(scale * lam, 1e-6), rtol=1e-10)
    R = e.axes
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    for i in range(3):  # columns are eigenvectors, in eigenvalue order
        np.testing.assert_allclose(C @ R[:, i], lam[i] * R[:, i], atol=1e-12)
    M = e.transform()
    np.testing.assert_allclose(M[:3, 3], center)
    np.testing.assert_allclose(np.linalg.norm(M[:3, :3], axis=0), e.radii, rtol=1e-12)
    # The unit sphere maps onto {x : (x-P)^T (R diag(r)^-2 R^T) (x-P) = 1}.
    u = rng.normal(size=(3, 50))
    u /= np.linalg.norm(u, axis=0)
    x = M[:3, :3] @ u
    Q = R @ np.diag(e.radii ** -2) @ R.T
    np.testing.assert_allclose(np.einsum("in,ij,jn->n", x, Q, x), 1.0, rtol=1e-9)
    np.testing.assert_allclose(e.pose()[:3, :3], R)


@pytest.mark.parametrize(("rank", "shape"), [(3, "ellipsoid"), (2, "disc"), (1, "needle")])
def test_degenerate_axes_are_thin_not_hidden(rank: int, shape: str) -> None:
    rng = np.random.default_rng(rank)
    C = random_psd(rng, rank)
    e = el.ellipsoid_from_block(C, model="dsm", kind="rotational", center=np.zeros(3), scale=1.0,
                                min_radius=0.004)
    assert e.shape == shape
    assert e.degenerate == tuple(i >= rank for i in range(3))
    assert np.all(e.radii >= 0.004)
    np.testing.assert_allclose(e.radii[rank:], 0.004)
    assert np.all(e.eigenvalues[rank:] == 0.0)


def test_zero_block_is_a_point() -> None:
    e = el.ellipsoid_from_block(np.zeros((3, 3)), model="tsm", kind="translational",
                                center=np.zeros(3), scale=5.0, min_radius=0.01)
    assert e.shape == "point"
    np.testing.assert_allclose(e.radii, 0.01)


def test_previous_axes_fix_the_signs() -> None:
    rng = np.random.default_rng(7)
    C = random_psd(rng)
    first = el.ellipsoid_from_block(C, model="kcm", kind="translational", center=np.zeros(3), scale=1.0)
    flipped = -first.axes
    second = el.ellipsoid_from_block(C, model="kcm", kind="translational", center=np.zeros(3),
                                     scale=1.0, previous=flipped)
    dots = np.einsum("ij,ij->j", second.axes, flipped)
    assert np.all(dots[:2] > 0.99)  # the third may flip back to keep det = +1
    assert np.linalg.det(second.axes) == pytest.approx(1.0)


@pytest.mark.parametrize("bad", [np.ones((2, 2)), np.array([[1.0, 2, 0], [0, 1, 0], [0, 0, 1]]),
                                 np.full((3, 3), np.nan)])
def test_bad_blocks_are_refused(bad: np.ndarray) -> None:
    with pytest.raises(up.ParameterError):
        el.ellipsoid_from_block(bad, model="kcm", kind="rotational", center=np.zeros(3), scale=1.0)


def test_resolve_scale() -> None:
    rng = np.random.default_rng(3)
    Cs = [np.block([[random_psd(rng), np.zeros((3, 3))], [np.zeros((3, 3)), random_psd(rng)]])
          for _ in range(3)]
    auto = el.resolve_scale(None, Cs, size=0.25)
    for kind, rows in el.KINDS.items():
        largest = max(np.linalg.eigvalsh(C[rows, rows])[-1] for C in Cs)
        assert auto[kind] * largest == pytest.approx(0.25)
    assert el.resolve_scale(2.0, Cs) == {"translational": 2.0, "rotational": 2.0}
    assert el.resolve_scale((2.0, 3.0), Cs) == {"translational": 2.0, "rotational": 3.0}
    for bad in (0.0, -1.0, float("nan"), (1.0, 2.0, 3.0)):
        with pytest.raises(up.ParameterError):
            el.resolve_scale(bad, Cs)  # type: ignore[arg-type]


def test_unknown_model() -> None:
    with pytest.raises(up.UnknownNameError, match="tsm, kcm, dsm"):
        el.check_models(("kcm", "xyz"))
    assert el.check_models(("KCM", "kcm", "dsm")) == ("kcm", "dsm")


@pytest.mark.parametrize("name", tuple(up.VARIANTS))
def test_cartesian_compliances_identities(robots: dict[str, up.Robot], name: str) -> None:
    robot = robots[name]
    q = up.VARIANTS[name].home
    comp = el.cartesian_compliances(robot, q, models=("tsm", "kcm", "dsm"), k=1000.0, c=1e-3)
    sm = up.stiffness_models(robot, q)
    for C in comp.values():
        assert C.shape == (6, 6)
        np.testing.assert_allclose(C, C.T, atol=1e-15)
        assert np.linalg.eigvalsh(C)[0] > -1e-12
        assert np.linalg.matrix_rank(C, tol=1e-9 * np.abs(C).max()) == robot.n
    np.testing.assert_allclose(comp["kcm"], comp["tsm"], rtol=1e-9, atol=1e-15)  # k = 1/c
    np.testing.assert_allclose(comp["dsm"], comp["tsm"] * float(sm.sigma @ sm.sigma), rtol=1e-9, atol=1e-15)


def test_paper_pose_needle_and_disc(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    ells = el.compliance_ellipsoids(robot, PAPER_Q, models=("kcm", "dsm"))
    assert [(e.model, e.kind) for e in ells] == [
        ("kcm", "translational"), ("kcm", "rotational"), ("dsm", "translational"), ("dsm", "rotational")]
    P = up.inverse_kinematics(robot, PAPER_Q)
    for e in ells:
        np.testing.assert_allclose(e.center, [0.0, 0.0, P.q_passive[0]], atol=1e-12)
        # A PU passive leg: the platform centre only moves along z, and cannot turn
        # about the normal of the U's two axes.
        assert e.shape == ("needle" if e.kind == "translational" else "disc")
    needle = ells[0].axes[:, 0]
    assert abs(needle[2]) == pytest.approx(1.0)
    u_axes = up.platform_jacobian(robot, PAPER_Q).Js[3:, 1:]
    normal = np.cross(u_axes[:, 0], u_axes[:, 1])
    assert abs(ells[1].axes[:, 2] @ normal / np.linalg.norm(normal)) == pytest.approx(1.0)
    # One scale per kind over both models: the largest semi-axis is AUTO_SIZE.
    for kind in ("translational", "rotational"):
        assert max(e.radii.max() for e in ells if e.kind == kind) == pytest.approx(el.AUTO_SIZE)
    assert ells[0].scale == ells[2].scale


def test_scale_is_linear(robots: dict[str, up.Robot]) -> None:
    robot = robots["4ups_ps"]
    q = up.VARIANTS["4ups_ps"].home
    a = el.compliance_ellipsoids(robot, q, models=("tsm",), scale=(100.0, 1.0), min_radius=0.0)
    b = el.compliance_ellipsoids(robot, q, models=("tsm",), scale=(200.0, 3.0), min_radius=0.0)
    np.testing.assert_allclose(b[0].radii, 2 * a[0].radii)
    np.testing.assert_allclose(b[1].radii, 3 * a[1].radii)


def test_refused_poses_raise_core_errors(robots: dict[str, up.Robot]) -> None:
    robot = robots["3ups_pu"]
    with pytest.raises(up.JointLimitError):
        el.compliance_ellipsoids(robot, (2.0, 0.0, 0.0))
    with pytest.raises(up.ConfigurationError):
        el.compliance_ellipsoids(robot, (0.66, 0.0))


@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -1.0])
def test_min_radius_must_be_a_finite_radius(bad: float, robots: dict[str, up.Robot]) -> None:
    with pytest.raises(up.ParameterError):
        el.compliance_ellipsoids(robots["3ups_pu"], up.VARIANTS["3ups_pu"].home, min_radius=bad)
