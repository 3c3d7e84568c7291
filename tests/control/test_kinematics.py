"""Tests of control.kinematics against closed forms, SciPy, MuJoCo and finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from odin_sim.control.kinematics import (
    COS_PITCH_MIN,
    PITCH_LIMIT_RAD,
    euler_from_quat_wxyz,
    euler_rate_matrix,
    euler_rate_matrix_inv,
    jacobian,
    jacobian_into,
    jacobian_inv,
    jacobian_inv_dot,
    jacobian_inv_dot_into,
    jacobian_inv_into,
    quat_wxyz_from_euler,
    rotation_matrix,
    wrap_angle,
)

RNG = np.random.default_rng(20240611)


def random_eulers(n: int) -> np.ndarray:
    """n random (phi, theta, psi) well away from the pitch singularity."""
    return np.column_stack(
        [
            RNG.uniform(-math.pi, math.pi, n),
            RNG.uniform(-1.4, 1.4, n),
            RNG.uniform(-math.pi, math.pi, n),
        ]
    )


def random_eta() -> np.ndarray:
    return np.concatenate([RNG.normal(size=3), random_eulers(1)[0]])


def test_rotation_is_proper_orthogonal_and_matches_scipy_zyx() -> None:
    for phi, theta, psi in random_eulers(20):
        R = rotation_matrix(phi, theta, psi)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
        assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        # Intrinsic Z-Y'-X'' = Rz(psi) Ry(theta) Rx(phi)
        R_ref = Rotation.from_euler("ZYX", [psi, theta, phi]).as_matrix()
        np.testing.assert_allclose(R, R_ref, atol=1e-14)


def test_known_rotations() -> None:
    h = math.pi / 2
    # yaw +90°: body x (forward) points along world y
    np.testing.assert_allclose(rotation_matrix(0.0, 0.0, h) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    # roll +90°: body y (left) points along world z (up)
    np.testing.assert_allclose(rotation_matrix(h, 0.0, 0.0) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    # pitch +30° (about y, z up): nose goes down, body x -> [cos, 0, -sin]
    a = math.radians(30.0)
    np.testing.assert_allclose(
        rotation_matrix(0.0, a, 0.0) @ [1, 0, 0], [math.cos(a), 0, -math.sin(a)], atol=1e-15
    )
    np.testing.assert_array_equal(rotation_matrix(0.0, 0.0, 0.0), np.eye(3))


def test_jacobian_times_inverse_is_identity_and_block_structure() -> None:
    for _ in range(20):
        eta = random_eta()
        J = jacobian(eta)
        Ji = jacobian_inv(eta)
        np.testing.assert_allclose(J @ Ji, np.eye(6), atol=1e-12)
        np.testing.assert_allclose(Ji @ J, np.eye(6), atol=1e-12)
        np.testing.assert_array_equal(J[0:3, 3:6], 0.0)
        np.testing.assert_array_equal(J[3:6, 0:3], 0.0)
        np.testing.assert_allclose(J[0:3, 0:3], rotation_matrix(*eta[3:6]), atol=0)
        np.testing.assert_allclose(Ji[0:3, 0:3], J[0:3, 0:3].T, atol=0)
        np.testing.assert_allclose(
            euler_rate_matrix(eta[3], eta[4]) @ euler_rate_matrix_inv(eta[3], eta[4]),
            np.eye(3),
            atol=1e-12,
        )


def test_into_variants_fill_caller_arrays() -> None:
    """The ``*_into`` kernels write the caller's array, with values checked independently:
    J's rotation block against SciPy, J⁻¹ against J, dJ⁻¹/dt against a central difference."""
    eta = random_eta()
    eta_dot = RNG.normal(size=6)
    out = np.full((6, 6), np.nan)
    assert jacobian_into(eta, out) is out
    expected_R = Rotation.from_euler("ZYX", eta[[5, 4, 3]]).as_matrix()
    np.testing.assert_allclose(out[:3, :3], expected_R, atol=1e-14)
    J = out.copy()
    out[:] = np.nan
    jacobian_inv_into(eta, out)
    np.testing.assert_allclose(out @ J, np.eye(6), atol=1e-12)
    out[:] = np.nan
    jacobian_inv_dot_into(eta, eta_dot, out)
    h = 1e-6
    central = (jacobian_inv(eta + h * eta_dot) - jacobian_inv(eta - h * eta_dot)) / (2 * h)
    np.testing.assert_allclose(out, central, atol=1e-7)


def test_euler_rate_matrix_matches_rotation_integration() -> None:
    """Rotating the body at constant body rate ω, the Euler angles change at T ω."""
    h = 1e-6
    for phi, theta, psi in random_eulers(20):
        omega = RNG.normal(size=3)
        r0 = Rotation.from_euler("ZYX", [psi, theta, phi])
        # Body-frame angular velocity: R(t) = R0 exp(S(ω) t), i.e. right-multiplied.
        plus = (r0 * Rotation.from_rotvec(omega * h)).as_euler("ZYX")[::-1]
        minus = (r0 * Rotation.from_rotvec(-omega * h)).as_euler("ZYX")[::-1]
        diff = np.array([wrap_angle(a) for a in plus - minus])
        rate_fd = diff / (2 * h)
        np.testing.assert_allclose(euler_rate_matrix(phi, theta) @ omega, rate_fd, atol=1e-6)


