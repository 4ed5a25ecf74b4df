"""ARG (Kinematics_ARG.h) and MARG (Kinematics_MARG.h) against exact synthetic truth."""
import math

import numpy as np
import pytest

from firmware_model.lib import quat
from firmware_model.lib.mahony import ArgEstimator, ArgGains, MargEstimator, MargGains

G = 9.8065
# No declination (mag heading == true yaw) and a shallow 30 deg dip: the per-sample
# Ki of AeroQuad makes the MARG yaw loop underdamped, and the loop gain scales with
# the horizontal field squared, so a steep dip only makes the same test slower.
FIELD_NED = (0.35, 0.0, 0.2)
DT_S = 0.01


def _accel_mag(q_ned_frd):
    r = quat.to_matrix(q_ned_frd)
    return (quat.mat_transpose_apply(r, (0.0, 0.0, -G)), quat.mat_transpose_apply(r, FIELD_NED))


def _step_quat(rate_frd, dt_s):
    """Exact body-rate increment exp(ω dt / 2) for a constant rate."""
    n = math.sqrt(sum(c * c for c in rate_frd))
    ang = n * dt_s
    return (math.cos(ang / 2),) + tuple(c / n * math.sin(ang / 2) for c in rate_frd)


def _deg_err(a, b):
    return math.degrees(abs(math.remainder(a - b, 2 * math.pi)))


def test_arg_level_stays_identity():
    est = ArgEstimator()
    for _ in range(100):
        est.update((0.0, 0.0, 0.0), (0.0, 0.0, -G), DT_S)
    assert quat.angle_between(est.q_ned_frd, quat.IDENTITY) < 1e-12


@pytest.mark.parametrize("roll_deg,pitch_deg", [(20.0, 0.0), (0.0, -15.0), (-25.0, 10.0)])
def test_arg_converges_to_constant_tilt(roll_deg, pitch_deg):
    roll, pitch = math.radians(roll_deg), math.radians(pitch_deg)
    accel, _ = _accel_mag(quat.from_euler(roll, pitch, 0.7))
    est = ArgEstimator()
    for _ in range(6000):  # 60 s; Kp 0.2 gives a 5 s time constant
        est.update((0.0, 0.0, 0.0), accel, DT_S)
    r, p, _ = est.euler_rad
    assert _deg_err(r, roll) < 0.5
    assert _deg_err(p, pitch) < 0.5


def test_arg_tracks_rotating_vehicle_roll_pitch():
    rate = (0.2, -0.1, 0.6)
    q_true = quat.from_euler(0.2, -0.1, 0.0)
    step = _step_quat(rate, DT_S)
    est = ArgEstimator(q_ned_frd=q_true)
    for _ in range(3000):
        q_true = quat.multiply(q_true, step)
        accel, _ = _accel_mag(q_true)
        est.update(rate, accel, DT_S)
    rt, pt, _ = quat.to_euler(q_true)
    r, p, _ = est.euler_rad
    assert _deg_err(r, rt) < 0.5
    assert _deg_err(p, pt) < 0.5


def test_arg_integral_resets_on_sign_switch():
    est = ArgEstimator(gains=ArgGains(kp=0.0, ki=0.01))
    est.update((0.0, 0.0, 0.0), (0.0, 0.5, -G), DT_S)  # rolled-left-looking accel
    first = est.e_int[0]
    assert first != 0.0
    est.update((0.0, 0.0, 0.0), (0.0, -0.5, -G), DT_S)  # error changes sign
    assert est.e_int[0] == 0.0


def test_arg_zero_accel_skips_correction():
    est = ArgEstimator()
    est.update((0.1, 0.0, 0.0), (0.0, 0.0, 0.0), DT_S)
    assert est.euler_rad[0] == pytest.approx(0.001, rel=1e-6)


def test_arg_yaw_not_observable_drifts_with_gyro():
    est = ArgEstimator()
    for _ in range(100):
        est.update((0.0, 0.0, 0.5), (0.0, 0.0, -G), DT_S)
    assert est.euler_rad[2] == pytest.approx(0.5, abs=1e-5)


def test_marg_converges_to_attitude_including_yaw():
    roll, pitch, yaw = math.radians(15.0), math.radians(-10.0), math.radians(120.0)
    accel, mag = _accel_mag(quat.from_euler(roll, pitch, yaw))
    est = MargEstimator()
    for _ in range(15000):  # 150 s (settles within 0.5 deg after ~113 s)
        est.update((0.0, 0.0, 0.0), accel, DT_S, mag)
    r, p, y = est.euler_rad
    assert _deg_err(r, roll) < 0.5
    assert _deg_err(p, pitch) < 0.5
    assert _deg_err(y, yaw) < 0.5


def test_marg_rotating_with_gyro_bias():
    rate = (0.1, 0.2, -0.4)
    bias = (0.01, -0.01, 0.02)
    q_true = quat.from_euler(0.1, 0.1, 1.0)
    step = _step_quat(rate, DT_S)
    est = MargEstimator(q_ned_frd=q_true)
    for _ in range(10000):
        q_true = quat.multiply(q_true, step)
        accel, mag = _accel_mag(q_true)
        est.update(tuple(a + b for a, b in zip(rate, bias)), accel, DT_S, mag)
    assert math.degrees(quat.angle_between(est.q_ned_frd, q_true)) < 0.5
    # the integral is added to the gyro, so it learns minus the bias
    np.testing.assert_allclose(est.e_int, [-b for b in bias], atol=1e-3)


def test_marg_heading_fusion_mode_converges_yaw():
    roll, pitch, yaw = math.radians(5.0), math.radians(8.0), math.radians(-100.0)
    accel, mag = _accel_mag(quat.from_euler(roll, pitch, yaw))
    est = MargEstimator(z_only_mag=True)
    for _ in range(1500):  # 150 s at the 10 Hz heading-fusion rate
        est.update((0.0, 0.0, 0.0), accel, 0.1, mag)
    assert _deg_err(est.euler_rad[2], yaw) < 0.5
    assert _deg_err(est.euler_rad[0], roll) < 0.5


def test_mahony_default_gains_match_aeroquad():
    assert ArgGains() == ArgGains(0.2, 0.0005)
    assert MargGains() == MargGains(0.2, 0.0005, 0.2, 0.0005)


def test_mahony_matrix_and_quaternion_agree():
    est = ArgEstimator(q_ned_frd=quat.from_euler(0.3, -0.2, 1.1))
    np.testing.assert_allclose(est.R, quat.to_matrix(est.q_ned_frd))
    np.testing.assert_allclose(est.euler_rad, (0.3, -0.2, 1.1), atol=1e-12)
