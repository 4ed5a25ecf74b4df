"""The slow devices' next-due plan and the plant's state read through memoryviews.

* ``SimHal.update_slow`` asks one comparison (the earliest instant the receiver or the GPS
  has work) and the fault state's ``gps_epoch``; ``gps_epoch`` moves exactly when
  ``gps_dead`` changes its answer.  Flown against the full form (every device updated on
  every frame) through receiver loss, SIM_RC_FAIL, the GPS dying between two fixes and on a
  fix's frame, sticking, coming back, and a reboot, at 100 and 400 Hz: the same receiver
  frames, fixes, estimates and plant, frame by frame.
* The analog pins and the GPS read the plant's slots through ``Plant.x_mv`` / ``y_mv``:
  the values ``ndarray.item`` gives, bit for bit, on -0.0, subnormals, huge values, NaN and
  infinities.
"""
from __future__ import annotations

import math
import struct

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.faults import SimFaults
from fcsim.runner import Simulation
from fcsim.scenario import Scenario, Step
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry
from tests.perf.test_glue7_slow_devices import _full_form   # the reference: every device, every frame


def test_gps_epoch_moves_exactly_when_gps_dead_changes():
    params = ParamRegistry(tuple(FIRMWARE_PARAMS) + SIM_PARAMS)
    f = SimFaults(params, np.random.default_rng(1))
    f.update(0)
    t, dead, epoch = 0, f.gps_dead(), f.gps_epoch
    for value in (0, 1, 2, 2, 1, 0, 2, 0, 0, 1, 1, 2):
        params.set("SIM_GPS_FAIL", value)
        params.set("SIM_RNGF_RND", 0.1 * value)        # other changes move the registry too
        t += 10_000
        f.update(t)
        assert (f.gps_epoch != epoch) == (f.gps_dead() != dead), value
        assert f.gps_dead() == (value == 2)
        dead, epoch = f.gps_dead(), f.gps_epoch


def _scenario() -> Scenario:
    return Scenario("glue9-slow", 4.5, (
        Step(200_000, command="force_arm"),
        Step(300_000, rc=((3, 1450),)),
        Step(650_000, rc_lost=True),
        Step(905_000, rc_lost=False),
        Step(1_200_000, fault=(("SIM_RC_FAIL", 1),)),
        Step(1_410_000, fault=(("SIM_RC_FAIL", 2),)),
        Step(1_600_000, fault=(("SIM_RC_FAIL", 0), ("SIM_GPS_FAIL", 2))),   # on a fix's frame
        Step(1_890_000, fault=(("SIM_GPS_FAIL", 0),)),                       # between fixes
        Step(2_130_000, fault=(("SIM_GPS_FAIL", 2),)),
        Step(2_150_000, fault=(("SIM_GPS_FAIL", 0),)),                       # a short outage
        Step(2_700_000, fault=(("SIM_GPS_FAIL", 1),)),                       # stuck
        Step(3_050_000, fault=(("SIM_GPS_FAIL", 0),)),
        Step(3_300_000, command="disarm"),
    ))


@pytest.mark.parametrize("rate", [100, 400])
def test_update_slow_planned_equals_every_device_every_frame(rate):
    vehicle = load_vehicle()
    fast = Simulation(vehicle, seed=4, loop_rate_hz=rate, scenario=_scenario())
    ref = Simulation(vehicle, seed=4, loop_rate_hz=rate, scenario=_scenario())
    ref.hal.update_slow = _full_form(ref.hal)
    planned = skipped = 0
    rebooted = False
    while fast.clock.now_us() < 4_500_000:
        if not rebooted and fast.clock.now_us() >= 3_600_000:   # disarmed: a reboot mid-plan
            assert fast.api.reboot().accepted and ref.api.reboot().accepted
            rebooted = True
        due, epoch = fast.hal._slow_due_us, fast.hal._gps_epoch
        fast.step_frame()
        ref.step_frame()
        now = fast.clock.now_us()
        planned += 1
        skipped += now < due and epoch == fast.faults.gps_epoch
        assert fast.hal.rc.last_frame_us() == ref.hal.rc.last_frame_us(), now
        assert fast.hal.gps._fix == ref.hal.gps._fix and fast.hal.gps._next_us == ref.hal.gps._next_us, now
        assert fast.hal.gps.latest() == ref.hal.gps.latest(), now
        assert fast.firmware.receiver.rc_lost == ref.firmware.receiver.rc_lost, now
        assert fast.firmware.position_topic.latest == ref.firmware.position_topic.latest, now
        assert fast.plant.x.tobytes() == ref.plant.x.tobytes(), now
    assert rebooted and fast.reboots == ref.reboots == 1
    assert list(fast.firmware.commander.texts) == list(ref.firmware.commander.texts)
    # frames between receiver frames took the one comparison (every other frame at 100 Hz, 7 of
    # 8 at 400 Hz, none while the receiver or the GPS is out); the others did the work
    assert (0.3 if rate == 100 else 0.6) * planned < skipped < planned


def test_state_memoryviews_read_what_item_reads():
    sim = Simulation(load_vehicle(), seed=1)
    pl = sim.plant
    rng = np.random.default_rng(9)
    specials = (0.0, -0.0, 5e-324, -2.2e-308, 1.7976931348623157e308, -1e300, math.nan,
                math.inf, -math.inf)
    for k in range(50):
        x = rng.standard_normal(len(pl.x)) * 10.0 ** rng.integers(-300, 300)
        y = rng.standard_normal(len(pl.y))
        for i in range(0, len(x), 3):
            x[i] = specials[(i + k) % len(specials)]
        y[k % len(y)] = specials[k % len(specials)]
        pl.x[:] = x
        pl.y[:] = y
        for arr, mv in ((pl.x, pl.x_mv), (pl.y, pl.y_mv)):
            for i in range(len(arr)):
                a, b = arr.item(i), mv[i]
                assert type(a) is type(b) is float
                assert struct.pack("<d", a) == struct.pack("<d", b), (k, i)
    pl.reset()                    # in place: the views stay the plant's state
    assert pl.x_mv.obj is not None and pl.x_mv[2] == pl.x.item(2)
