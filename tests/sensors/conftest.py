"""Fixtures for the sensor-stick tests: a vehicle config with chosen noise, a board on a bus."""
from dataclasses import replace

import numpy as np
import pytest

from fcsim.config import AccelNoise, GyroNoise, MagNoise, load_vehicle
from fcsim.sensors.i2c_bus import SimI2cBus
from fcsim.sensors.imu_board import SparkfunImuBoard


def vehicle_with_noise(accel_m_s2=0.0, gyro_rad_s=0.0, mag_gauss=0.0):
    cfg = load_vehicle()
    sensors = replace(cfg.sensors, accel=AccelNoise(accel_m_s2), gyro=GyroNoise(gyro_rad_s),
                      mag=MagNoise(mag_gauss))
    return replace(cfg, sensors=sensors)


@pytest.fixture
def quiet_board():
    """A noise-free SparkFun 9DOF board on a fresh bus: (bus, board)."""
    bus = SimI2cBus()
    board = SparkfunImuBoard(bus, vehicle_with_noise(), np.random.default_rng(7))
    return bus, board


@pytest.fixture
def make_vehicle():
    """The factory :func:`vehicle_with_noise` (tests/ has no packages to import from)."""
    return vehicle_with_noise
