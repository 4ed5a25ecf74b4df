"""The commander's stick fixed point (run_sticks returns when its inputs repeat after a run
that held no gesture corner) decides exactly what the whole run decides.

A reference commander forgets the fixed point before every run; both are driven by the
same seeded sequence of sticks (moving, held, gesture corners: arm, disarm, calibrate,
a denied arm repeating its warning), receiver presence toggling, mode switches, parameter
sets, failsafes and ground-station modes set from outside, arming and disarming by
command; every run must leave the same state, messages and hook calls."""
from __future__ import annotations

import numpy as np

from firmware_model.messages import CommandOutcome, FlightMode
from firmware_model.modules.commander import Commander
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry


class WholeRun(Commander):
    """run_sticks without its fixed point (the reference)."""

    def run_sticks(self, commands_us, in_flight, rc_present=True):
        self._still_cmds = None
        super().run_sticks(commands_us, in_flight, rc_present)


def _build(cls, log, ready):
    params = ParamRegistry(FIRMWARE_PARAMS)
    now = [0]
    c = cls(params, lambda: now[0])
    c.prearm_inputs = lambda: dict(ready[0])
    c.on_arm = lambda: log.append("arm")
    c.on_disarm = lambda: log.append("disarm")
    c.on_calibrate = lambda: log.append("cal")
    c.on_mode = lambda m: log.append(("mode", m))

    def enter(m, check):
        log.append(("enter", m, check))
        refuse = check and m is FlightMode.ALT_HOLD and ready[1]
        return CommandOutcome(not refuse, "no altitude" if refuse else "")
    c.enter_mode = enter
    return c, params, now


def _state(c):
    return (c.armed, c.mode, c.failsafe, c.mode_from_gcs, c._safety_check, c._cal_gesture,
            c._last_switch_mode, [(t.timestamp_us, t.severity, t.text) for t in c.texts])


READY = {"gyro_calibrated": True, "gyro_ok": True, "accel_ok": True, "q_ned_frd": (1.0, 0.0, 0.0, 0.0),
         "throttle_us": 1000, "battery_v": 12.0}


