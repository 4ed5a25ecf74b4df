"""AeroQuad drivers against the emulated stick: init sequences, body-frame round trip, NACK health."""
import math

import numpy as np
import pytest

from fcsim.sensors.i2c_bus import SimI2cBus
from fcsim.sensors.imu_board import SparkfunImuBoard
from fcsim.sensors.mount import SPARKFUN_9DOF_MOUNTS
from firmware_model.drivers.adxl345 import Adxl345
from firmware_model.drivers.hmc5883l import Hmc5883l
from firmware_model.drivers.i2c_device import c_div
from firmware_model.drivers.itg3200 import RAD_S_PER_LSB, Itg3200

ACCEL_LSB_M_S2 = 9.81 / 256.0
MAG_LSB_GAUSS = 1.0 / 1090.0


def _drivers(bus):
    gyro, accel, mag = Itg3200(bus), Adxl345(bus), Hmc5883l(bus)
    assert gyro.initialize() and accel.initialize() and mag.initialize()
    return gyro, accel, mag


def _run(board, drivers, f, w, b, t_end_us=300_000, step_us=1000):
    """Hold truth (f, w, b), oversample as AeroQuad does, evaluate the last 10 ms frame."""
    gyro, accel, mag = drivers
    for t in range(0, t_end_us, step_us):
        board.update(t, f, w, b)
        if t % 10_000 == 0:
            gyro.evaluate(), accel.evaluate()
        gyro.measure(), accel.measure()
        if t % 100_000 == 50_000:
            mag.measure()
    return gyro.evaluate(), accel.evaluate(), mag.field_gauss


def test_mounts_are_proper_rotations_and_inverse():
    for name, m in SPARKFUN_9DOF_MOUNTS.items():
        assert m.determinant == 1, name
        v = (0.1, -2.0, 3.0)
        assert m.chip_to_body(m.body_to_chip(v)) == v


def test_drivers_init_sequences_reach_the_chips(quiet_board):
    bus, board = quiet_board
    _drivers(bus)
    assert bus.read(0x68, 0x16, 1) == b"\x1d" and bus.read(0x68, 0x3E, 1) == b"\x01"
    assert board.gyro.dlpf_cutoff_hz == 10.0
    assert bus.read(0x53, 0x2C, 2) == b"\x0b\x08" and bus.read(0x53, 0x31, 1) == b"\x09"
    assert bus.read(0x1E, 0x01, 1) == b"\x20"
    assert board.mag.gain_lsb_per_gauss == 1090.0


@pytest.mark.parametrize("f, w, b", [
    ((0.0, 0.0, -9.81), (0.0, 0.0, 0.0), (0.27, -0.03, 0.14)),
    ((1.3, -2.7, -8.9), (0.5, -0.3, 0.2), (-0.1, 0.35, 0.4)),
    ((-4.0, 3.0, 12.0), (-2.0, 3.5, -1.0), (0.0, -0.5, -0.2)),
])
def test_drivers_round_trip_body_frame_values(quiet_board, f, w, b):
    bus, board = quiet_board
    rate, accel, field = _run(board, _drivers(bus), f, w, b)
    # quantisation (½ LSB) plus C-truncated integer mean (< 1 LSB)
    np.testing.assert_allclose(rate, w, atol=1.5 * RAD_S_PER_LSB)
    np.testing.assert_allclose(accel, f, atol=1.5 * ACCEL_LSB_M_S2 + 0.001 * 9.81)
    np.testing.assert_allclose(field, b, atol=0.6 * MAG_LSB_GAUSS)


def test_drivers_level_at_rest_reads_minus_g_on_z_and_aeroquad_sign_conventions(quiet_board):
    bus, board = quiet_board
    drivers = _drivers(bus)
    # nose up 10°: specific force +g·sinθ on x; rolling right: gyro x > 0
    th = math.radians(10.0)
    f = (9.81 * math.sin(th), 0.0, -9.81 * math.cos(th))
    rate, accel, _ = _run(board, drivers, f, (0.3, 0.0, 0.0), (0.2, 0.0, 0.4))
    assert accel[0] == pytest.approx(9.81 * math.sin(th), abs=0.06)
    assert accel[2] < -9.0 and rate[0] > 0.29


