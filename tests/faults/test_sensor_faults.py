"""SIM_ sensor faults act at the board/HAL level: noise, bias, stuck, dead (NACK, 0 V, no fix)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.runner import Simulation
from firmware_model.modules.sensors import DEAD_AFTER_FAILURES
from tests.sim.conftest import ready


@pytest.fixture
def sim():
    s = Simulation(load_vehicle(), seed=5, extra_params=SIM_PARAMS)
    assert s.run_until(ready, 5.0)
    return s


def _imu(sim, frames=100):
    g, a = [], []
    for _ in range(frames):
        sim.step_frame()
        s = sim.firmware.imu_topic.latest
        g.append(s.gyro_rad_s)
        a.append(s.accel_m_s2)
    return np.array(g), np.array(a)


def test_faults_gyro_bias_shows_in_the_firmware_rate(sim):
    sim.params.set("SIM_GYR_BIAS_Z", 0.2)
    sim.params.set("SIM_GYR_BIAS_X", -0.1)
    g, _ = _imu(sim)
    np.testing.assert_allclose(g.mean(axis=0), (-0.1, 0.0, 0.2), atol=0.01)


def test_faults_accel_noise_is_added_per_read_and_averaged_by_the_frame(sim):
    _, quiet = _imu(sim)
    sim.params.set("SIM_ACC_RND", 2.0)
    _, noisy = _imu(sim, 300)
    # 5 oversampled reads per frame average σ = 2 m/s² down to about 2/√5
    assert quiet.std(axis=0).max() < 0.1
    np.testing.assert_allclose(noisy.std(axis=0), 2.0 / math.sqrt(sim.spins_per_frame), rtol=0.35)
    np.testing.assert_allclose(noisy.mean(axis=0), quiet.mean(axis=0), atol=0.3)


def test_faults_stuck_accel_holds_the_last_truth_in_free_fall(sim):
    sim.params.set("SIM_ACC_FAIL", 1)
    sim.step_frame()
    sim.plant.reset(position_ned=(0.0, 0.0, -50.0))     # dropped: an ideal accelerometer reads 0
    _, a = _imu(sim, 30)
    assert a[-1][2] == pytest.approx(-9.81, abs=0.3)     # still the resting reading
    sim.params.set("SIM_ACC_FAIL", 0)
    _, a = _imu(sim, 30)
    assert np.abs(a[-1]).max() < 0.5


@pytest.mark.parametrize("name, chip", [("SIM_GYR_FAIL", "gyro"), ("SIM_ACC_FAIL", "accel"),
                                        ("SIM_MAG_FAIL", "mag")])
def test_faults_dead_chip_nacks_on_the_bus_and_the_driver_counts_it_dead(sim, name, chip):
    board, bus = sim.hal.board, sim.hal.i2c
    address = getattr(board, chip).address
    nacks0 = bus.stats(address).nacks
    sim.params.set(name, 2)
    sim.run(1.5)                          # the mag is read at 10 Hz: 10 failures take 1 s
    assert bus.stats(address).nacks - nacks0 >= DEAD_AFTER_FAILURES
    gyro_ok, accel_ok = sim.firmware.imu.healthy()
    alive = {"gyro": gyro_ok, "accel": accel_ok, "mag": sim.firmware.mag.healthy()}
    assert not alive[chip] and sum(alive.values()) == 2
    sim.params.set(name, 0)
    sim.run(1.5)
    assert all(sim.firmware.imu.healthy()) and sim.firmware.mag.healthy()   # alive again


def test_faults_i2c_nack_mask_bit_selects_the_chip(sim):
    sim.params.set("SIM_I2C_NACK", 4)     # bit 2: the magnetometer at 0x1E
    sim.run(1.5)
    assert not sim.firmware.mag.healthy() and all(sim.firmware.imu.healthy())
    assert sim.hal.board.mag.address == 0x1E


def test_faults_rangefinder_bias_stuck_and_dead(sim):
    def height():
        sim.run(0.5)
        return sim.firmware.altitude_topic.latest

    base = height().height_m
    sim.params.set("SIM_RNGF_BIAS", 0.5)
    assert height().height_m == pytest.approx(base + 0.5, abs=0.1)
    sim.params.set("SIM_RNGF_BIAS", 0.0)
    sim.params.set("SIM_RNGF_FAIL", 2)
    sim.run(0.5)
    assert sim.hal.analog.read_volts(2) == 0.0
    sim.params.set("SIM_RNGF_FAIL", 1)
    sim.step_frame()
    v = sim.hal.analog.read_volts(2)
    sim.plant.reset(position_ned=(0.0, 0.0, -2.0))
    sim.run(0.05)
    assert sim.hal.analog.read_volts(2) == v > 0.0


def test_faults_gps_bias_stuck_and_dead(sim):
    sim.run(0.5)
    fix = sim.hal.gps.latest()
    sim.params.set("SIM_GPS_BIAS_N", 100.0)
    sim.run(0.5)
    moved = sim.hal.gps.latest()
    north_m = math.radians(moved.latitude_deg - fix.latitude_deg) * 6_378_137.0
    assert north_m == pytest.approx(100.0, abs=3.0)
    sim.params.set("SIM_GPS_BIAS_N", 0.0)
    sim.params.set("SIM_GPS_FAIL", 1)
    sim.step_frame()
    held = sim.hal.gps.latest()
    sim.run(1.0)
    assert sim.hal.gps.latest() is held
    sim.params.set("SIM_GPS_FAIL", 2)
    sim.run(0.5)
    assert sim.hal.gps.latest() is None and not sim.api.status().healthy.gps
    sim.params.set("SIM_GPS_FAIL", 0)
    sim.run(0.5)
    assert sim.hal.gps.latest() is not None


def test_faults_engine_fail_mask_times_multiplier_reaches_the_plant(sim):
    e = sim.plant.e
    sim.params.set("SIM_ENGINE_FAIL", 0b0101)
    sim.params.set("SIM_ENGINE_MUL", 0.25)
    sim.step_frame()
    np.testing.assert_allclose(e[3:7], (0.25, 1.0, 0.25, 1.0))
    sim.params.set("SIM_ENGINE_FAIL", 0)
    sim.step_frame()
    np.testing.assert_allclose(e[3:7], 1.0)
