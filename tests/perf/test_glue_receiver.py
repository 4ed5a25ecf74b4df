"""The receiver's fixed-point shortcut (a 50 Hz run whose inputs equal those of a run that
changed nothing keeps that run's results) gives what the whole run gives, run by run:
steady sticks, a stick moving, the yaw smoothing settling, receiver loss and return, the
failsafe throttle pulse, RC_CHANNELS_OVERRIDE and MANUAL_CONTROL starting and expiring,
a receiver's neutral failsafe output and a parameter set."""
from __future__ import annotations

import numpy as np

from firmware_model.messages import ManualControl
from firmware_model.modules.receiver import ReceiverModule
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry

NEUTRAL = (1500, 1500, 1500, 950, 1500, 1500, 1500, 1500)


class _Clock:
    def __init__(self) -> None:
        self.t = 0

    def now_us(self) -> int:
        return self.t


class _Rc:
    def __init__(self) -> None:
        self.pulses_us = [1500, 1500, 1500, 1000, 2000, 1000, 1000, 1000]
        self.last = 0
        self.neutral = False

    def channels_us(self):
        return NEUTRAL if self.neutral else self.pulses_us

    def last_frame_us(self) -> int:
        return self.last


class _Hal:
    def __init__(self) -> None:
        self.clock = _Clock()
        self.rc = _Rc()


def _state(r: ReceiverModule) -> tuple:
    return (list(r.commands_us), list(r.raw_us), r.rc_seen, r.rc_lost, r.gcs_controlled,
            r.joystick_throttle, r.rc_present, r.pilot_present)


def test_fixed_point_shortcut_equals_the_whole_run():
    hal, params = _Hal(), ParamRegistry(FIRMWARE_PARAMS)
    fast, ref = ReceiverModule(hal, params), ReceiverModule(hal, params)
    rng = np.random.default_rng(16)
    shortcuts = 0
    for k in range(3000):
        hal.clock.t = k * 20_000
        phase = (k // 100) % 10
        if phase != 3:                                   # phase 3: the receiver stops (loss)
            hal.rc.last = hal.clock.t
        hal.rc.neutral = phase == 7
        if phase == 1 and k % 7 == 0:                    # a stick moving
            hal.rc.pulses_us[int(rng.integers(0, 4))] = int(rng.integers(1000, 2001))
        if phase == 2 and k % 100 == 50:                 # a step on the yaw stick
            hal.rc.pulses_us[2] = int(rng.integers(1000, 2001))
        if phase == 4 and k % 100 == 10:                 # the receiver's failsafe throttle
            hal.rc.pulses_us[3] = 960
        if phase == 5 and k % 100 == 0:
            hal.rc.pulses_us[3] = 1300
            for r in (fast, ref):                        # an override, then it expires
                r.set_override([0, 1600, 0, 0, 0, 0, 0, 0])
        if phase == 6 and k % 100 == 20:
            for r in (fast, ref):
                r.set_manual(ManualControl(hal.clock.t, 100, -200, 500, 50))
        if phase == 8 and k % 100 == 30:                 # an out-of-range pulse is held
            hal.rc.pulses_us[1] = 2500
        if phase == 9 and k % 100 == 40:
            assert params.set("RC_YAW_SMOOTH", float(rng.uniform(0.2, 1.0))).name == "OK"
            assert params.set("FS_RC_TIMEOUT", float(rng.uniform(0.1, 1.0))).name == "OK"
        ref._still_key = None                            # the reference always runs the whole way
        was_key = fast._still_key is not None
        fast.run()
        ref.run()
        shortcuts += was_key and fast._still_key is not None
        assert _state(fast) == _state(ref), k
    assert shortcuts > 1500                              # the shortcut did carry most runs


def test_commands_written_from_outside_are_not_kept():
    hal, params = _Hal(), ParamRegistry(FIRMWARE_PARAMS)
    r = ReceiverModule(hal, params)
    for k in range(40):
        hal.clock.t = hal.rc.last = k * 20_000
        r.run()
    assert r._still_key is not None
    r.commands_us = [2000] * 8
    hal.clock.t = hal.rc.last = 41 * 20_000
    r.run()
    assert r.commands_us[:4] == [1500, 1500, 1499, 1000]     # yaw settles 1 µs short
