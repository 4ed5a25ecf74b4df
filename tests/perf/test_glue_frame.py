"""The runner's frame glue: its shortcuts give what the full forms give.

* the scenario is applied only from the instant it has work (the next step, a gesture's
  release, every frame of a ramp): the same pulses, receiver loss and flight as applying
  it every frame;
* the plant's NaN check (one dot on a vector of ones) decides as ``isfinite(x.sum())``;
* ``set_pwm_channels``' direct routing equals the per-channel form with its bounds check.
"""
from __future__ import annotations

import math

import numpy as np

from fcsim.config import load_vehicle
from fcsim.runner import Simulation
from fcsim.scenario import Scenario, Step


def _scenario() -> Scenario:
    return Scenario("glue", 3.0, (
        Step(200_000, gesture="arm"),
        Step(900_000, rc=((3, 1300),), ramp_us=400_000),
        Step(1_000_000, rc=((2, 1700), (0, 1400)), ramp_us=150_000),   # overlapping ramps
        Step(1_000_000, rc=((1, 1600),)),                              # two steps at one time
        Step(1_700_000, rc_lost=True),
        Step(2_000_000, rc_lost=False, gesture="disarm"),
        Step(2_600_000, command="arm"),
        Step(2_613_000, rc=((4, 1000),)),                              # between two frames
    ))


def test_scenario_applied_when_due_equals_every_frame():
    vehicle = load_vehicle()
    fast = Simulation(vehicle, seed=4, scenario=_scenario())
    ref = Simulation(vehicle, seed=4, scenario=_scenario())
    calls = 0
    while fast.clock.now_us() < 3_000_000:
        ref._scenario_due_us = 0                    # the reference applies it every frame
        calls += fast.clock.now_us() >= fast._scenario_due_us
        fast.step_frame()
        ref.step_frame()
        assert fast.hal.rc.pulses_us == ref.hal.rc.pulses_us, fast.clock.now_us()
        assert fast.hal.rc.lost == ref.hal.rc.lost
        assert fast.firmware.commander.armed == ref.firmware.commander.armed
    assert fast.plant.x.tobytes() == ref.plant.x.tobytes()
    assert list(fast.firmware.commander.texts) == list(ref.firmware.commander.texts)
    assert fast.hal.rc.pulses_us[:2] == [1400, 1600] and fast.hal.rc.pulses_us[4] == 1000
    assert 40 < calls < 60                         # the ramps' frames and the steps, not all 300


def test_state_finite_decides_as_the_sum():
    sim = Simulation(load_vehicle(), seed=1)
    pl = sim.plant
    x0 = pl.x.copy()
    rng = np.random.default_rng(3)
    try:
        with np.errstate(invalid="ignore", over="ignore"):
            for k in range(400):
                pl.x[:] = rng.standard_normal(len(x0)) * 10.0 ** rng.integers(-3, 300)
                if k % 2:
                    pl.x[int(rng.integers(0, len(x0)))] = (math.nan, math.inf, -math.inf)[k % 3]
                if k % 5 == 0:
                    pl.x[0], pl.x[1] = math.inf, -math.inf
                assert pl.state_finite() == math.isfinite(pl.x.sum()), k
    finally:
        pl.x[:] = x0
    assert pl.state_finite()


def test_set_pwm_channels_routes_as_the_bounds_checked_form():
    sim = Simulation(load_vehicle(), seed=1)
    pl = sim.plant
    pwm_min = pl.cfg.esc.pwm_min_us
    rng = np.random.default_rng(9)
    for n in (8, 6, 4, 3, 1, 0):
        pulses = [int(v) for v in rng.integers(1000, 2001, n)]
        pl.set_pwm_channels(pulses)
        want = [pulses[ch] if ch < n else pwm_min for ch in pl._channel_of_motor]
        assert pl._pwm[:pl.n_motors].tolist() == want, n


def _fault_scenario() -> Scenario:
    return Scenario("glue-faults", 3.0, (
        Step(200_000, command="force_arm"),
        Step(300_000, rc=((3, 1450),)),
        Step(500_000, fault=(("SIM_WIND_TURB", 2.0),)),
        Step(1_200_000, fault=(("SIM_WIND_TURB", 0.0),)),        # a gust left to clear
        Step(1_500_000, fault=(("SIM_GCS_FAIL_S", 0.3),)),       # an outage that ends by itself
        Step(2_000_000, fault=(("SIM_WIND_SPD", 3.0), ("SIM_RNGF_RND", 0.02))),
    ))


def test_first_fault_update_skipped_while_quiet_equals_updating():
    vehicle = load_vehicle()
    fast = Simulation(vehicle, seed=8, scenario=_fault_scenario())
    ref = Simulation(vehicle, seed=8, scenario=_fault_scenario())
    skipped = 0
    while fast.clock.now_us() < 3_000_000:
        ref._faults_quiet_version = -2                # never the registry's: always update
        skipped += fast.params.version == fast._faults_quiet_version
        fast.step_frame()
        ref.step_frame()
        assert fast.plant.x.tobytes() == ref.plant.x.tobytes(), fast.clock.now_us()
        assert fast.faults.link_open() == ref.faults.link_open()
        assert fast.params.get("SIM_GCS_FAIL_S") == ref.params.get("SIM_GCS_FAIL_S")
    assert fast.faults.wind_ned_m_s() == ref.faults.wind_ned_m_s()
    assert 100 < skipped < 290                        # quiet frames skipped, the windy ones not
