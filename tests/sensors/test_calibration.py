"""Non-blocking AeroQuad calibrations: gyro zero (49 samples/axis, 4 LSB spread) and accel bias."""
import numpy as np
import pytest

from fcsim.sensors.i2c_bus import SimI2cBus
from fcsim.sensors.imu_board import SparkfunImuBoard
from firmware_model.drivers.adxl345 import Adxl345
from firmware_model.drivers.calibration import AccelCalibration, GyroCalibration
from firmware_model.drivers.itg3200 import RAD_S_PER_LSB, Itg3200


def _calibrate_gyro(board, gyro, cal, rate_frd, t0=0, t_max=20_000_000):
    t = t0
    while not cal.done and t < t_max:
        board.update(t, (0.0, 0.0, -9.81), rate_frd, (0.2, 0.0, 0.4))
        raw = gyro.read_raw()
        cal.feed(raw, t)
        t += 2_500                         # the loop spins faster than the 10 ms spacing
    return t


def test_gyro_calibration_passes_when_still_and_zeroes_a_bias(make_vehicle):
    bus = SimI2cBus()
    board = SparkfunImuBoard(bus, make_vehicle(gyro_rad_s=0.0005), np.random.default_rng(2))
    gyro = Itg3200(bus)
    assert gyro.initialize()
    bias_frd = (0.02, -0.01, 0.03)          # a constant rate the zero must absorb
    cal = GyroCalibration()
    t_done = _calibrate_gyro(board, gyro, cal, bias_frd)
    assert cal.done and cal.failed_attempts == 0
    assert t_done == pytest.approx(3 * 49 * 10_000, abs=20_000)   # axes one after another, ~1.5 s
    gyro.zero = cal.result
    for t in range(t_done, t_done + 50_000, 1000):
        board.update(t, (0.0, 0.0, -9.81), bias_frd, (0.2, 0.0, 0.4))
        gyro.measure()
    np.testing.assert_allclose(gyro.evaluate(), (0.0, 0.0, 0.0), atol=1.5 * RAD_S_PER_LSB)


def test_gyro_calibration_fails_then_retries_with_noisy_gyro(make_vehicle):
    bus = SimI2cBus()
    board = SparkfunImuBoard(bus, make_vehicle(gyro_rad_s=0.003), np.random.default_rng(2))
    gyro = Itg3200(bus)
    gyro.initialize()
    bus.write(0x68, 0x16, b"\x18")           # open the DLPF so the noise reaches the registers
    cal = GyroCalibration()
    t = _calibrate_gyro(board, gyro, cal, (0.0, 0.0, 0.0), t_max=3_000_000)
    assert not cal.done and cal.failed_attempts >= 3   # sigma 2.5 LSB: spread of 49 >> 4 LSB
    # the vehicle settles (noise gone): the same machine then succeeds
    board.gyro.noise_rad_s = 0.0
    _calibrate_gyro(board, gyro, cal, (0.0, 0.0, 0.0), t0=t)
    assert cal.done and cal.result == (0, 0, 0)


def test_gyro_calibration_median_and_spread_rule_on_synthetic_samples():
    cal = GyroCalibration()
    seq = [10, 12, 11, 14, 10] * 10          # spread 4: passes, median 11
    for i, v in enumerate(seq[:49] * 3):
        cal.feed((v, v + 100, v - 50), i * 10_000)
    assert cal.done and cal.result == (11, 111, -39)
    bad = GyroCalibration()
    for i, v in enumerate(([10, 15] * 25)[:49]):
        bad.feed((v, 0, 0), i * 10_000)
    assert bad.failed_attempts == 1 and not bad.done


def test_gyro_calibration_ignores_samples_closer_than_10_ms():
    cal = GyroCalibration()
    for t in range(0, 3 * 49 * 10_000, 1000):
        # only the samples the board would take (10 ms apart) are quiet; the rest are wild
        v = 0 if t % 10_000 == 0 else 1000
        cal.feed((v, v, v), t)
    assert cal.done and cal.failed_attempts == 0 and cal.result == (0, 0, 0)


def test_accel_calibration_makes_level_read_minus_one_g(make_vehicle):
    bus = SimI2cBus()
    board = SparkfunImuBoard(bus, make_vehicle(accel_m_s2=0.04), np.random.default_rng(9))
    accel = Adxl345(bus)
    assert accel.initialize()
    f_level = (0.15, -0.2, -9.74)           # a slightly tilted, miscalibrated "level"
    cal = AccelCalibration(accel.scale_m_s2_per_lsb)
    t = 0
    while not cal.done:
        board.update(t, f_level, (0, 0, 0), (0.2, 0, 0.4))
        cal.feed(accel.read_raw(), t)
        t += 500
    assert t == pytest.approx(400 * 2_500, abs=3000)
    assert cal.result.one_g_m_s2 == pytest.approx(9.8065)
    accel.bias_m_s2 = cal.result.bias_m_s2
    accel.integer_mean = False
    for _ in range(200):
        t += 5000
        board.update(t, f_level, (0, 0, 0), (0.2, 0, 0.4))
        accel.measure()
    np.testing.assert_allclose(accel.evaluate(), (0.0, 0.0, -9.8065), atol=0.01)
    assert cal.result.bias_m_s2[2] == pytest.approx(-9.8065 + 9.74 * 9.81 / 9.80665, abs=0.02)
