"""The firmware tasks' faster Python glue keeps their behaviour.

* ``positional_builder`` builds the same frozen dataclass instances as the class itself;
* settings the tasks now read once per parameter version still follow every ``set``
  (a cache that ignored the version would keep the old value and fail here);
* ``Topic.latest`` is still the last published message.
The bit-identity of whole flights is pinned elsewhere (tests/faults, tests/perf digests).
"""
from __future__ import annotations

import dataclasses
import math

import pytest

from fcsim.config import load_vehicle
from fcsim.runner import Simulation
from firmware_model.bus import Topic
from firmware_model.messages import (
    AltitudeEstimate, AttitudeEstimate, BatteryStatus, FlightMode, ImuSample, MagSample, PositionEstimate,
    new_altitude_estimate, new_attitude_estimate, new_imu_sample, new_mag_sample,
    new_position_estimate, positional_builder,
)
from firmware_model.modes.base import Frame, new_frame
from firmware_model.modules.battery import _new_status
from firmware_model.modules.flight_control import Setpoint
from firmware_model.modules.hover import HoverThrottle
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry

V3 = (0.25, -1.5, 9.75)
I3 = (1, -2, 3)
CASES = [
    (ImuSample, new_imu_sample, (17, V3, V3, (0.0, 0.0, -9.8), I3, I3)),
    (MagSample, new_mag_sample, (18, V3, I3)),
    (AttitudeEstimate, new_attitude_estimate, (19, (1.0, 0.0, 0.0, 0.0), V3, V3)),
    (AltitudeEstimate, new_altitude_estimate, (20, 1.25, -0.5, "rangefinder", True)),
    (PositionEstimate, new_position_estimate, (21, 3.0, -4.0, 0.5, 0.25, False)),
    (Frame, new_frame, (None, 1.0, 0.1, 0.2, None, 0.01)),
    (BatteryStatus, _new_status, (22, 11.1, 4.5, 12.5, 87, 3, True, False)),
]


@pytest.mark.parametrize("cls,build,args", CASES, ids=[c[0].__name__ for c in CASES])
def test_builder_equals_the_dataclass(cls, build, args):
    fast, ref = build(*args), cls(*args)
    assert type(fast) is cls
    assert fast == ref and hash(fast) == hash(ref) and repr(fast) == repr(ref)
    assert dataclasses.astuple(fast) == args
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(fast, dataclasses.fields(cls)[0].name, 0)
    with pytest.raises(TypeError):
        build(*args[:-1])


def test_builder_refuses_post_init():
    @dataclasses.dataclass(frozen=True, slots=True)
    class Checked:
        a: int

        def __post_init__(self):
            pass

    with pytest.raises(TypeError, match="Checked has __post_init__"):
        positional_builder(Checked)


def test_topic_latest_is_the_last_publish():
    t = Topic("att")
    assert t.latest is None
    m = new_mag_sample(5, V3, I3)
    t.publish(m)
    assert t.latest is m and t.timestamp_us == 5 and t.seq == 1


class _Rx:
    joystick_throttle = True


def test_hover_settings_follow_parameter_sets():
    p = ParamRegistry(FIRMWARE_PARAMS)
    h = HoverThrottle(p)
    rx = _Rx()
    assert h.stick_throttle_us(1500, rx) == 1335          # joystick centre = hover
    assert p.set("THR_STICK_CURVE", 2).name == "OK"       # neither: linear
    assert h.stick_throttle_us(1500, rx) == 1500
    assert p.set("THR_STICK_CURVE", 1).name == "OK"
    assert p.set("ALT_HOVER_US", 1400.0).name == "OK"
    assert h.hover_us == 1400.0 and h.stick_throttle_us(1500, rx) == 1400
    top = h.stick_throttle_us(2000, rx)
    assert p.set("THR_MAX", 1800).name == "OK"
    assert h.stick_throttle_us(2000, rx) == 1800 != top
    assert p.set("ALT_HOVER_LEARN", 1).name == "OK"
    h.learn(1500.0, 0.0, 0.0, 1.0)                         # 1 s of a 10 s low-pass
    assert h.value_us == pytest.approx(1400.0 + 100.0 * 0.1)
    assert p.set("ALT_HOVER_LEARN", 0).name == "OK"
    h.learn(1800.0, 0.0, 0.0, 1.0)
    assert h.value_us == pytest.approx(1410.0)             # learning off: unchanged


@pytest.fixture(scope="module")
def sim():
    s = Simulation(load_vehicle(), seed=3)
    s.run(0.5)
    return s


def test_mag_bias_follows_parameter_sets(sim):
    fw = sim.firmware
    assert fw.mag.mag.bias_counts == (0.0, 0.0, 0.0)
    assert fw.params.set("MAG_BIAS_X", 12.0).name == "OK"
    sim.run(0.2)                                           # two 10 Hz mag tasks
    assert fw.mag.mag.bias_counts == (12.0, 0.0, 0.0)
    raw = fw.mag.mag.raw_body
    assert fw.mag.mag.mag_counts[0] == raw[0] + 12.0


@pytest.mark.parametrize("mode", [FlightMode.ATTITUDE, FlightMode.ALT_HOLD])
def test_mode_tilt_limit_follows_parameter_sets(sim, mode):
    fw = sim.firmware
    m = fw.modes[mode]
    cmds = list(fw.receiver.commands_us)
    cmds[0] = 2000                                          # full roll stick: 0.75 rad asked
    fw.receiver.commands_us = cmds
    frame = fw.current_frame()
    sp = Setpoint()
    for deg in (43.0, 10.0, 30.0):
        assert fw.params.set("ATT_MAX_DEG", deg).name == "OK"
        m.run(sp, frame)
        assert sp.roll_rad == pytest.approx(min(0.75, math.radians(deg)))


def test_control_task_follows_hdg_fusion(sim):
    fw = sim.firmware
    fw.heading_fusion.heading_rad = 0.5
    for on in (1, 0, 1):
        assert fw.params.set("HDG_FUSION", on).name == "OK"
        fw._control_task()
        assert fw.control.heading_override_rad == (0.5 if on else None)
