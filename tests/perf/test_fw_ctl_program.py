"""A mode's program in the control law's call flies the mode's own ``run`` bit for bit.

fcsim's ALT_HOLD (``ALT_HOLD_TYPE`` 0), RATE and ATTITUDE hand their per-frame setpoint
arithmetic to the control law (``Mode.program``; ``FlightControl.fly_alt_hold`` and
``fly_sticks``), which the control task calls instead of the mode's ``run``, a Frame and
``FlightControl.run`` while the mode, the parameter version and the vehicle's state
allow.  Each flight here runs three ways: the readable classes (``compile=None``), the
compiled laws without programs (the mode's ``run`` every frame) and the compiled laws
with them; every frame's plant state, PWM, setpoint, PID states, heading hold, altitude
target, hover throttle, mode and failsafe must be equal to the last bit.  The flights
cover the stick in and out of the dead band, tilt saturation, a yaw stick re-capturing
the heading, mode switches between ALT_HOLD, RATE and ATTITUDE, parameter sets
mid-flight, the battery failsafe (FS_BAT_ACTION 1: the throttle ceiling in ATTITUDE,
then ALT_HOLD with it latched), the receiver lost (AUTO_LAND), a disarm and re-arm in
ALT_HOLD, and the settings that keep or refuse a program (HDG_CAPTURE_MS > 0,
HDG_FUSION 1, HDG_HOLD 0, no hover learning, ALT_HOLD_TYPE 1, THR_STICK_CURVE 1).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import fcsim.runner as runner
from fcsim.config import load_vehicle
from fcsim.firmware_jit import njit_law
from fcsim.plant import jit
from fcsim.scenario import load_scenario
from firmware_model.modules.flight_control import FlightControl

pytestmark = pytest.mark.skipif(not jit._enabled(), reason="FCSIM_JIT=0: no compiled laws to compare")

_HEAD = """
schema = "fcsim.scenario/1"
name = "fw-ctl-program"
duration_s = 30.0
[[steps]]
t_s = 2.5
command = "arm"
[[steps]]
t_s = 2.6
command = "takeoff"
value = 1.0
[[steps]]
t_s = 5.0
rc = { aux1 = 2000, throttle = 1500 }
[[steps]]
t_s = 5.1
command = "mode"
value = "ALT_HOLD"
"""

#: ALT_HOLD with the sticks in and out of the dead band, saturated, a mode switch and back,
#: then the battery failsafe: the ceiling in ATTITUDE, then ALT_HOLD with it latched
FLIGHT = _HEAD + """
[[steps]]
t_s = 5.6
rc = { throttle = 1650, roll = 2000 }
[[steps]]
t_s = 6.2
rc = { throttle = 1570, roll = 1500, pitch = 1000 }
[[steps]]
t_s = 6.8
rc = { throttle = 1380, pitch = 1500, yaw = 1700 }
[[steps]]
t_s = 7.4
rc = { throttle = 1430, yaw = 1500 }
[[steps]]
t_s = 8.0
command = "mode"
value = "ATTITUDE"
[[steps]]
t_s = 8.6
command = "mode"
value = "ALT_HOLD"
[[steps]]
t_s = 9.2
rc = { throttle = 1500, yaw = 1420 }
[[steps]]
t_s = 9.4
rc = { yaw = 1500 }
[[steps]]
t_s = 9.6
command = "mode"
value = "RATE"
[[steps]]
t_s = 9.7
rc = { roll = 1540, yaw = 1450 }
[[steps]]
t_s = 9.9
rc = { roll = 1500, yaw = 1500 }
[[steps]]
t_s = 10.0
command = "mode"
value = "ATTITUDE"
[[steps]]
t_s = 10.1
rc = { throttle = 1400 }
[[steps]]
t_s = 10.4
fault = { SIM_BATT_VOLTAGE = 6.0 }
[[steps]]
t_s = 12.0
command = "mode"
value = "ALT_HOLD"
[[steps]]
t_s = 12.6
rc = { throttle = 1700 }
"""

#: ALT_HOLD, then the receiver lost (RC failsafe), then back, disarm and re-arm in ALT_HOLD
RC_LOST = _HEAD + """
[[steps]]
t_s = 6.0
rc = { roll = 1600, yaw = 1600 }
[[steps]]
t_s = 6.5
rc_lost = true
[[steps]]
t_s = 7.5
rc_lost = false
[[steps]]
t_s = 8.0
rc = { roll = 1500, yaw = 1500 }
[[steps]]
t_s = 8.5
command = "mode"
value = "ALT_HOLD"
[[steps]]
t_s = 9.0
command = "disarm"
[[steps]]
t_s = 9.2
rc = { throttle = 1000 }
[[steps]]
t_s = 9.5
command = "arm"
[[steps]]
t_s = 10.0
rc = { throttle = 1800 }
"""

#: parameter sets mid-flight (sim time s, name, value)
PARAM_SETS = ((5.8, "ALT_RATE_M_S", 0.9), (6.3, "ATT_MAX_DEG", 20.0), (7.1, "RATE_RLL_P", 130.0),
              (7.6, "ALT_HOVER_LEARN", 0), (9.0, "ALT_HOVER_LEARN", 1), (9.3, "HDG_HOLD", 0),
              (9.5, "HDG_HOLD", 1))


def _row(sim) -> np.ndarray:
    fw = sim.firmware
    c, sp = fw.control, fw.setpoint
    pid = [v for name in c.pid for v in (c.pid[name].integrated_error, c.pid[name].last_measurement,
                                         c.pid[name].previous_time_us)]
    opt = [v for x in (c.hold_heading_rad, c.altitude_target_m, c.heading_override_rad, c.hover_us,
                       sp.altitude_m, sp.yaw_rad)
           for v in ((0.0, 0.0) if x is None else (1.0, x))]
    return np.array([*sim.plant.x, *sim.hal.pwm.pulses_us, *c.motors_us, *c.axis_cmd, c.in_flight,
                     c.throttle_us, fw.hover.value_us, sp.roll_rad, sp.pitch_rad, sp.yaw_rate_rad_s,
                     sp.throttle_us, sp.climb_m_s, sp.rate_mode, sp.rates_rad_s is None, *pid, *opt,
                     list(type(fw.commander.mode)).index(fw.commander.mode), fw.commander.armed,
                     hash(fw.commander.failsafe) & 0xFFFF], dtype=float)


def _fly(tmp_path, monkeypatch, scenario: str, compile_hook, programs: bool, params=(), until_s=13.5):
    path = tmp_path / "ctl.toml"
    path.write_text(scenario)
    monkeypatch.setattr(runner, "firmware_compiler", lambda: compile_hook)
    if not programs:
        monkeypatch.setattr(FlightControl, "law_programs", lambda self: False)
    calls = [0, 0]
    fly, sticks = FlightControl.fly_alt_hold, FlightControl.fly_sticks

    def counted(self, *a):
        calls[0] += 1
        return fly(self, *a)

    def counted_sticks(self, *a):
        calls[1] += 1
        return sticks(self, *a)
    monkeypatch.setattr(FlightControl, "fly_alt_hold", counted)
    monkeypatch.setattr(FlightControl, "fly_sticks", counted_sticks)
    try:
        sim = runner.Simulation(load_vehicle(), seed=11, scenario=load_scenario(path))
        fw = sim.firmware
        for name, value in params:
            assert fw.params.set(name, value).name == "OK"
        sets, rows, modes = list(PARAM_SETS), [], set()
        while sim.time_s < until_s:
            while sets and sim.time_s >= sets[0][0]:
                _, name, value = sets.pop(0)
                assert fw.params.set(name, value).name == "OK"
            sim.step_frame()
            rows.append(_row(sim))
            modes.add((fw.commander.mode.name, fw.commander.failsafe))
    finally:
        monkeypatch.undo()
    return np.array(rows), calls, modes


def _same(a: np.ndarray, b: np.ndarray) -> None:
    assert a.shape == b.shape
    bad = np.argwhere(a.view(np.int64) != b.view(np.int64))     # bits: -0.0 is not 0.0
    assert bad.size == 0, f"first difference at frame {bad[0][0]}, column {bad[0][1]}"


@pytest.mark.parametrize("scenario", ["flight", "rc_lost"])
def test_the_programs_fly_the_modes_run_bit_for_bit(tmp_path, monkeypatch, scenario):
    text = FLIGHT if scenario == "flight" else RC_LOST
    fast, calls, modes = _fly(tmp_path, monkeypatch, text, njit_law, True)
    law, none_calls, _ = _fly(tmp_path, monkeypatch, text, njit_law, False)
    ref, ref_calls, _ = _fly(tmp_path, monkeypatch, text, None, True)
    assert none_calls == [0, 0] and ref_calls == [0, 0]
    assert calls[0] > 250                                    # the program flew most ALT_HOLD frames
    if scenario == "flight":
        assert calls[1] > 150                                # and RATE / ATTITUDE frames
        assert {("ALT_HOLD", None), ("ATTITUDE", "battery"), ("ALT_HOLD", "battery")} <= modes
    else:
        assert ("AUTO_LAND", "rc_loss") in modes and ("ALT_HOLD", None) in modes
    assert np.ptp(fast[:, 2]) > 0.3                          # it climbed and descended
    _same(fast, law)
    _same(fast, ref)


@pytest.mark.parametrize("params, flies", [
    # AeroQuad's timed capture: run(), but for the 0.2 s of HDG_HOLD 0 in PARAM_SETS (9.3-9.5 s)
    ((("HDG_CAPTURE_MS", 500.0), ("PID_STALE_DT", 1)), "hdg_hold_0"),
    ((("HDG_FUSION", 1),), True),
    ((("HDG_HOLD", 0), ("ALT_HOVER_LEARN", 0)), True),
    ((("ALT_HOLD_TYPE", 1),), False),                             # AeroQuad's hold: its run()
    ((("THR_STICK_CURVE", 1),), True),        # RATE / ATTITUDE: the stick centred on hover, their run()
])
def test_the_programs_under_other_settings_bit_for_bit(tmp_path, monkeypatch, params, flies):
    fast, calls, _ = _fly(tmp_path, monkeypatch, FLIGHT, njit_law, True, params, until_s=10.5)
    ref, _, _ = _fly(tmp_path, monkeypatch, FLIGHT, None, True, params, until_s=10.5)
    if flies == "hdg_hold_0":
        assert 10 <= calls[0] <= 25
    else:
        assert (calls[0] > 150) if flies else (calls[0] == 0)
    _same(fast, ref)


@pytest.mark.parametrize("mode", ["ALT_HOLD", "ATTITUDE", "RATE"])
@pytest.mark.parametrize("variant", ["python", "numba"])
def test_the_programs_equal_the_modes_arithmetic_and_run_over_random_frames(variant, mode):
    """Random sticks (the dead band's edges, saturated tilt, a 0 limit, THR_MAX), attitudes,
    heights, heading fusion, hover learning on and off, a held heading or none, disarm and
    re-arm: ``fly_alt_hold`` against ``stick_setpoint`` + ``hold_altitude`` +
    ``FlightControl.run``, ``fly_sticks`` against ``stick_setpoint`` + ``FlightControl.run``."""
    from firmware_model.lib import control_law as CL
    from types import SimpleNamespace

    from firmware_model.messages import AttitudeEstimate, FlightMode
    from firmware_model.modes.alt_hold import hold_altitude
    from firmware_model.modes.base import new_frame
    from firmware_model.modules.flight_control import Setpoint, stick_setpoint
    from firmware_model.modules.hover import HoverThrottle
    from firmware_model.param_defs import FIRMWARE_PARAMS
    from firmware_model.params import ParamRegistry
    from tests.firmware.law_variants import bits, hook
    from tests.firmware.test_control_law import _Hal, _state

    rng = np.random.default_rng(21)
    params = ParamRegistry(FIRMWARE_PARAMS)
    hal_ref, hal_law = _Hal(), _Hal()
    ref, law = FlightControl(hal_ref, params), FlightControl(hal_law, params, compile=hook(variant))
    hov_ref, hov_law = HoverThrottle(params), HoverThrottle(params)
    sp_ref, sp_law = Setpoint(), Setpoint()
    edges = (1409, 1410, 1411, 1589, 1590, 1591, 1500, 1000, 2000)
    fm = FlightMode[mode]
    alt_hold = fm is FlightMode.ALT_HOLD
    kind = {"ALT_HOLD": CL.PROG_ALT_HOLD, "ATTITUDE": CL.PROG_ATTITUDE, "RATE": CL.PROG_RATE}[mode]
    stick_mode = FlightMode.ATTITUDE if alt_hold else fm

    def reference(fc, sp, hv, cmds, att, height, climb, dt):
        stick_setpoint(sp, cmds, stick_mode, math.radians(params.get("ATT_MAX_DEG")))
        if alt_hold:
            hold_altitude(SimpleNamespace(control=fc, params=params), sp, cmds[3],
                          new_frame(att, height, climb, att.euler_rad[2], None, dt), params.get("ALT_RATE_M_S"))
        fc.hover_us = hv.hover_us
        fc.run(True, sp, att, height, climb, cmds[3], hv if alt_hold else None, dt)
    prog, climbs = None, set()
    for k in range(1, 2500):
        if k % 400 == 0:                      # a parameter set: the next program is a new tuple
            params.set("ATT_MAX_DEG", (0.0, 20.0, 45.0)[k // 400 % 3])
            params.set("ALT_HOVER_LEARN", k // 400 % 2)
            params.set("HDG_HOLD", 0 if k % 1200 == 0 else 1)
            params.set("THR_MAX", 1800 if k % 800 else 2000)
            prog = None
        if k % 700 == 0:                      # disarm, then arm again
            for fc in (ref, law):
                fc.reset_flight()
                fc.zero_integrals()
        hal_ref.clock.t_us = hal_law.clock.t_us = k * 10_000 + int(rng.integers(0, 3)) * 1000
        cmds = [int(v) for v in rng.integers(1000, 2001, 8)]
        cmds[3] = edges[k % len(edges)] if k % 3 else cmds[3]
        if k % 13 == 0:
            cmds[0] = cmds[1] = cmds[2] = 1500
        e = tuple(float(v) for v in rng.uniform(-0.5, 0.5, 3))
        att = AttitudeEstimate(k * 10_000, (1.0, 0.0, 0.0, 0.0), e, tuple(float(v) for v in rng.normal(0, 1, 3)))
        height, climb = float(rng.uniform(0, 5)), float(rng.normal(0, 0.1))
        heading = float(rng.uniform(-3, 3)) if k % 5 == 0 else None
        dt = 0.01
        if k % 17 == 0:                       # no target held: the frame's height becomes it
            ref.altitude_target_m = law.altitude_target_m = None
        ref.heading_override_rad = law.heading_override_rad = heading
        if prog is None:
            # the frame the mode's run flies (the task's slow path): both take it
            for fc, sp, hv in ((ref, sp_ref, hov_ref), (law, sp_law, hov_law)):
                reference(fc, sp, hv, cmds, att, height, climb, dt)
            prog = (kind, hov_law.learning() if alt_hold else False, math.radians(params.get("ATT_MAX_DEG")),
                    params.get("ALT_RATE_M_S") if alt_hold else 0.0, False)
        else:
            reference(ref, sp_ref, hov_ref, cmds, att, height, climb, dt)
            fly = law.fly_alt_hold if alt_hold else law.fly_sticks
            fly(sp_law, cmds, att, height, climb, heading, hov_law, prog, dt)
        climbs.add(sp_ref.climb_m_s)
        assert all(type(v) is int for v in (*law.motors_us, *hal_law.pwm.out, law.throttle_us)), k
        assert _state(law, hal_law) == _state(ref, hal_ref), k
        assert bits([hov_law.value_us, law.hover_us]) == bits([hov_ref.value_us, ref.hover_us]), k
        for name in Setpoint.__slots__:
            a, b = getattr(sp_ref, name), getattr(sp_law, name)
            assert type(a) is type(b) and (bits(a) == bits(b) if isinstance(a, float) else a == b), (k, name)
    assert len(climbs) == (3 if alt_hold else 1)   # climbing, holding and descending were flown
