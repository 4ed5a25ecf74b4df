"""Attitude estimation against truth, in closed loop on the plant (DCM default, ARG, MARG)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fcsim.config import load_vehicle
from firmware_model.lib.dcm import heading_vector
from firmware_model.messages import FlightMode
from tests.sim.conftest import hovering, window


def _wrap_deg(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def _errors_deg(w):
    roll = np.degrees(w["fw_roll"] - w["truth_roll"])
    pitch = np.degrees(w["fw_pitch"] - w["truth_pitch"])
    yaw = _wrap_deg(np.degrees(w["fw_yaw"] - w["truth_yaw"]))
    return roll, pitch, yaw


@pytest.mark.parametrize("est_type", [0, 1, 2], ids=["dcm", "arg", "marg"])
def test_estimator_hover_roll_pitch_rms_below_1deg(est_type):
    sim = hovering(params={"EST_TYPE": est_type})
    t0 = sim.time_s
    sim.run(10.0)
    roll, pitch, _ = _errors_deg(window(sim, t0))
    assert math.sqrt(np.mean(roll ** 2)) < 1.0
    assert math.sqrt(np.mean(pitch ** 2)) < 1.0


def test_estimator_through_a_manoeuvre_stays_within_3deg():
    sim = hovering()
    sim.set_rc(aux1=2000, throttle=1500)
    assert sim.api.set_mode(FlightMode.ALT_HOLD).accepted
    t0 = sim.time_s
    # roll and pitch steps of 10-15 deg and a yaw turn, each held briefly
    for stick in ({"roll": 1650}, {"roll": 1350}, {"roll": 1500, "pitch": 1620},
                  {"pitch": 1380}, {"pitch": 1500, "yaw": 1700}, {"yaw": 1500}):
        sim.set_rc(**stick)
        sim.run(0.8)
    sim.run(1.0)
    roll, pitch, _ = _errors_deg(window(sim, t0))
    assert np.abs(roll).max() < 3.0
    assert np.abs(pitch).max() < 3.0
    assert not sim.plant.crashed


def test_estimator_yaw_converges_with_the_magnetometer():
    sim = hovering()
    dcm = sim.firmware.estimator._filter
    att = sim.firmware.attitude_topic.latest
    wrong = att.euler_rad[2] + math.radians(30.0)
    dcm.reset((math.cos(wrong), math.sin(wrong)))   # a 30 deg heading error, level
    t0 = sim.time_s
    sim.run(60.0)
    _, _, yaw = _errors_deg(window(sim, t0))
    assert abs(yaw[2]) == pytest.approx(30.0, abs=2.0)   # row 0 predates the reset
    assert np.abs(yaw[-100:]).max() < 3.0          # converged within a minute
    assert np.abs(yaw[-100:]).max() < abs(yaw[2]) / 5


def test_estimator_without_magnetometer_yaw_only_integrates_the_gyro():
    sim = hovering(params={"EST_USE_MAG": 0})
    dcm = sim.firmware.estimator._filter
    yaw0 = sim.firmware.attitude_topic.latest.euler_rad[2] + math.radians(20.0)
    dcm.reset((math.cos(yaw0), math.sin(yaw0)))
    sim.run(20.0)
    err = _wrap_deg(np.degrees(sim.firmware.attitude_topic.latest.euler_rad[2] - sim.plant.euler_rad[2]))
    assert abs(err) == pytest.approx(20.0, abs=2.0)  # nothing pulls it back
