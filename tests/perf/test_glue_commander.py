"""The commander's settings, read once per parameter version, still follow every set
(a cache that ignored the version would keep the old decision and fail here): the
altitude-hold switch type, AeroQuad navigation switches, auto-land, the calibrate
gesture, the receiver-loss, ground-station-loss and battery failsafes."""
from __future__ import annotations

from firmware_model.messages import FlightMode
from firmware_model.modules.commander import Commander
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry

#: roll, pitch, yaw, throttle, mode (rate), aux1 1600, aux2, aux3
STICKS = [1500, 1500, 1500, 1500, 1000, 1600, 2000, 2000]


def _commander():
    params = ParamRegistry(FIRMWARE_PARAMS)
    now = [0]
    c = Commander(params, lambda: now[0])
    return c, params, now


def _set(params, name, value):
    assert params.set(name, value).name == "OK"


def test_switch_settings_follow_parameter_sets():
    c, params, _ = _commander()
    c.run_sticks(STICKS, False)
    assert c.mode is FlightMode.RATE
    _set(params, "ALT_HOLD_TYPE", 1)                  # AeroQuad: AUX1 below 1750 holds altitude
    c.run_sticks(STICKS, False)
    assert c.mode is FlightMode.ALT_HOLD
    _set(params, "ALT_HOLD_TYPE", 0)
    c.run_sticks(STICKS, False)
    assert c.mode is FlightMode.RATE
    _set(params, "AQ_NAV", 1)
    c.run_sticks(STICKS[:6] + [1700, 2000], False)    # AUX2 below 1750: the mission
    assert c.mode is FlightMode.AUTO_MISSION
    _set(params, "AQ_NAV", 0)
    c.run_sticks(STICKS[:6] + [1700, 1700], False)
    assert c.mode is FlightMode.RATE
    _set(params, "ALT_AUTOLAND", 1)                   # AUX3 below 1750: on the altitude hold
    c.run_sticks(STICKS[:6] + [1700, 1700], False)
    assert c.mode is FlightMode.ALT_HOLD


def test_calibrate_gesture_follows_its_parameter():
    c, params, _ = _commander()
    seen = []
    c.on_calibrate = lambda: seen.append(1)
    gesture = [2000, 1000, 1000, 1000, 1000, 1000, 1000, 1000]
    release = [1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000]
    c.run_sticks(gesture, False)
    assert seen == []                                 # RC_CAL_GESTURE 0: nothing
    _set(params, "RC_CAL_GESTURE", 1)
    c.run_sticks(release, False)
    c.run_sticks(gesture, False)
    assert seen == [1]


def test_failsafe_settings_follow_parameter_sets():
    c, params, now = _commander()
    c.armed = True
    c.mode = FlightMode.ATTITUDE
    args = dict(offboard_age_s=None, gyro_ok=True, accel_ok=True, in_flight=True)
    _set(params, "FS_BAT_ACTION", 0)
    c.check_failsafes(False, True, battery_alarm=True, **args)
    assert c.failsafe is None                         # 0: warn only
    _set(params, "FS_BAT_ACTION", 2)
    c.check_failsafes(False, True, battery_alarm=True, **args)
    assert (c.failsafe, c.mode) == ("battery", FlightMode.AUTO_LAND)
    c.failsafe, c.mode = None, FlightMode.ATTITUDE
    _set(params, "FS_RC_ENABLE", 0)
    c.check_failsafes(True, True, battery_alarm=False, **args)
    assert c.failsafe is None                         # AeroQuad: hold the last pulses
    _set(params, "FS_RC_ENABLE", 1)
    c.check_failsafes(True, True, battery_alarm=False, **args)
    assert (c.failsafe, c.mode) == ("rc_loss", FlightMode.AUTO_LAND)
    c.failsafe, c.mode = None, FlightMode.ATTITUDE
    c.gcs_heartbeat()
    now[0] = 3_000_000
    _set(params, "FS_GCS_ENABLE", 1)
    c.check_failsafes(False, True, battery_alarm=False, **args)
    assert c.failsafe is None                         # 3 s < FS_GCS_TIMEOUT 5 s
    _set(params, "FS_GCS_TIMEOUT", 2.0)
    c.check_failsafes(False, True, battery_alarm=False, **args)
    assert (c.failsafe, c.mode) == ("gcs_loss", FlightMode.AUTO_LAND)
