"""``SimHal.update_slow`` calls the receiver's and the GPS's update only on the frames where
they can act; flown against the full form (all three devices updated every frame) through a
receiver lost and back, SIM_RC_FAIL's no-pulse and neutral modes, the GPS dying, coming back
and sticking, at 100 and 400 Hz: the same receiver frames, fixes, firmware estimates and
plant, frame by frame."""
from __future__ import annotations

import pytest

from fcsim.config import load_vehicle
from fcsim.runner import Simulation
from fcsim.scenario import Scenario, Step


def _scenario() -> Scenario:
    return Scenario("slow-devices", 4.0, (
        Step(200_000, command="force_arm"),
        Step(300_000, rc=((3, 1450),)),
        Step(700_000, rc_lost=True),
        Step(1_000_000, rc_lost=False),
        Step(1_200_000, fault=(("SIM_RC_FAIL", 1),)),
        Step(1_500_000, fault=(("SIM_RC_FAIL", 2),)),
        Step(1_800_000, fault=(("SIM_RC_FAIL", 0), ("SIM_GPS_FAIL", 2))),
        Step(2_410_000, fault=(("SIM_GPS_FAIL", 0),)),               # back between two fixes
        Step(3_000_000, fault=(("SIM_GPS_FAIL", 1),)),               # stuck
        Step(3_500_000, fault=(("SIM_GPS_FAIL", 0),)),
    ))


def _full_form(hal):
    def update_slow():
        hal.rc.update()
        hal.analog.update()
        hal.gps.update()
    return update_slow


@pytest.mark.parametrize("rate", [100, 400])
def test_update_slow_gated_equals_updating_every_device_every_frame(rate):
    vehicle = load_vehicle()
    fast = Simulation(vehicle, seed=3, loop_rate_hz=rate, scenario=_scenario())
    ref = Simulation(vehicle, seed=3, loop_rate_hz=rate, scenario=_scenario())
    ref.hal.update_slow = _full_form(ref.hal)          # the reference: no gating
    rc_frames, fixes, dead_frames = set(), set(), 0
    while fast.clock.now_us() < 4_000_000:
        fast.step_frame()
        ref.step_frame()
        now = fast.clock.now_us()
        assert fast.hal.rc.last_frame_us() == ref.hal.rc.last_frame_us(), now
        assert fast.hal.gps._fix == ref.hal.gps._fix and fast.hal.gps._next_us == ref.hal.gps._next_us, now
        assert fast.hal.gps.latest() == ref.hal.gps.latest(), now
        assert fast.firmware.receiver.rc_lost == ref.firmware.receiver.rc_lost, now
        assert fast.firmware.position_topic.latest == ref.firmware.position_topic.latest, now
        assert fast.plant.x.tobytes() == ref.plant.x.tobytes(), now
        rc_frames.add(fast.hal.rc.last_frame_us())
        if fast.hal.gps._fix is not None:
            fixes.add(fast.hal.gps._fix.timestamp_us)
        dead_frames += fast.hal.gps._fix is None
    assert list(fast.firmware.commander.texts) == list(ref.firmware.commander.texts)
    # the cases were flown: receiver frames stopped and resumed, the fix dropped and came back
    assert 120 < len(rc_frames) < 200 and 12 < len(fixes) < 20 and dead_frames > 0.5 * rate