def test_drivers_oversample_mean_truncates_like_c(quiet_board):
    assert c_div(-7, 2) == -3 and c_div(7, 2) == 3
    bus, board = quiet_board
    gyro = Itg3200(bus)
    gyro.initialize()
    board.update(0, (0, 0, -9.81), (2.5 * RAD_S_PER_LSB, 0.0, 0.0), (0, 0, 0))
    for _ in range(4):
        gyro.measure()
    assert gyro.sample_count == 4
    # chip Y = body x: 2.5 LSB rounds to 3 counts on the chip
    assert gyro.evaluate()[0] == pytest.approx(3 * RAD_S_PER_LSB)
    assert gyro.sample_count == 0


def test_drivers_report_nack_as_unhealthy_not_exception(quiet_board):
    bus, board = quiet_board
    gyro, accel, mag = _drivers(bus)
    board.update(0, (0, 0, -9.81), (0.1, 0, 0), (0.2, 0, 0.4))
    assert gyro.measure() and gyro.healthy
    before = gyro.evaluate()
    bus.set_nack(0x68, True)
    bus.set_nack(0x1E, True)
    for _ in range(3):
        assert gyro.measure() is False
    assert not gyro.healthy and gyro.consecutive_failures == 3
    assert gyro.evaluate() == before             # no sample: previous rate kept
    assert mag.measure() is False and not mag.healthy
    assert accel.measure() and accel.healthy     # the others are fine
    bus.set_nack(0x68, False)
    assert gyro.measure() and gyro.healthy and gyro.consecutive_failures == 0
    assert gyro.total_failures == 3


def test_drivers_initialize_fails_on_absent_or_wrong_device(make_vehicle):
    bus = SimI2cBus()
    gyro, accel, mag = Itg3200(bus), Adxl345(bus), Hmc5883l(bus)
    assert not gyro.initialize() and not accel.initialize() and not mag.initialize()
    assert not gyro.detected and gyro.consecutive_failures == 1
    board = SparkfunImuBoard(bus, make_vehicle(), np.random.default_rng(0))
    board.mag.write_registers(0x00, b"\x70")   # CONFIG_A no longer at its reset value
    assert not mag.initialize()
    assert Itg3200(bus, address=0x69).initialize() is False


def test_hmc5883l_driver_bias_and_retrigger(quiet_board):
    bus, board = quiet_board
    mag = Hmc5883l(bus, bias_counts=(10.0, -20.0, 5.0))
    assert mag.initialize()
    b = (0.1, 0.2, 0.3)
    board.update(0, (0, 0, -9.81), (0, 0, 0), b)
    board.update(10_000, (0, 0, -9.81), (0, 0, 0), b)
    assert mag.measure()
    assert mag.raw_body == (109, 218, 327)
    assert mag.mag_counts == (119.0, 198.0, 332.0)
    assert board.mag.read_registers(0x02, 1) == b"\x01"   # re-triggered single shot


def test_hmc5883l_driver_flags_overflow(quiet_board):
    bus, board = quiet_board
    mag = Hmc5883l(bus)
    mag.initialize()
    board.update(0, (0, 0, -9.81), (0, 0, 0), (0.0, 0.0, 0.0))
    board.update(10_000, (0, 0, -9.81), (0, 0, 0), (3.0, 0.0, 0.0))
    assert mag.measure() and mag.overflow and mag.raw_body[0] == 4096


def test_itg3200_driver_reads_temperature(quiet_board):
    bus, board = quiet_board
    gyro = Itg3200(bus)
    assert gyro.read_temperature_c() == pytest.approx(25.0)
    board.gyro.set_temperature_c(41.5)
    assert gyro.read_temperature_c() == pytest.approx(41.5, abs=1 / 280)
