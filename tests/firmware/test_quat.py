"""Quaternion helpers: conventions (q_ned_frd, ZYX Euler), antipodes, matrices."""
import math

import numpy as np
import pytest

from firmware_model.lib import quat

ANGLES = [(0.0, 0.0, 0.0), (0.3, -0.2, 1.0), (-1.0, 0.7, -2.5), (0.1, 1.2, 3.0)]


@pytest.mark.parametrize("rpy", ANGLES)
def test_quat_euler_round_trip(rpy):
    np.testing.assert_allclose(quat.to_euler(quat.from_euler(*rpy)), rpy, atol=1e-12)


def test_quat_conventions_body_to_ned():
    # yaw +90 deg: body forward points east
    q = quat.from_euler(0.0, 0.0, math.pi / 2)
    np.testing.assert_allclose(quat.rotate(q, (1.0, 0.0, 0.0)), (0.0, 1.0, 0.0), atol=1e-12)
    # pitch +30 deg (nose up): body forward has a negative down component
    q = quat.from_euler(0.0, math.radians(30), 0.0)
    assert quat.rotate(q, (1.0, 0.0, 0.0))[2] == pytest.approx(-0.5)
    # roll +30 deg (right wing down): body right axis points down
    q = quat.from_euler(math.radians(30), 0.0, 0.0)
    assert quat.rotate(q, (0.0, 1.0, 0.0))[2] == pytest.approx(0.5)


def test_quat_level_accel_specific_force_convention():
    # specific force in body = R^T (0, 0, -g); nose-up pitch gives +g sin(theta) on x
    theta = math.radians(10)
    r = quat.to_matrix(quat.from_euler(0.0, theta, 0.0))
    ax, _, az = quat.mat_transpose_apply(r, (0.0, 0.0, -9.81))
    assert ax == pytest.approx(9.81 * math.sin(theta)) and az < 0


@pytest.mark.parametrize("rpy", ANGLES)
def test_quat_matrix_matches_rotate_and_from_matrix_inverts(rpy):
    q = quat.from_euler(*rpy)
    r = np.array(quat.to_matrix(q)).reshape(3, 3)
    v = (0.3, -1.2, 2.0)
    np.testing.assert_allclose(r @ v, quat.rotate(q, v), atol=1e-12)
    assert quat.angle_between(quat.from_matrix(tuple(r.ravel())), q) < 1e-7


def test_quat_multiply_composes_and_conjugate_inverts():
    a, b = quat.from_euler(0.1, 0.2, 0.3), quat.from_euler(-0.4, 0.1, 1.0)
    v = (1.0, 2.0, 3.0)
    np.testing.assert_allclose(quat.rotate(quat.multiply(a, b), v),
                               quat.rotate(a, quat.rotate(b, v)), atol=1e-12)
    np.testing.assert_allclose(quat.multiply(a, quat.conjugate(a)), quat.IDENTITY, atol=1e-12)


def test_quat_angle_between_antipodal_is_zero_and_known_angle():
    q = quat.from_euler(0.4, -0.3, 2.0)
    assert quat.angle_between(q, tuple(-c for c in q)) == pytest.approx(0.0, abs=1e-6)
    assert quat.angle_between(quat.IDENTITY, quat.from_euler(0.0, 0.0, 0.5)) == pytest.approx(0.5)


def test_quat_normalize_refuses_zero():
    with pytest.raises(ValueError, match="cannot normalise"):
        quat.normalize((0.0, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(quat.normalize((2.0, 0.0, 0.0, 0.0)), quat.IDENTITY)
