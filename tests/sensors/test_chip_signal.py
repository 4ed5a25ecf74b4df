"""Seeded noise (reproducible, configured sigma) and the internal low-pass step response."""
import math
import struct

import numpy as np
import pytest

from fcsim.sensors.i2c_bus import SimI2cBus
from fcsim.sensors.imu_board import SparkfunImuBoard
from fcsim.sensors.itg3200 import LSB_PER_RAD_S, Itg3200Chip

N = 5000


def _noisy_record(make_vehicle, seed, n=N):
    """n samples of (gyro, accel, mag) raw register triples from a board at rest."""
    bus = SimI2cBus()
    cfg = make_vehicle(accel_m_s2=0.04, gyro_rad_s=0.003, mag_gauss=0.002)
    board = SparkfunImuBoard(bus, cfg, np.random.default_rng(seed))
    bus.write(0x68, 0x16, b"\x18")          # FS 2000 °/s, DLPF 256 Hz
    bus.write(0x53, 0x2D, b"\x08")
    bus.write(0x53, 0x31, b"\x09")
    bus.write(0x53, 0x2C, b"\x0F")          # 3200 Hz ODR: a new accel sample on every step
    bus.write(0x1E, 0x00, b"\x18")          # 75 Hz continuous
    bus.write(0x1E, 0x02, b"\x00")
    gyro, accel, mag = [], [], []
    t = 0
    for _ in range(n):
        t += 13_334                          # > one mag period (13 333 µs): a fresh mag result each step
        board.update(t, (0.0, 0.0, -9.81), (0.1, -0.2, 0.3), (0.2, 0.0, 0.4))
        gyro.append(struct.unpack(">hhh", bus.read(0x68, 0x1D, 6)))
        accel.append(struct.unpack("<hhh", bus.read(0x53, 0x32, 6)))
        mag.append(struct.unpack(">hhh", bus.read(0x1E, 0x03, 6)))
    return np.array(gyro, float), np.array(accel, float), np.array(mag, float)


def test_chip_noise_is_reproducible_for_a_seed_and_differs_across_seeds(make_vehicle):
    a = _noisy_record(make_vehicle, 3, 300)
    b = _noisy_record(make_vehicle, 3, 300)
    c = _noisy_record(make_vehicle, 4, 300)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_chip_noise_has_configured_sigma_within_10_percent(make_vehicle):
    gyro, accel, mag = _noisy_record(make_vehicle, 11)
    gyro_sigma_rad_s = gyro.std(axis=0) / LSB_PER_RAD_S
    accel_sigma_m_s2 = accel.std(axis=0) * 9.80665 / 256.0
    mag_sigma_gauss = mag.std(axis=0) / 1090.0
    np.testing.assert_allclose(gyro_sigma_rad_s, 0.003, rtol=0.10)
    np.testing.assert_allclose(accel_sigma_m_s2, 0.04, rtol=0.10)
    np.testing.assert_allclose(mag_sigma_gauss, 0.002, rtol=0.10)
    # and the mean is the truth (noise is zero-mean, additive): gyro chip X = body y
    assert gyro[:, 0].mean() / LSB_PER_RAD_S == pytest.approx(-0.2, abs=2e-4)


def test_chip_noise_streams_are_independent_per_chip(make_vehicle):
    gyro, accel, mag = _noisy_record(make_vehicle, 5, 2000)
    r = np.corrcoef(gyro[:, 2] - gyro[:, 2].mean(), mag[:, 0] - mag[:, 0].mean())[0, 1]
    assert abs(r) < 0.1


@pytest.mark.parametrize("dlpf_cfg, cutoff_hz", [(3, 42.0), (5, 10.0), (6, 5.0)])
def test_itg3200_dlpf_step_response_time_constant(dlpf_cfg, cutoff_hz):
    chip = Itg3200Chip(np.random.default_rng(0))
    chip.write_registers(0x16, bytes((0x18 | dlpf_cfg,)))
    assert chip.dlpf_cutoff_hz == cutoff_hz
    step_rad_s = 30.0
    chip.set_input((0.0, 0.0, 0.0), 0)
    tau_us = 1e6 / (2 * math.pi * cutoff_hz)
    trace = []
    for t in range(1000, int(6 * tau_us), 1000):
        chip.set_input((step_rad_s, 0.0, 0.0), t)
        trace.append((t, struct.unpack(">h", chip.read_registers(0x1D, 2))[0]))
    # exact ZOH first order: y(t) = 1 - exp(-t/tau) at the sample instants, within 1 LSB
    for t, counts in trace:
        expected = step_rad_s * LSB_PER_RAD_S * (1.0 - math.exp(-(t - 0) / tau_us))
        assert counts == pytest.approx(expected, abs=1.0)
    t63 = next(t for t, c in trace if c >= (1 - math.exp(-1)) * step_rad_s * LSB_PER_RAD_S)
    assert t63 == pytest.approx(tau_us, abs=1000)


def test_itg3200_sample_rate_holds_data_between_samples():
    chip = Itg3200Chip(np.random.default_rng(0))
    chip.write_registers(0x16, b"\x1b")        # 42 Hz, 1 kHz internal
    chip.write_registers(0x15, b"\x04")        # /5: 200 Hz output
    assert chip.sample_period_us == 5000
    chip.set_input((0.0, 0.0, 0.0), 0)
    chip.set_input((1.0, 0.0, 0.0), 1000)      # between samples: registers hold
    assert chip.read_registers(0x1D, 2) == b"\x00\x00"
    chip.set_input((1.0, 0.0, 0.0), 5000)
    assert chip.read_registers(0x1D, 2) != b"\x00\x00"