def _sticks(rng, k, held):
    phase = (k // 40) % 12
    if phase in (0, 5):                       # throttle up, held still (the fixed point)
        return held
    s = list(held)
    if phase == 1:                            # sticks moving
        s[int(rng.integers(0, 4))] = int(rng.integers(1150, 1850))
        s[3] = max(s[3], 1200)
    elif phase == 2:                          # the arm corner (throttle low, yaw right), held
        s[3], s[2] = 1000, 2000
    elif phase == 3:                          # throttle low, yaw centred (idempotent, shortcut)
        s[3], s[2] = 1000, 1500 if k % 20 else 1100   # 1100: MINCHECK exactly
    elif phase == 4:                          # the disarm corner, held
        s[3], s[2] = 1000, 1000
    elif phase == 6:                          # the calibrate gesture, released and repeated
        s[:4] = [2000, 1000, 1000, 1000] if k % 10 < 6 else [1500, 1500, 1500, 1000]
    elif phase == 7:                          # mode / AUX switches moving
        s[4 + int(rng.integers(0, 4))] = int(rng.choice([1000, 1240, 1600, 1800, 2000]))
    elif phase == 8:                          # the yaw corner at throttle 1100 (not low)
        s[3], s[2] = 1100, 2000
    elif phase == 9:                          # a short list (a receiver with 6 channels) ...
        s = list(held)                        # ... is not modelled: same sticks, a new list
    elif phase == 10:                         # one microsecond on each channel in turn
        s[k % 8] += 1
    return s


def _drive(seed):
    logs, ready = ([], []), [dict(READY), False]
    fast, params_f, now_f = _build(Commander, logs[0], ready)
    ref, params_r, now_r = _build(WholeRun, logs[1], ready)
    rng = np.random.default_rng(seed)
    held = [1500, 1500, 1500, 1500, 1000, 1600, 2000, 2000]
    shortcuts = 0
    for k in range(6000):
        now_f[0] = now_r[0] = k * 20_000
        if k % 40 == 0:
            held = [int(v) for v in rng.integers(1150, 1850, 8)]
        sticks = _sticks(rng, k, held)
        rc_present = not (k % 300 < 25)       # the receiver gone for half a second
        ready[1] = (k // 500) % 2 == 1        # ALT_HOLD refused in every other stretch
        if k % 250 == 100:                    # not ready: a held arm gesture repeats its denial
            ready[0] = dict(READY, gyro_ok=False)
        elif k % 250 == 200:
            ready[0] = dict(READY)
        if k % 700 == 350:
            name, value = [("ALT_HOLD_TYPE", 1), ("AQ_NAV", 1), ("ALT_AUTOLAND", 1),
                           ("RC_CAL_GESTURE", 0), ("ALT_HOLD_TYPE", 0), ("AQ_NAV", 0),
                           ("ALT_AUTOLAND", 0), ("RC_CAL_GESTURE", 1)][(k // 700) % 8]
            for p in (params_f, params_r):
                assert p.set(name, value).name == "OK"
        for c in (fast, ref):
            if k % 900 == 450:                # a failsafe and a ground station's mode from outside
                c.failsafe = "rc_loss"
                c.set_mode(FlightMode.AUTO_LAND, source="failsafe")
            if k % 900 == 600:
                c.set_mode(FlightMode.ATTITUDE, source="gcs")
            if k % 1100 == 700:
                c.arm(force=True)
            if k % 1300 == 900:
                c.disarm(force=True)
        before = fast._still_cmds is not None and fast._still_rc is rc_present and sticks == fast._still_cmds
        fast.run_sticks(sticks, False, rc_present)
        ref.run_sticks(list(sticks), False, rc_present)
        shortcuts += before and params_f.version == fast._stick_version
        assert _state(fast) == _state(ref), k
        assert logs[0] == logs[1], k
    return shortcuts, logs[0], fast


def test_stick_fixed_point_decides_what_the_whole_run_decides():
    shortcuts, log, _ = _drive(9)
    assert shortcuts > 2000                   # the fixed point was taken ...
    kinds = {e if isinstance(e, str) else e[0] for e in log}
    assert {"arm", "disarm", "cal", "mode", "enter"} <= kinds      # ... among every decision


def test_a_held_arm_corner_is_never_a_fixed_point():
    log, ready = [], [dict(READY, gyro_ok=False), False]
    c, _, _ = _build(Commander, log, ready)
    sticks = [1500, 1500, 1500, 1000, 1000, 1000, 2000, 2000]
    c.run_sticks(sticks, False)
    c.run_sticks(sticks, False)               # yaw centred, throttle low: the safety check
    assert c._still_cmds == sticks
    corner = [1500, 1500, 2000, 1000, 1000, 1000, 2000, 2000]
    for _ in range(3):
        c.run_sticks(corner, False)
        assert c._still_cmds is None
    denials = [t.text for t in c.texts if t.text.startswith("Arming denied")]
    assert len(denials) == 3                  # every run of the held corner asks again
    ready[0] = dict(READY)
    c.run_sticks(corner, False)
    assert c.armed and log.count("arm") == 1


def test_same_sticks_after_a_parameter_set_run_again():
    log, ready = [], [dict(READY), False]
    c, params, _ = _build(Commander, log, ready)
    sticks = [1500, 1500, 1500, 1500, 1000, 1600, 2000, 2000]
    c.run_sticks(sticks, False)
    assert c.mode is FlightMode.RATE
    c.run_sticks(sticks, False)
    assert params.set("ALT_HOLD_TYPE", 1).name == "OK"   # AUX1 below 1750 now holds altitude
    c.run_sticks(sticks, False)
    assert c.mode is FlightMode.ALT_HOLD


def test_receiver_back_with_the_same_sticks_reads_the_switch():
    log, ready = [], [dict(READY), False]
    c, _, _ = _build(Commander, log, ready)
    sticks = [1500, 1500, 1500, 1500, 2000, 1000, 2000, 2000]
    c.run_sticks(sticks, False, rc_present=False)
    c.run_sticks(sticks, False, rc_present=False)
    assert c._last_switch_mode is None
    c.run_sticks(sticks, False, rc_present=True)
    assert c._last_switch_mode is FlightMode.ATTITUDE
