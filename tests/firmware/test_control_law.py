"""control_law.control_step (Python and compiled) inside FlightControl equals the readable
cascade (update_pid, motor_outputs) bit for bit over random frames: rate and angle modes,
saturation, the low-stick rule, heading hold (fcsim's in the law, AeroQuad's timed capture
in Python), altitude hold with its throttle floor and ceiling, parameter changes."""
from __future__ import annotations

import math

import numpy as np
import pytest

from firmware_model.messages import AttitudeEstimate
from firmware_model.modules.flight_control import FlightControl, Setpoint
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry
from tests.firmware.law_variants import VARIANTS, bits, hook


class _Clock:
    def __init__(self):
        self.t_us = 0

    def now_us(self):
        return self.t_us


class _Pwm:
    def __init__(self):
        self.out = None

    def write_us(self, pulses_us):
        self.out = list(pulses_us)


class _Hal:
    def __init__(self):
        self.clock, self.pwm = _Clock(), _Pwm()


def _state(fc: FlightControl, hal: _Hal):
    pids = [v for s in fc.pid.values() for v in (s.integrated_error, s.last_measurement, s.previous_time_us)]
    return (hal.pwm.out, fc.motors_us, bits(fc.axis_cmd), fc.in_flight, fc.throttle_us,
            bits(pids), fc.hold_heading_rad, fc.altitude_target_m)


def _random_frame(rng, sp: Setpoint, k: int):
    u = lambda a, b: float(rng.uniform(a, b))      # noqa: E731
    sp.rate_mode = k % 7 < 3
    sp.rates_rad_s = (u(-3, 3), u(-3, 3), u(-2, 2)) if sp.rate_mode else None
    sp.roll_rad, sp.pitch_rad = u(-0.6, 0.6), u(-0.6, 0.6)
    sp.yaw_rate_rad_s = u(-0.2, 0.2) if k % 3 else 0.0
    sp.yaw_rad = u(-math.pi, math.pi) if k % 11 == 0 else None
    sp.throttle_us = int(rng.integers(1000, 2000))
    sp.altitude_m = u(0, 5) if k % 5 == 0 else None
    sp.climb_m_s = u(-1, 1)
    e = (u(-0.8, 0.8), u(-0.8, 0.8), u(-math.pi, math.pi))
    att = AttitudeEstimate(k * 10_000, (1.0, 0.0, 0.0, 0.0), e, (u(-4, 4), u(-4, 4), u(-4, 4)))
    stick = None if k % 4 else int(rng.integers(1000, 1300))
    return att, u(0, 5), u(-2, 2), stick


@pytest.mark.parametrize("variant", VARIANTS)
def test_control_law_equals_the_readable_cascade_bit_for_bit(variant):
    rng = np.random.default_rng(33)
    params = ParamRegistry(FIRMWARE_PARAMS)
    hal_ref, hal_law = _Hal(), _Hal()
    ref, law = FlightControl(hal_ref, params), FlightControl(hal_law, params, compile=hook(variant))
    assert law._law is not None and ref._law is None
    sp_ref, sp_law = Setpoint(), Setpoint()
    saturated = low_stick = floor = ceiling = 0
    for k in range(1, 3000):
        if k % 500 == 0:                       # a parameter change mid-flight re-reads the gains
            params.set("RATE_RLL_P", float(rng.uniform(50, 300)))
            params.set("MOT_YAW_DIR", -1 if k % 1000 else 1)
            params.set("HDG_CAPTURE_MS", 0.0 if k % 1500 else 500.0)
        if k == 2000:                          # wide altitude terms: the 1000 µs floor and THR_MAX
            params.set("ALT_LIMIT_US", 500.0)
            params.set("THR_MAX", 1400)
        if k % 900 == 0:                       # disarm, then arm again
            for fc in (ref, law):
                fc.reset_flight()
                fc.zero_integrals()
        hal_ref.clock.t_us = hal_law.clock.t_us = k * 10_000 + int(rng.integers(0, 3)) * 1000
        state = rng.bit_generator.state
        att, h, climb, stick = _random_frame(rng, sp_ref, k)
        rng.bit_generator.state = state
        _random_frame(rng, sp_law, k)
        armed = k % 97 != 0
        ref.run(armed, sp_ref, att, h, climb, stick_us=stick)
        law.run(armed, sp_law, att, h, climb, stick_us=stick)
        assert _state(law, hal_law) == _state(ref, hal_ref), k
        saturated += max(ref.motors_us) == params.get("MOT_MAX")
        low_stick += armed and stick is not None and max(ref.motors_us) == ref.limits.min_armed_us
        alt_hold = armed and sp_ref.altitude_m is not None
        floor += alt_hold and ref.throttle_us == 1000
        ceiling += alt_hold and ref.throttle_us == params.get("THR_MAX")
    assert saturated > 50 and low_stick > 50            # both limit paths were exercised
    assert floor > 5 and ceiling > 5                    # and both ends of the altitude hold's throttle
