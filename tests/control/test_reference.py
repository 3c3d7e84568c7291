"""Tests of control.reference: path derivatives, phases, validation and the reference kernels."""

from __future__ import annotations

import math

import numpy as np
import pytest

from odin_sim.control.kinematics import jacobian_inv
from odin_sim.control.reference import (
    PAPER_FINISH_M,
    PAPER_INITIAL_M,
    PAPER_START_TRACKING_M,
    HelixPath,
    PaperPath,
    PointPath,
    minimum_jerk,
    point_reference_velocity,
    point_reference_velocity_into,
    pose_error,
)

RNG = np.random.default_rng(7)

PATHS = {
    "point": PointPath(position_m=(1.0, -2.0, 3.0)),
    "paper_step": PaperPath.from_paper("step", approach_duration_s=20.0, line_duration_s=60.0),
    "paper_smooth": PaperPath.from_paper("smooth", approach_duration_s=20.0, line_duration_s=60.0),
    "helix": HelixPath(
        center_m=(1.0, 2.0, -3.0),
        radius_m=1.5,
        rise_per_turn_m=0.5,
        period_s=30.0,
        ramp_duration_s=12.0,
        phase0_rad=0.4,
    ),
    "helix_cw": HelixPath(
        center_m=(0.0, 0.0, 0.0),
        radius_m=2.0,
        rise_per_turn_m=-1.0,
        period_s=20.0,
        counterclockwise=False,
    ),
}


def _cross_z(a: np.ndarray, b: np.ndarray) -> float:
    """z component of the cross product of two horizontal vectors."""
    return float(a[0] * b[1] - a[1] * b[0])


def _central_difference(f_of_t, t: np.ndarray, h: float) -> np.ndarray:
    return (f_of_t(t + h) - f_of_t(t - h)) / (2 * h)


@pytest.mark.parametrize("name", sorted(PATHS))
def test_derivatives_match_finite_differences(name: str) -> None:
    path = PATHS[name]
    t = np.linspace(-5.0, 100.0, 2001)
    h = 1e-4
    p, v, a = path.sample(t)
    assert p.shape == v.shape == a.shape == (t.size, 3)
    v_fd = _central_difference(lambda s: path.sample(s)[0], t, h)
    a_fd = _central_difference(lambda s: path.sample(s)[1], t, h)
    np.testing.assert_allclose(v, v_fd, atol=1e-6)
    np.testing.assert_allclose(a, a_fd, atol=1e-6)


@pytest.mark.parametrize("name", sorted(PATHS))
def test_continuity(name: str) -> None:
    """No jumps in p, v or a anywhere on a fine grid (the step approach excepted at t=0)."""
    path = PATHS[name]
    dt = 1e-3
    t = np.arange(0.0, 100.0, dt)
    p, v, a = path.sample(t)
    for x, bound in ((p, 1e-2), (v, 1e-3), (a, 1e-3)):
        assert np.abs(np.diff(x, axis=0)).max() < bound


def test_point_path_is_constant() -> None:
    p, v, a = PATHS["point"].sample(np.array([0.0, 3.0, 1e4]))
    np.testing.assert_array_equal(p, [[1.0, -2.0, 3.0]] * 3)
    np.testing.assert_array_equal(v, 0.0)
    np.testing.assert_array_equal(a, 0.0)
    p1, _, _ = PATHS["point"].sample(2.0)  # a scalar time gives one row
    assert p1.shape == (1, 3)


@pytest.mark.parametrize("approach", ["step", "smooth"])
def test_paper_path_endpoints_and_phases(approach: str) -> None:
    path = PaperPath.from_paper(approach, approach_duration_s=20.0, line_duration_s=60.0)
    assert path.tracking_start_s == 20.0
    assert path.end_s == 80.0
    start, finish = np.array(PAPER_START_TRACKING_M), np.array(PAPER_FINISH_M)
    t = np.array([0.0, 10.0, 20.0, 50.0, 80.0, 200.0])
    p, v, a = path.sample(t)
    first = PAPER_INITIAL_M if approach == "smooth" else PAPER_START_TRACKING_M
    np.testing.assert_allclose(p[0], first, atol=1e-15)
    np.testing.assert_allclose(p[2], start, atol=1e-15)
    np.testing.assert_allclose(p[3], 0.5 * (start + finish), atol=1e-12)  # symmetric profile
    np.testing.assert_allclose(p[4], finish, atol=1e-12)
    np.testing.assert_allclose(p[5], finish, atol=1e-15)
    for i in (0, 2, 4, 5):
        np.testing.assert_allclose(v[i], 0.0, atol=1e-15)
        np.testing.assert_allclose(a[i], 0.0, atol=1e-12)
    if approach == "step":
        np.testing.assert_allclose(p[1], start, atol=0)
        np.testing.assert_array_equal(v[1], 0.0)
    else:
        assert np.linalg.norm(v[1]) > 0.0
    # The line phase stays on the segment and peaks at 1.875 L / T in the middle.
    tl = np.linspace(20.0, 80.0, 601)
    pl, vl, _ = path.sample(tl)
    d = (finish - start) / np.linalg.norm(finish - start)
    off = (pl - start) - ((pl - start) @ d)[:, None] * d
    assert np.abs(off).max() < 1e-12
    speed = np.linalg.norm(vl, axis=1)
    assert speed.max() == pytest.approx(1.875 * np.linalg.norm(finish - start) / 60.0, rel=1e-9)


