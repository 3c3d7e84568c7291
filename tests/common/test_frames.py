"""Tests of common.frames, the one module of attitude conversions: each NumPy variant runs
the kernels' own formula (bit for bit), against closed forms, SciPy and MuJoCo. The kernels
themselves (rotation_matrix, quat_wxyz_from_euler, euler_from_quat_wxyz) are tested against
SciPy and MuJoCo in tests/control/test_kinematics.py, through control.kinematics' re-exports."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from odin_sim.common import frames
from odin_sim.common.frames import (
    quat_from_euler_into,
    quat_rotation_entries,
    quat_to_rotation,
    quat_wxyz_from_euler,
    quat_xyzw_from_euler,
    rotation_matrices,
    rotation_matrix,
)

RNG = np.random.default_rng(20261218)
EULERS = np.column_stack([
    RNG.uniform(-np.pi, np.pi, 400), RNG.uniform(-1.5, 1.5, 400), RNG.uniform(-np.pi, np.pi, 400)
])  # fmt: skip


def test_rotation_matrices_are_the_kernel_bit_for_bit() -> None:
    many = rotation_matrices(EULERS[:, 0], EULERS[:, 1], EULERS[:, 2])
    one = np.array([rotation_matrix(*e) for e in EULERS])
    assert np.array_equal(many, one)
    reference = Rotation.from_euler("ZYX", EULERS[:, ::-1]).as_matrix()
    np.testing.assert_allclose(many, reference, atol=1e-15)


def test_quaternions_are_the_kernel_bit_for_bit_and_scipy_s() -> None:
    xyzw = quat_xyzw_from_euler(EULERS)
    wxyz = np.array([quat_wxyz_from_euler(*e) for e in EULERS])
    assert np.array_equal(xyzw, wxyz[:, [1, 2, 3, 0]])
    into = np.empty(4)
    for e, q in zip(EULERS, wxyz, strict=True):
        quat_from_euler_into(*e, into)
        assert np.array_equal(into, q)
    reference = Rotation.from_euler("ZYX", EULERS[:, ::-1]).as_quat()
    sign = np.sign(np.sum(reference * xyzw, axis=1))[:, None]
    np.testing.assert_allclose(xyzw, sign * reference, atol=1e-15)
    assert quat_xyzw_from_euler(EULERS[0]).shape == (4,)


def test_quaternion_to_rotation_is_the_euler_rotation() -> None:
    R = np.empty((3, 3))
    for e in EULERS[:50]:
        quat_to_rotation(quat_wxyz_from_euler(*e), R)
        np.testing.assert_allclose(R, rotation_matrix(*e), atol=1e-15)
        assert np.array_equal(
            np.reshape(quat_rotation_entries(quat_wxyz_from_euler(*e)), (3, 3)), R
        )


def test_quaternion_algebra_round_trips() -> None:
    q, back, d, err = np.empty(4), np.empty(4), np.empty(4), np.empty(3)
    for e in EULERS[:50]:
        quat_from_euler_into(*e, q)
        step = RNG.normal(0.0, 0.3, 3)
        frames.quat_exp(*step, d)
        frames.quat_multiply(q, d, back)
        frames.quat_error(q, back, err)  # Log(q^-1 (q Exp(step))) = step
        np.testing.assert_allclose(err, step, atol=1e-12)
        frames.quat_normalize(back)
        assert np.linalg.norm(back) == pytest.approx(1.0, abs=1e-15)


def test_quaternion_of_known_rotations():
    s = np.sqrt(0.5)
    assert np.allclose(quat_xyzw_from_euler([0.0, 0.0, np.pi / 2]), [0, 0, s, s])  # yaw
    assert np.allclose(quat_xyzw_from_euler([np.pi / 2, 0.0, 0.0]), [s, 0, 0, s])  # roll
    assert np.allclose(quat_xyzw_from_euler([0.0, np.pi / 2, 0.0]), [0, s, 0, s])  # pitch


def test_quaternion_matches_rz_ry_rx():
    rng = np.random.default_rng(3)
    euler = rng.uniform([-np.pi, -1.5, -np.pi], [np.pi, 1.5, np.pi], size=(50, 3))
    q = quat_xyzw_from_euler(euler)
    for (phi, theta, psi), qi in zip(euler, q, strict=True):
        cx, sx, cy, sy, cz, sz = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                                  np.cos(psi), np.sin(psi))  # fmt: skip
        Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
        assert np.allclose(Rotation.from_quat(qi).as_matrix(), Rz @ Ry @ Rx)
    assert np.allclose(np.linalg.norm(q, axis=1), 1.0)
