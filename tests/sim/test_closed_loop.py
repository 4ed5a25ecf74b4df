"""Closed-loop behaviour of the emulated flight controller on the plant, in sim time."""
from __future__ import annotations

import math

import numpy as np

from fcsim.config import load_vehicle
from fcsim.recorder import Recorder
from fcsim.runner import Simulation
from firmware_model.messages import FlightMode
from tests.sim.conftest import hovering, ready, window

TILT_15_DEG_US = round(math.radians(15.0) / 0.0015)  # AeroQuad: 0.0015 rad per µs of stick


def test_takeoff_to_1m_altitude_hold_holds_height_and_attitude_for_20s():
    sim = hovering(altitude_m=1.0)
    assert sim.api.status().mode is FlightMode.AUTO_LOITER
    t0 = sim.time_s
    sim.run(20.0)
    w = window(sim, t0)
    rest_height = sim.vehicle.ground.cg_height_m
    height_above_takeoff = -w["z"] - rest_height
    assert np.abs(height_above_takeoff - 1.0).max() < 0.05
    tilt = np.degrees(np.maximum(np.abs(w["truth_roll"]), np.abs(w["truth_pitch"])))
    assert tilt.max() < 1.0


def _roll_step(sim: Simulation, mode: FlightMode) -> tuple[float, float]:
    if mode is FlightMode.ALT_HOLD:
        sim.set_rc(aux1=2000, throttle=1500)
    assert sim.api.set_mode(mode).accepted
    sim.run(2.0)
    t0 = sim.time_s
    sim.set_rc(roll=1500 + TILT_15_DEG_US)
    sim.run(1.0)
    w = window(sim, t0)
    t = w["t"] - t0
    roll = np.degrees(w["truth_roll"])
    target = math.degrees(TILT_15_DEG_US * 0.0015)
    rise = t[np.argmax(roll >= 0.9 * target)]
    overshoot = (roll.max() - target) / target
    return rise, overshoot


def test_roll_step_15deg_attitude_mode_rises_fast_without_much_overshoot():
    sim = hovering(altitude_m=1.0)
    rise, overshoot = _roll_step(sim, FlightMode.ALT_HOLD)
    assert rise < 0.3
    assert overshoot < 0.20


def test_roll_step_in_plain_attitude_mode_with_hover_throttle():
    sim = hovering(altitude_m=1.5)
    sim.set_rc(throttle=int(sim.params.get("ALT_HOVER_US")))
    rise, overshoot = _roll_step(sim, FlightMode.ATTITUDE)
    assert rise < 0.3
    assert overshoot < 0.20


def test_one_motor_at_90_percent_thrust_stays_level_after_1s():
    sim = hovering(altitude_m=1.0)
    sim.plant.set_motor_multiplier(0, 0.9)  # front-left loses 10 % thrust (SIM_ENGINE_MUL style)
    t0 = sim.time_s
    sim.run(8.0)
    w = window(sim, t0 + 1.0)
    tilt = np.degrees(np.maximum(np.abs(w["truth_roll"]), np.abs(w["truth_pitch"])))
    assert tilt.max() < 3.0
    assert not sim.plant.crashed


def test_disarmed_means_zero_thrust_even_with_throttle_high():
    sim = Simulation(load_vehicle(), seed=2)
    sim.run(3.0)
    sim.set_rc(throttle=1900)
    sim.run(1.0)
    assert not sim.api.status().armed
    assert sim.hal.pwm.pulses_us[:4] == [1000, 1000, 1000, 1000]
    assert sim.plant.rotor_speeds_rad_s == (0.0, 0.0, 0.0, 0.0)
    assert sim.plant.thrust_n == 0.0
    assert sim.plant.on_ground