def test_minimum_jerk_closed_form() -> None:
    s, sd, sdd = minimum_jerk(np.array([-1.0, 0.0, 1.0, 2.0, 3.0]), 2.0)
    np.testing.assert_allclose(s, [0.0, 0.0, 0.5, 1.0, 1.0])
    np.testing.assert_allclose(sd, [0.0, 0.0, 1.875 / 2.0, 0.0, 0.0])
    np.testing.assert_allclose(sdd, [0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-15)


def test_helix_geometry_and_smooth_start() -> None:
    path = PATHS["helix"]
    assert isinstance(path, HelixPath)
    c = np.asarray(path.center_m)
    p0, v0, a0 = path.sample(np.array([-1.0, 0.0]))
    np.testing.assert_allclose(p0[0], p0[1], atol=0)
    np.testing.assert_allclose(p0[1], c + 1.5 * np.array([math.cos(0.4), math.sin(0.4), 0.0]))
    np.testing.assert_array_equal(v0, 0.0)
    np.testing.assert_allclose(a0, 0.0, atol=1e-15)
    t = np.linspace(0.0, 200.0, 501)
    p, v, _ = path.sample(t)
    np.testing.assert_allclose(np.linalg.norm(p[:, :2] - c[:2], axis=1), 1.5, atol=1e-12)
    # After the ramp: constant speed r Ω horizontally, rise per turn per period.
    p1, v1, a1 = path.sample(np.array([50.0, 80.0]))
    omega = 2 * math.pi / 30.0
    np.testing.assert_allclose(np.linalg.norm(v1[:, :2], axis=1), 1.5 * omega, rtol=1e-12)
    assert p1[1, 2] - p1[0, 2] == pytest.approx(0.5, rel=1e-12)
    np.testing.assert_allclose(p1[1, :2], p1[0, :2], atol=1e-12)  # a full turn later
    np.testing.assert_allclose(np.linalg.norm(a1[:, :2], axis=1), 1.5 * omega**2, rtol=1e-12)
    assert _cross_z(p[100] - c, v[100]) > 0  # counterclockwise seen from above
    cw = PATHS["helix_cw"]
    pc, vc, _ = cw.sample(np.array([30.0]))
    assert _cross_z(pc[0], vc[0]) < 0
    assert vc[0, 2] < 0  # descending


@pytest.mark.parametrize(
    ("factory", "field"),
    [
        (lambda: PointPath(position_m=(1.0, 2.0)), "position_m"),
        (lambda: PointPath(position_m=(1.0, np.nan, 0.0)), "position_m"),
        (
            lambda: PaperPath((0, 0, 0), (1, 1, 1), (2, 2, 2), "step", 0.0, 10.0),
            "approach_duration_s",
        ),
        (lambda: PaperPath((0, 0, 0), (1, 1, 1), (2, 2, 2), "step", 5.0, -1.0), "line_duration_s"),
        (
            lambda: PaperPath((0, 0, 0), (1, 1, 1), (2, 2, 2), "step", math.nan, 1.0),
            "approach_duration_s",
        ),
        (lambda: PaperPath((0, 0, 0), (1, 1, 1), (2, 2, 2), "jump", 5.0, 1.0), "approach"),
        (
            lambda: PaperPath((0, 0, 0), (1, 1, math.inf), (2, 2, 2), "step", 5.0, 1.0),
            "start_tracking_m",
        ),
        (lambda: PaperPath(np.zeros((3, 1)), (1, 1, 1), (2, 2, 2), "step", 5.0, 1.0), "initial_m"),
        (lambda: HelixPath((0, 0, 0), 0.0, 1.0, 10.0), "radius_m"),
        (lambda: HelixPath((0, 0, 0), 1.0, 1.0, -10.0), "period_s"),
        (lambda: HelixPath((0, 0, 0), 1.0, math.nan, 10.0), "rise_per_turn_m"),
        (lambda: HelixPath((0, 0, 0), 1.0, 1.0, 10.0, ramp_duration_s=0.0), "ramp_duration_s"),
    ],
)
def test_validation_names_the_field(factory, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        factory()


def test_sample_rejects_bad_time_grids() -> None:
    path = PATHS["paper_smooth"]
    with pytest.raises(ValueError, match="1-D"):
        path.sample(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="finite"):
        path.sample(np.array([0.0, np.nan]))


def test_paths_are_frozen() -> None:
    with pytest.raises(AttributeError):
        PATHS["helix"].radius_m = 3.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        PATHS["point"].position_m[0] = 5.0  # read-only array


def test_pose_error_wraps_angles() -> None:
    eta = np.array([1.0, 2.0, 3.0, 0.0, 0.0, math.pi - 0.1])
    eta_d = np.array([0.5, 2.0, 4.0, 0.0, 0.0, -math.pi + 0.1])
    np.testing.assert_allclose(pose_error(eta, eta_d), [0.5, 0.0, -1.0, 0.0, 0.0, -0.2], atol=1e-12)


def test_point_reference_velocity_closed_form() -> None:
    for _ in range(10):
        eta = np.concatenate([RNG.normal(size=3), RNG.uniform(-1.0, 1.0, 3)])
        eta_d = np.concatenate([RNG.normal(size=3), RNG.uniform(-1.0, 1.0, 3)])
        eta_d_dot = RNG.normal(size=6)
        lam = 0.7
        expected = jacobian_inv(eta) @ (eta_d_dot - lam * (eta - eta_d))
        np.testing.assert_allclose(
            point_reference_velocity(eta, eta_d, eta_d_dot, lam), expected, atol=1e-12
        )
        work, out = np.empty((6, 6)), np.empty(6)
        point_reference_velocity_into(eta, eta_d, eta_d_dot, lam, work, out)
        np.testing.assert_allclose(out, expected, atol=1e-12)
        np.testing.assert_allclose(work, jacobian_inv(eta), atol=0)
    # On the reference, nu_r is the body-frame image of the desired rate.
    eta = np.array([0.0, 0.0, 0.0, 0.0, 0.0, math.pi / 2])
    nu_r = point_reference_velocity(eta, eta, np.array([1.0, 0, 0, 0, 0, 0]), 1.0)
    np.testing.assert_allclose(nu_r, [0.0, -1.0, 0, 0, 0, 0], atol=1e-15)  # world x = body -y
    # A wrapped yaw error of -0.2 rad asks for +0.2 rad/s of yaw rate at lambda = 1.
    eta = np.array([0, 0, 0, 0, 0, math.pi - 0.1])
    eta_d = np.array([0, 0, 0, 0, 0, -math.pi + 0.1])
    nu_r = point_reference_velocity(eta, eta_d, np.zeros(6), 1.0)
    np.testing.assert_allclose(nu_r, [0, 0, 0, 0, 0, 0.2], atol=1e-12)


def test_point_reference_velocity_singularity_raises() -> None:
    eta = np.array([0, 0, 0, 0, math.pi / 2, 0])
    with pytest.raises(ValueError, match="singularity"):
        point_reference_velocity(eta, np.zeros(6), np.zeros(6), 1.0)


def test_kernels_compose_inside_njit() -> None:
    """The kernels are callable from another njit loop, errors included."""
    from numba import njit

    from odin_sim.control.kinematics import jacobian_inv_dot_into
    from odin_sim.control.regions import SphereRegion, region_terms_into

    @njit
    def loop(etas, kinds, params, kp):
        work, nu_r, de, H, jd = (
            np.empty((6, 6)),
            np.empty(6),
            np.empty(3),
            np.empty((3, 3)),
            np.empty((6, 6)),
        )
        total = 0.0
        zero = np.zeros(6)
        for k in range(etas.shape[0]):
            point_reference_velocity_into(etas[k], zero, zero, 1.0, work, nu_r)
            jacobian_inv_dot_into(etas[k], nu_r, jd)
            total += region_terms_into(etas[k, 0:3], kinds, params, kp, de, H) + nu_r[0]
        return total

    kinds, params, kp = SphereRegion(radius_m=0.2).arrays()
    etas = np.zeros((3, 6))
    etas[:, 0] = [0.0, 0.5, 1.0]
    expected = sum(
        SphereRegion(radius_m=0.2).potential(e[0:3])
        + point_reference_velocity(e, np.zeros(6), np.zeros(6), 1.0)[0]
        for e in etas
    )
    assert loop(etas, kinds, params, kp) == pytest.approx(expected, rel=1e-12)
    etas[1, 4] = math.pi / 2
    with pytest.raises(ValueError, match="singularity"):
        loop(etas, kinds, params, kp)
