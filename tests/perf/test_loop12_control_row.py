"""The control row where it runs alone (``FastLoop.control``: every 100 Hz frame, 2 of 8 at
400 Hz) flies what ``Firmware._control_task`` flies, bit for bit.

The chain11 flight (tests/perf/test_chain11_fast_loop.py: AUTO_TAKEOFF, ALT_HOLD, ATTITUDE, RATE
with mode changes, parameter sets mid-flight, an IMU NACK, a calibration, a disarm and a reboot,
a ground station on a loopback link) runs twice in one process with the fused runs on,
``Firmware.fast_control`` True and False; every frame's plant state, PWM, law buffers, published
messages, setpoint, hover value, motors, run counts and MAVLink bytes must be equal."""
from __future__ import annotations

import pytest

from fcsim.plant import jit
from firmware_model.fast_loop import FastLoop
from firmware_model.firmware import Firmware
from tests.perf.test_chain11_fast_loop import PARAM_SETS, SCENARIO, _same, fly_script

pytestmark = pytest.mark.skipif(not jit._enabled(), reason="FCSIM_JIT=0: no compiled laws")


def _fly(monkeypatch, tmp_path, fast: bool, rate: int, passes: int, params: dict, until_s: float,
         extra_sets=()):
    path = tmp_path / "loop12.toml"
    path.write_text(SCENARIO)
    monkeypatch.setattr(Firmware, "fast_control", fast)
    calls = {"alone": 0, "task": 0}
    alone, task = FastLoop.control, Firmware._control_task

    def counted_alone(self):
        calls["alone"] += 1
        return alone(self)

    def counted_task(self):
        calls["task"] += 1
        return task(self)
    monkeypatch.setattr(FastLoop, "control", counted_alone)
    monkeypatch.setattr(Firmware, "_control_task", counted_task)
    rows, modes, reboots = fly_script(monkeypatch, path, 11, rate, passes, params, until_s,
                                      PARAM_SETS + tuple(extra_sets))
    return rows, calls, modes, reboots


#: HDG_FUSION switched on in ALT_HOLD (the frames before the next 10 Hz mag row have no fused
#: heading yet: the DCM's yaw) and off again in RATE
HDG_SETS = ((4.05, "HDG_FUSION", 1), (5.35, "HDG_FUSION", 0))


@pytest.mark.parametrize("rate, passes, params, alone_share, sets", [
    (100, 5, {}, 0.9, ()),
    (400, 3, {}, 0.2, HDG_SETS),
    (100, 1, {"HDG_FUSION": 1, "EST_USE_MAG": 0}, 0.9, ()),
    (100, 3, {}, 0.9, HDG_SETS),
    (100, 3, {"SCHED_AQ_ORDER": 1}, 0.0, ()),
], ids=["100hz-5", "400hz-3-hdg-fusion-set", "100hz-1-hdg-fusion-nomag", "100hz-3-hdg-fusion-set",
        "100hz-3-aq-order"])
def test_the_control_row_alone_flies_the_control_task_bit_for_bit(monkeypatch, tmp_path, rate,
                                                                  passes, params, alone_share, sets):
    fast, n_fast, modes, reboots = _fly(monkeypatch, tmp_path, True, rate, passes, params, 7.2, sets)
    ref, n_ref, _, _ = _fly(monkeypatch, tmp_path, False, rate, passes, params, 7.2, sets)
    assert n_ref["alone"] == 0
    # the row alone where the 50 Hz rows sit between the estimator and control; the program
    # case taken (no _control_task) in the ALT_HOLD / ATTITUDE / RATE stretches
    assert n_fast["alone"] >= alone_share * len(fast)
    assert n_ref["task"] - n_fast["task"] >= alone_share * 0.3 * len(fast)
    assert {"AUTO_TAKEOFF", "ALT_HOLD", "ATTITUDE", "RATE"} <= modes and reboots == 1
    _same(fast, ref)


def test_a_spy_on_flight_controls_program_methods_is_honoured(monkeypatch, tmp_path):
    """A spy (or a subclass's override) of fly_alt_hold / fly_sticks / _fly / _load: the control
    row is ``_control_task``, which calls it."""
    from firmware_model.modules.flight_control import FlightControl
    seen = [0]
    fly = FlightControl.fly_alt_hold

    def spy(self, *a):
        seen[0] += 1
        return fly(self, *a)
    monkeypatch.setattr(FlightControl, "fly_alt_hold", spy)
    rows, calls, modes, _ = _fly(monkeypatch, tmp_path, True, 100, 1, {}, 7.2)
    assert calls["alone"] == 0 and seen[0] > 80 and "ALT_HOLD" in modes
