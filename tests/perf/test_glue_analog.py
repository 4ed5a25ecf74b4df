"""The analog pins sampled when first read give what sampling every frame gives.

Two pin sets on one flying plant, each with its own fault state and generator of the same
seeds: one as the HAL builds it (taken at the first read while the fault state passes the
range finder's voltage through), one told the filter is always on (so it samples every
frame, the per-frame form).  Read on random frames (none, one or several reads), through
a dead, noisy, stuck and biased range finder and a battery-voltage override, and across
more than a block of unread frames."""
from __future__ import annotations

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.faults import SimFaults
from fcsim.hal_sim import SimAnalog
from fcsim.runner import Simulation
from fcsim.scenario import load_scenario
from firmware_model.hal import PIN_BATTERY_A, PIN_BATTERY_V, PIN_RANGEFINDER
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry

PINS = (PIN_BATTERY_V, PIN_BATTERY_A, PIN_RANGEFINDER, 7)


class _EveryFrame:
    """A fault state that claims its range-finder filter is always on."""

    def __init__(self, inner: SimFaults) -> None:
        self._inner = inner

    def rangefinder_filtered(self) -> bool:
        return True

    def __getattr__(self, name):
        return getattr(self._inner, name)


def _faults():
    params = ParamRegistry(tuple(FIRMWARE_PARAMS) + SIM_PARAMS)
    return params, SimFaults(params, np.random.default_rng(77))


#: frame -> SIM_ sets
SETS = {150: {"SIM_RNGF_FAIL": 2}, 230: {"SIM_RNGF_FAIL": 0, "SIM_RNGF_RND": 0.05},
        330: {"SIM_RNGF_RND": 0.0, "SIM_RNGF_FAIL": 1}, 420: {"SIM_RNGF_FAIL": 0, "SIM_RNGF_BIAS": 0.1},
        500: {"SIM_RNGF_BIAS": 0.0, "SIM_BATT_VOLTAGE": 11.1}, 560: {"SIM_BATT_VOLTAGE": 0.0}}


def paired_pins(frames: int, sets: dict, wrap_b=lambda faults: faults, prepare=None):
    """Two pin sets on one take-off and hover, each with its own fault state (``wrap_b`` wraps
    the second's) and a generator of the same seed; ``prepare(a, b)`` before the first frame.
    Yields ``(k, sim, a, b, fault_a)`` after frame k's ``sets`` were applied to both fault
    states and both pin sets updated."""
    vehicle = load_vehicle()
    sim = Simulation(vehicle, seed=2, scenario=load_scenario("configs/scenarios/takeoff-hover.toml"))
    rf = vehicle.sensors.rangefinder
    (pa, fa), (pb, fb) = _faults(), _faults()
    a = SimAnalog(sim.plant, np.random.default_rng(5), rf.noise_m, rf.max_range_m, fa)
    b = SimAnalog(sim.plant, np.random.default_rng(5), rf.noise_m, rf.max_range_m, wrap_b(fb))
    if prepare is not None:
        prepare(a, b)
    for k in range(frames):
        sim.step_frame()
        for name, value in sets.get(k, {}).items():
            assert pa.set(name, value).name == "OK" and pb.set(name, value).name == "OK"
        now = sim.clock.now_us()
        fa.update(now)
        fb.update(now)
        a.update()
        b.update()
        yield k, sim, a, b, fa


def test_pins_read_lazily_equal_the_per_frame_samples():
    rng = np.random.default_rng(12)
    reads = 0
    for k, sim, lazy, every, _ in paired_pins(2400, SETS, _EveryFrame):
        quiet = 1000 <= k < 2200                           # 1200 unread frames: a block passed over
        for _ in range(0 if quiet else int(rng.choice([0, 0, 0, 1, 2]))):
            pin = PINS[int(rng.integers(0, len(PINS)))]
            assert lazy.read_volts(pin) == every.read_volts(pin), (k, pin)
            reads += 1
        if k % 97 == 0 and not quiet:
            assert lazy.volts == every.volts, k
    assert reads > 300
    assert lazy.read_volts(PIN_RANGEFINDER) == every.read_volts(PIN_RANGEFINDER)  # the last one taken
    assert lazy._next_deviate == every._next_deviate and lazy._deviates == every._deviates
    assert sim.plant.position_ned_m[2] < -0.5              # it flew: the sonar saw heights


@pytest.mark.parametrize("pin", [PIN_RANGEFINDER, PIN_BATTERY_V])
def test_a_read_after_the_plant_moved_on_is_refused(pin):
    """For either pin group (the range finder's, the battery's)."""
    sim = Simulation(load_vehicle(), seed=2)
    sim.step_frame()                    # the frame's sample is taken by the firmware's reads
    sim.hal.analog.update()             # a new one is due ...
    sim.plant.advance(1)                # ... and the plant moves past it unread
    with pytest.raises(RuntimeError, match="SimAnalog: pins read after the plant moved"):
        sim.hal.analog.read_volts(pin)