def test_jacobian_inv_dot_matches_central_differences() -> None:
    """d/dt J^{-1}(eta(t)) along a smooth random trajectory."""
    a0, a1, w, ph = (RNG.normal(size=6) for _ in range(4))
    a0[4] = 0.3  # keep pitch well away from ±90°
    a1[4] = 0.6

    def eta_of(t: float) -> np.ndarray:
        return a0 + a1 * np.sin(w * t + ph)

    def eta_dot_of(t: float) -> np.ndarray:
        return a1 * w * np.cos(w * t + ph)

    h = 1e-5
    for t in np.linspace(0.0, 5.0, 11):
        fd = (jacobian_inv(eta_of(t + h)) - jacobian_inv(eta_of(t - h))) / (2 * h)
        analytic = jacobian_inv_dot(eta_of(t), eta_dot_of(t))
        np.testing.assert_allclose(analytic, fd, atol=1e-8)
        assert np.abs(analytic).max() > 1e-3  # the check is not vacuous


def test_quaternion_euler_round_trip_and_scipy_agreement() -> None:
    for phi, theta, psi in random_eulers(30):
        q = quat_wxyz_from_euler(phi, theta, psi)
        assert np.linalg.norm(q) == pytest.approx(1.0, abs=1e-14)
        np.testing.assert_allclose(euler_from_quat_wxyz(q), [phi, theta, psi], atol=1e-12)
        # SciPy is x-y-z-w; compare up to the sign of the quaternion.
        q_ref = Rotation.from_euler("ZYX", [psi, theta, phi]).as_quat()
        q_ref_wxyz = np.array([q_ref[3], q_ref[0], q_ref[1], q_ref[2]])
        assert min(np.abs(q - q_ref_wxyz).max(), np.abs(q + q_ref_wxyz).max()) < 1e-14
        # A non-unit quaternion describes the same attitude.
        np.testing.assert_allclose(euler_from_quat_wxyz(3.0 * q), [phi, theta, psi], atol=1e-12)


def test_quaternion_matches_mujoco_wxyz_convention() -> None:
    mujoco = pytest.importorskip("mujoco")
    for phi, theta, psi in random_eulers(5):
        q = quat_wxyz_from_euler(phi, theta, psi)
        mat = np.zeros(9)
        mujoco.mju_quat2Mat(mat, q)
        np.testing.assert_allclose(mat.reshape(3, 3), rotation_matrix(phi, theta, psi), atol=1e-14)


def test_euler_from_quat_rejects_zero_quaternion() -> None:
    with pytest.raises(ValueError, match="quaternion"):
        euler_from_quat_wxyz(np.zeros(4))


def test_singularity_raises_value_error() -> None:
    assert PITCH_LIMIT_RAD == pytest.approx(math.radians(89.0))
    assert COS_PITCH_MIN == pytest.approx(math.cos(math.radians(89.0)))
    eta_ok = np.array([0, 0, 0, 0.2, math.radians(88.9), 0.1])
    jacobian(eta_ok)  # does not raise
    for pitch_deg in (89.5, 90.0, -90.0, -89.2, 270.0):
        theta = math.radians(pitch_deg)
        eta = np.array([0, 0, 0, 0.2, theta, 0.1])
        for call in (
            lambda: euler_rate_matrix(0.2, theta),  # noqa: B023
            lambda: euler_rate_matrix_inv(0.2, theta),  # noqa: B023
            lambda: jacobian(eta),  # noqa: B023
            lambda: jacobian_inv(eta),  # noqa: B023
            lambda: jacobian_inv_dot(eta, np.ones(6)),  # noqa: B023
        ):
            with pytest.raises(ValueError, match="singularity"):
                call()
    with pytest.raises(ValueError, match="singularity"):
        euler_rate_matrix(0.0, math.nan)
    # The rotation itself is fine at the singularity.
    assert np.all(np.isfinite(rotation_matrix(0.1, math.pi / 2, 0.2)))


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (0.0, 0.0),
        (math.pi, math.pi),
        (-math.pi, math.pi),
        (3 * math.pi, math.pi),
        (-3 * math.pi, math.pi),
        (2 * math.pi + 0.1, 0.1),
        (-0.1, -0.1),
        (math.pi + 0.1, -math.pi + 0.1),
        (-math.pi + 1e-9, -math.pi + 1e-9),
        (100.0, 100.0 - 32 * math.pi),
    ],
)
def test_wrap_angle_known_values(angle: float, expected: float) -> None:
    assert wrap_angle(angle) == pytest.approx(expected, abs=1e-12)


def test_wrap_angle_range_and_equivalence() -> None:
    for a in RNG.uniform(-50.0, 50.0, 200):
        w = wrap_angle(a)
        assert -math.pi < w <= math.pi
        k = (a - w) / (2 * math.pi)
        assert k == pytest.approx(round(k), abs=1e-9)
    assert math.isnan(wrap_angle(math.nan))
