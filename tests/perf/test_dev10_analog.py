"""The analog pins sampled per pin group (``SimAnalog.split_pins``) equal every pin sampled
at the first read of any (the readable form).

* Two pin sets on one flying plant, with their own fault states and generators of the same
  seeds, read on random frames in random patterns -- the range finder alone (the altitude
  row's frames), the battery alone, both, an unknown pin, nothing -- through a dead, noisy,
  stuck and biased range finder and a battery-voltage override: the same volts on every
  read and the same deviates drawn.
* A flight through the same faults with a split and an unsplit HAL: the same battery status,
  altitude estimate and plant on every frame.
* (tests/perf/test_glue_analog.py refuses a read after the plant moved on, for either group.)
"""
from __future__ import annotations

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.runner import Simulation
from fcsim.scenario import Scenario, Step
from firmware_model.hal import PIN_BATTERY_A, PIN_BATTERY_V, PIN_RANGEFINDER
from tests.perf.test_glue_analog import paired_pins

PATTERNS = ((), (PIN_RANGEFINDER,), (PIN_BATTERY_V, PIN_BATTERY_A), (PIN_BATTERY_A,),
            (PIN_RANGEFINDER, PIN_BATTERY_V), (PIN_BATTERY_V, PIN_RANGEFINDER, PIN_BATTERY_A),
            (7,), (7, PIN_RANGEFINDER), (PIN_RANGEFINDER, PIN_RANGEFINDER))

SETS = {150: {"SIM_RNGF_FAIL": 2}, 230: {"SIM_RNGF_FAIL": 0, "SIM_RNGF_RND": 0.05},
        330: {"SIM_RNGF_RND": 0.0, "SIM_RNGF_FAIL": 1}, 420: {"SIM_RNGF_FAIL": 0, "SIM_RNGF_BIAS": 0.1},
        500: {"SIM_RNGF_BIAS": 0.0, "SIM_BATT_VOLTAGE": 11.1}, 560: {"SIM_BATT_VOLTAGE": 0.0},
        700: {"SIM_RNGF_FAIL": 2, "SIM_BATT_VOLTAGE": 9.5}, 760: {"SIM_RNGF_FAIL": 0}}


def test_split_pins_equal_every_pin_at_the_first_read():
    rng = np.random.default_rng(13)
    seen = {p: 0 for p in range(len(PATTERNS))}
    battery_only = 0
    def prepare(split, whole):
        assert split.split_pins
        whole.split_pins = False
    for k, sim, split, whole, fa in paired_pins(2200, SETS, prepare=prepare):
        quiet = 900 <= k < 2000                          # a block of unread frames passed over
        j = 0 if quiet else int(rng.integers(0, len(PATTERNS)))
        seen[j] += 1
        for pin in PATTERNS[j]:
            assert split.read_volts(pin) == whole.read_volts(pin), (k, pin)
        if k % 53 == 0 and not quiet:
            assert split.volts == whole.volts, k
        if PIN_RANGEFINDER in PATTERNS[j]:       # both took this frame's deviate: the same one
            assert (split._next_deviate, split._skipped, split._deviates[:3]) == \
                (whole._next_deviate, whole._skipped, whole._deviates[:3]), k
        elif j and 7 not in PATTERNS[j] and k % 53 and not fa.rangefinder_filtered():
            # only the battery read: the range finder's sample (and deviate) still pending
            battery_only += 1
            assert split._pending_us is not None and whole._pending_us is None, k
    assert min(seen.values()) > 50 and battery_only > 50
    assert split.read_volts(PIN_RANGEFINDER) == whole.read_volts(PIN_RANGEFINDER)
    assert split._next_deviate == whole._next_deviate and split._deviates == whole._deviates
    assert sim.plant.position_ned_m[2] < -0.5


def _scenario() -> Scenario:
    return Scenario("dev10-analog", 3.0, (
        Step(200_000, command="force_arm"),
        Step(300_000, rc=((3, 1650),)),
        Step(800_000, rc=((3, 1500),)),
        Step(1_000_000, fault=(("SIM_RNGF_FAIL", 2),)),
        Step(1_300_000, fault=(("SIM_RNGF_FAIL", 0), ("SIM_BATT_VOLTAGE", 10.2))),
        Step(1_700_000, fault=(("SIM_RNGF_RND", 0.05),)),
        Step(2_000_000, fault=(("SIM_RNGF_RND", 0.0), ("SIM_RNGF_FAIL", 1), ("SIM_BATT_VOLTAGE", 0.0))),
        Step(2_400_000, fault=(("SIM_RNGF_FAIL", 0),)),
    ))


@pytest.mark.parametrize("rate", [100, 400])
def test_flight_with_split_pins_equals_the_whole_sample(rate):
    vehicle = load_vehicle()
    a = Simulation(vehicle, seed=8, loop_rate_hz=rate, scenario=_scenario())
    b = Simulation(vehicle, seed=8, loop_rate_hz=rate, scenario=_scenario())
    b.hal.analog.split_pins = False
    heights = set()
    while a.clock.now_us() < 3_000_000:
        a.step_frame()
        b.step_frame()
        now = a.clock.now_us()
        assert a.firmware.battery.status == b.firmware.battery.status, now
        assert a.firmware.altitude_topic.latest == b.firmware.altitude_topic.latest, now
        heights.add(a.firmware.altitude_topic.latest)
    assert a.hal.analog._deviates == b.hal.analog._deviates
    assert a.hal.analog._next_deviate == b.hal.analog._next_deviate
    assert a.plant.x.tobytes() == b.plant.x.tobytes()
    assert len(heights) > 50