def test_stick_gestures_arm_and_disarm_like_aeroquad():
    sim = Simulation(load_vehicle(), seed=2)
    assert sim.run_until(ready, 5.0)
    sim.set_rc(throttle=1000, yaw=2000)     # throttle low + yaw right arms
    sim.run(0.3)
    assert sim.api.status().armed
    sim.set_rc(yaw=1500)
    sim.run(0.5)
    assert sim.hal.pwm.pulses_us[:4] == [1150] * 4   # armed idle, pinned at low stick
    sim.set_rc(yaw=1000)                    # throttle low + yaw left disarms
    sim.run(0.3)
    assert not sim.api.status().armed
    assert sim.hal.pwm.pulses_us[:4] == [1000] * 4


def test_prearm_refusals_carry_reasons():
    sim = Simulation(load_vehicle(), seed=2)
    sim.run(0.3)
    out = sim.api.arm()
    assert not out.accepted and "calibrating" in out.reason and out.temporarily
    assert sim.run_until(ready, 5.0)
    sim.set_rc(throttle=1600)
    sim.run(0.1)
    out = sim.api.arm()
    assert not out.accepted and "throttle not low" in out.reason
    assert "throttle not low" in sim.api.status().prearm_failures
    texts = [t.text for t in sim.api.drain_status_text()]
    assert any("Arming denied" in t for t in texts)
    assert sim.api.arm(force=True).accepted


def test_parameters_survive_a_restart(tmp_path):
    from fcsim.param_file import FileParamStorage
    store = FileParamStorage(tmp_path / "params.json")
    sim = Simulation(load_vehicle(), seed=1, storage=store)
    assert sim.params.set("RATE_RLL_P", 31.5).name == "OK"
    assert sim.params.set("RATE_RLL_P", 1e9).name == "OUT_OF_RANGE"
    sim.run(1.5)                              # the 1 Hz storage task saves while disarmed
    again = Simulation(load_vehicle(), seed=1, storage=FileParamStorage(tmp_path / "params.json"))
    assert again.params.get("RATE_RLL_P") == 31.5


def test_identical_seeds_give_identical_recordings():
    def flight(seed):
        sim = Simulation(load_vehicle(), seed=seed, recorder=Recorder())
        sim.run_until(ready, 5.0)
        sim.api.arm()
        sim.api.takeoff(0.8)
        sim.run(3.0)
        return sim.recorder.columns()
    a, b, c = flight(7), flight(7), flight(8)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert not np.array_equal(a["gx"], c["gx"])


def test_offboard_timeout_falls_back_to_loiter_and_holds_height():
    from firmware_model.lib.quat import from_euler
    from firmware_model.messages import AttitudeTarget
    sim = hovering(altitude_m=1.0)
    sim.api.set_attitude_target(AttitudeTarget(sim.clock.now_us(), from_euler(0, 0, 0), None, 0.34))
    assert sim.api.set_mode(FlightMode.OFFBOARD).accepted
    for _ in range(10):                      # stream at 10 Hz for 1 s
        sim.api.set_attitude_target(AttitudeTarget(sim.clock.now_us(), from_euler(0, 0, 0), None, 0.335))
        sim.run(0.1)
    assert sim.api.status().mode is FlightMode.OFFBOARD
    sim.run(1.0)                             # the stream stops
    st = sim.api.status()
    assert st.mode is FlightMode.AUTO_LOITER and st.failsafe == "offboard_timeout"
    sim.run(5.0)
    assert abs(sim.plant.height_m() - 1.0) < 0.3 and not sim.plant.crashed


def test_receiver_loss_levels_and_descends_then_disarms():
    sim = hovering(altitude_m=1.0)
    sim.set_rc(aux1=2000, throttle=1500)
    assert sim.api.set_mode(FlightMode.ALT_HOLD).accepted
    sim.run(1.0)
    sim.hal.rc.lost = True
    sim.run(1.0)
    st = sim.api.status()
    assert st.failsafe == "rc_loss" and st.mode is FlightMode.AUTO_LAND
    sim.run(6.0)
    assert sim.plant.on_ground and not sim.plant.crashed
    assert not sim.api.status().armed
