"""The runner's frame tail: the plant's PWM routing and its crash/NaN question.

``Plant.set_pwm_channels`` (the pulses stored through a memoryview of the plant's buffer when
every motor's channel is there) leaves the PWM buffer numpy's per-element stores leave, bit for
bit, and ``crashed_or_not_finite`` (the crash flag read through a memoryview) answers as
``crashed or not state_finite()``: Python ints, floats, numpy scalars and bools as pulses,
channel lists long enough and too short for a motor, a motor map that is not the identity, NaN
and infinities in the state, the crash flag set, clear and NaN.  A flight without a PWM filter
ends where one with a filter that changes nothing does.
"""
from __future__ import annotations

import math

import numpy as np

from fcsim.config import load_vehicle
from fcsim.plant import layout as L
from fcsim.runner import SimOutcome, Simulation
from fcsim.scenario import Scenario, Step


def _pair(name: str = "configs/vehicles/daza-quad.toml"):
    return Simulation(load_vehicle(name), seed=1).plant, Simulation(load_vehicle(name), seed=1).plant


def test_pwm_routing_and_the_crash_question_equal_their_readable_forms():
    a, b = _pair()
    rng = np.random.default_rng(8)
    with np.errstate(invalid="ignore", over="ignore"):
        for k in range(400):
            n = int(rng.integers(0, 10))          # short lists miss some motors' channels
            kind = k % 4
            raw = rng.integers(900, 2100, n)
            pulses = ([int(v) for v in raw] if kind == 0 else [float(v) + 0.25 for v in raw]
                      if kind == 1 else list(raw) if kind == 2 else [bool(v % 2) for v in raw])
            x = rng.standard_normal(len(a.x)) * 10.0 ** rng.integers(-3, 300)
            if k % 3 == 0:
                x[int(rng.integers(0, len(x)))] = (math.nan, math.inf, -math.inf)[k % 9 // 3]
            crash = (0.0, 1.0, 0.0, math.nan, 0.0)[k % 5]
            for pl in (a, b):
                pl.x[:] = x
                pl.y[L.Y_CRASHED] = crash
            for i, ch in enumerate(a._channel_of_motor):   # numpy's stores, the readable routing
                a._pwm[i] = pulses[ch] if ch < len(pulses) else a.cfg.esc.pwm_min_us
            want = a.crashed or not a.state_finite()
            b.set_pwm_channels(pulses)
            got = b.crashed_or_not_finite()
            assert got == want, k
            assert a._pwm.tobytes() == b._pwm.tobytes(), (k, pulses)


def test_pwm_routing_follows_a_permuted_motor_map():
    a, b = _pair()
    # daza-quad maps motors to channels 0, 3, 1, 2 (not the identity): every motor its own pulse
    assert [ch for _, ch in b._motor_channels] != sorted(ch for _, ch in b._motor_channels)
    pulses = [1100, 1200, 1300, 1400, 1500, 1600, 1700, 1800]
    for i, ch in enumerate(a._channel_of_motor):
        a._pwm[i] = pulses[ch]
    b.set_pwm_channels(pulses)
    assert b.crashed_or_not_finite() is False
    assert b._pwm.tolist()[:4] == [float(pulses[ch]) for _, ch in b._motor_channels]
    assert a._pwm.tobytes() == b._pwm.tobytes()


class _Identity:
    """A PWM filter that changes nothing (its frames hand the plant a list copy of the pulses)."""

    def __call__(self, pulses):
        return pulses


def _fly(filtered: bool):
    steps = (Step(t_us=200_000, command="force_arm"), Step(t_us=300_000, command="takeoff", value=3.0))
    sim = Simulation(load_vehicle(), seed=3, scenario=Scenario("glue8", 4.0, steps))
    if filtered:
        sim.pwm_filters.append(_Identity())
    out = sim.run()
    return sim, out


def test_flight_without_a_filter_equals_the_filtered_path():
    fast, out_fast = _fly(False)
    ref, out_ref = _fly(True)
    assert out_fast is out_ref is SimOutcome.COMPLETE
    assert fast.plant._buf.tobytes() == ref.plant._buf.tobytes()
    assert fast.hal.pwm.pulses_us == ref.hal.pwm.pulses_us
    assert -fast.plant.x[L.X_PD] > 1.0             # it flew: the pulses reached the motors


def _after_tick(sim: Simulation, setter, value: float) -> None:
    """Call ``setter(value)`` (a plant output or state) after the firmware's next tick (the instant
    between the tick and the frame tail's question)."""
    tick = sim.firmware.tick

    def tick_then_set():
        tick()
        setter(value)
    sim.firmware.tick = tick_then_set


def test_nan_and_crash_outcomes_of_the_frame_tail():
    sim = Simulation(load_vehicle(), seed=1)
    assert sim.step_frame() is SimOutcome.RUNNING
    _after_tick(sim, lambda v: sim.plant.x.__setitem__(L.X_VN, v), math.nan)
    assert sim.step_frame() is SimOutcome.NAN and sim.crash is None
    sim = Simulation(load_vehicle(), seed=1)
    assert sim.step_frame() is SimOutcome.RUNNING
    _after_tick(sim, lambda v: sim.plant.y.__setitem__(L.Y_CRASHED, v), 1.0)
    assert sim.step_frame() is SimOutcome.CRASHED and sim.crash is not None
