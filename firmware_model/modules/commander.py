"""Arming, modes, pre-arm checks and failsafes (a state machine, 50 Hz).

AeroQuad arms by stick gesture only and checks nothing (``FlightCommandProcessor.h``):
throttle low + yaw right arms once ``safetyCheck`` has seen the yaw stick leave
the disarm corner; throttle low + yaw left disarms.  This commander keeps those
gestures and adds what AeroQuad lacks (``ARM_CHECKS``): pre-arm checks with
reasons, arming by command from the ground station, and failsafes for
receiver loss, ground-station loss, offboard-setpoint timeout, low battery
and a sensor dying in flight.  Every refusal carries a reason the bridge
reports (COMMAND_ACK DENIED + STATUSTEXT).
"""
from __future__ import annotations

import collections
import math
from typing import Callable

from firmware_model.lib import quat
from firmware_model.lib.rc import MAXCHECK_US, MINCHECK_US, Channel
from firmware_model.messages import CommandOutcome, FlightMode, StatusText
from firmware_model.params import ParamRegistry

SEV_EMERGENCY, SEV_CRITICAL, SEV_WARNING, SEV_NOTICE, SEV_INFO = 0, 2, 4, 5, 6
#: modes the pilot can select with the sticks/switches
RC_MODES = (FlightMode.RATE, FlightMode.ATTITUDE, FlightMode.ALT_HOLD)
#: modes flown from the sticks (a pilot must be present)
PILOT_MODES = RC_MODES + (FlightMode.POSITION,)
AUTO_MODES = (FlightMode.AUTO_TAKEOFF, FlightMode.AUTO_LOITER, FlightMode.AUTO_MISSION,
              FlightMode.AUTO_RTL, FlightMode.AUTO_LAND)
#: modes whose throttle is an altitude controller's output
ALTITUDE_MODES = (FlightMode.ALT_HOLD, FlightMode.POSITION) + AUTO_MODES
#: failsafe action parameter values → mode
ACTION_LAND, ACTION_LOITER, ACTION_RTL = 1, 2, 3
CRASH_REASON = "crashed (reboot to reset)"

#: receiver channel indices as plain ints (an IntEnum member is a slower list index)
_ROLL, _PITCH, _YAW, _THROTTLE, _MODE, _AUX1, _AUX2, _AUX3 = (int(c) for c in (
    Channel.ROLL, Channel.PITCH, Channel.YAW, Channel.THROTTLE, Channel.MODE, Channel.AUX1,
    Channel.AUX2, Channel.AUX3))

#: flight modes run_sticks compares every 50 Hz frame, bound once (enum attributes are slow)
_FM_ATTITUDE, _FM_RATE, _FM_ALT_HOLD, _FM_AUTO_MISSION, _FM_POSITION, _FM_OFFBOARD = (
    FlightMode.ATTITUDE, FlightMode.RATE, FlightMode.ALT_HOLD, FlightMode.AUTO_MISSION,
    FlightMode.POSITION, FlightMode.OFFBOARD)

class Commander:
    """Owns ``armed``, the flight mode and the failsafe state.

    The firmware wires it to the other modules with small callables so the
    commander never reaches into their internals.
    """

    def __init__(self, params: ParamRegistry, now_us: Callable[[], int]) -> None:
        self._params = params
        self._now = now_us
        self.armed = False
        self.mode = FlightMode.ATTITUDE
        self.mode_from_gcs = False
        self.failsafe: str | None = None
        self.crashed = False
        self._safety_check = False
        self._cal_gesture = False
        self._last_switch_mode: FlightMode | None = None
        self._gcs_seen_us: int | None = None
        self._stick_version = -1             # parameter version run_sticks' settings are from
        #: the commands (a copy) and rc_present of the last run_sticks when it left a fixed
        #: point, None otherwise
        self._still_cmds: list[int] | None = None
        self._still_rc: bool | None = None
        self._fs_version = -1                # ... and check_failsafes' settings
        self.texts: collections.deque[StatusText] = collections.deque(maxlen=64)
        # hooks set by the composition root
        self.prearm_inputs: Callable[[], dict] = lambda: {}
        self.on_arm: Callable[[], None] = lambda: None
        self.on_disarm: Callable[[], None] = lambda: None
        #: the calibrate stick gesture (RC_CAL_GESTURE): gyro and accelerometer calibration
        self.on_calibrate: Callable[[], None] = lambda: None
        self.on_mode: Callable[[FlightMode], None] = lambda m: None
        #: enter a mode: (mode, check) → outcome; check False for failsafes (always accepted)
        self.enter_mode: Callable[[FlightMode, bool], CommandOutcome] = lambda m, check: CommandOutcome(True)
        #: why a mode cannot be entered now (None: it can)
        self.mode_refusal: Callable[[FlightMode], str | None] = lambda m: None

    # -- operator messages ---------------------------------------------------------
    def say(self, severity: int, text: str) -> None:
        self.texts.append(StatusText(self._now(), severity, text[:50]))

    # -- pre-arm -------------------------------------------------------------------
    def prearm_failures(self) -> tuple[str, ...]:
        """Why arming would be refused now (empty when ready)."""
        s = self.prearm_inputs()
        reasons = []
        if self.crashed:
            reasons.append(CRASH_REASON)
        if s.get("calibrating"):
            reasons.append("sensors calibrating")
        if not s.get("gyro_calibrated", False):
            reasons.append("gyro not calibrated")
        if not s.get("gyro_ok", False):
            reasons.append("gyro not healthy")
        if not s.get("accel_ok", False):
            reasons.append("accelerometer not healthy")
        if not self._params.get("ARM_CHECKS"):
            return tuple(reasons)  # AeroQuad behaviour: nothing else is checked
        q = s.get("q_ned_frd")
        if q is None:
            reasons.append("no attitude estimate")
        else:
            r = quat.to_matrix(q)
            tilt_deg = math.degrees(math.acos(max(-1.0, min(1.0, r[8]))))
            if tilt_deg > self._params.get("ARM_MAX_TILT"):
                reasons.append(f"not level ({tilt_deg:.0f} deg)")
        if s.get("throttle_us", 1000) >= MINCHECK_US and self.mode in RC_MODES:
            reasons.append("throttle not low")
        if s.get("battery_critical"):
            reasons.append("battery low")
        if s.get("battery_v", 0.0) < 3.0:
            reasons.append("no battery voltage")
        if s.get("rc_lost"):
            reasons.append("receiver lost")
        if self.mode is FlightMode.OFFBOARD and not s.get("offboard_fresh"):
            reasons.append("no offboard setpoint")
        return tuple(reasons)

    # -- arming --------------------------------------------------------------------
    def arm(self, force: bool = False, source: str = "gcs") -> CommandOutcome:
        if self.armed:
            return CommandOutcome(True)
        if self.crashed:                     # not even forced: the motors stay off until reboot
            reason = f"Arming denied: {CRASH_REASON}"
            self.say(SEV_CRITICAL, reason)
            return CommandOutcome(False, reason)
        failures = () if force else self.prearm_failures()
        if failures:
            reason = f"Arming denied: {failures[0]}"
            self.say(SEV_CRITICAL, reason)
            return CommandOutcome(False, reason, temporarily="calibrating" in failures[0])
        self.armed = True
        self.failsafe = None
        self.on_arm()
        self.say(SEV_INFO, f"Armed ({source})")
        return CommandOutcome(True)

    def disarm(self, force: bool = False, in_flight: bool = False, source: str = "gcs") -> CommandOutcome:
        if not self.armed:
            return CommandOutcome(True)
        if in_flight and not force:
            reason = "Disarm denied: in flight (force to override)"
            self.say(SEV_WARNING, reason)
            return CommandOutcome(False, reason)
        self.armed = False
        self.on_disarm()
        self.say(SEV_INFO, f"Disarmed ({source})")
        return CommandOutcome(True)

    def set_mode(self, mode: FlightMode, source: str = "gcs") -> CommandOutcome:
        """Enter ``mode`` if its class accepts (``firmware_model.modes``), else the refusal."""
        if mode is not self.mode:
            out = self.enter_mode(mode, True)
            if not out.accepted:
                return out
            self.mode = mode
            self.on_mode(mode)
            self.say(SEV_INFO, f"Mode {mode.name} ({source})")
        else:
            reason = self.mode_refusal(mode)
            if reason:
                return CommandOutcome(False, reason)
        self.mode_from_gcs = source != "rc"
        if source != "failsafe" and self.failsafe != "battery":
            self.failsafe = None  # an explicit mode choice ends a failsafe (the battery one latches)
        return CommandOutcome(True)

    # -- 50 Hz: sticks, switches, failsafes --------------------------------------------
    def run_sticks(self, commands_us, in_flight: bool, rc_present: bool = True) -> None:
        """AeroQuad ``readPilotCommands`` gestures, mode switch and AUX1 altitude hold.

        With ``AQ_NAV`` 1 also AeroQuad's GPS switches (AUX2 < 1750 navigation, else
        AUX1 < 1250 position hold) and with ``ALT_AUTOLAND`` 1 the AUX3 auto-land (it
        runs on the altitude hold, so AUX3 low selects ALT_HOLD from rate or attitude).

        The mode switch is read only from a receiver that delivers frames: without
        one (a ground station flying alone) its neutral pulses must not pick a mode.

        A run that touched no gesture (the throttle up, or low with the yaw stick between
        the corners) leaves a fixed point: the gesture state idempotent, the mode switch
        read into ``_last_switch_mode``.  The next run with the same commands, the same
        ``rc_present`` and the same parameter version would decide nothing: it returns.
        """
        if self._params.version != self._stick_version:
            self._bind_stick_params()
        elif rc_present is self._still_rc and commands_us == self._still_cmds:
            return                           # the fixed point's inputs again (see above)
        throttle = commands_us[_THROTTLE]
        yaw = commands_us[_YAW]
        # this run leaves a fixed point unless a gesture corner is held
        self._still_cmds = (list(commands_us) if throttle >= MINCHECK_US
                            or MINCHECK_US <= yaw <= MAXCHECK_US else None)
        self._still_rc = rc_present
        cal = (throttle < MINCHECK_US and yaw < MINCHECK_US and commands_us[_ROLL] > MAXCHECK_US
               and commands_us[_PITCH] < MINCHECK_US and self._cal_gesture_on)
        if throttle < MINCHECK_US:
            if yaw < MINCHECK_US and self.armed:
                self.disarm(force=True, source="rc")
            if cal and not self._cal_gesture and not self.armed:
                # AeroQuad: gyro zero and accel bias, integrals zeroed (its 3 motor pulses are not modelled)
                self.on_calibrate()
                self.say(SEV_INFO, "Calibrating (stick gesture): keep still and level")
            elif yaw < MINCHECK_US:
                pass
            elif yaw > MAXCHECK_US and not self.armed and self._safety_check:
                self.arm(source="rc")
            elif yaw > MINCHECK_US:
                self._safety_check = True
        self._cal_gesture = cal
        if not rc_present:
            return
        switch_mode = _FM_ATTITUDE if commands_us[_MODE] > 1500 else _FM_RATE
        if self._aq_alt_hold:
            # AeroQuad isPositionHoldEnabledByUser: AUX1 below 1750, in rate or attitude mode
            if commands_us[_AUX1] < 1750:
                switch_mode = _FM_ALT_HOLD
        elif switch_mode is _FM_ATTITUDE and commands_us[_AUX1] > 1500:
            switch_mode = _FM_ALT_HOLD
        if self._aq_nav:
            # AeroQuad processGpsNavigationStateFromReceiverCommand: AUX2 < 1750 flies the
            # mission (then home), else AUX1 < 1250 holds the position (both on the altitude hold)
            if commands_us[_AUX2] < 1750:
                switch_mode = _FM_AUTO_MISSION
            elif commands_us[_AUX1] < 1250:
                switch_mode = _FM_POSITION
        if (self._alt_autoland and commands_us[_AUX3] < 1750
                and switch_mode in (_FM_RATE, _FM_ATTITUDE)):
            switch_mode = _FM_ALT_HOLD       # AeroQuad AUX3 auto-land runs on the altitude hold
        if switch_mode is not self._last_switch_mode:
            first = self._last_switch_mode is None
            self._last_switch_mode = switch_mode
            # the pilot takes over when the switch moves (or at boot, unless a GCS chose a mode)
            if (not first or not self.mode_from_gcs) and self.failsafe in (None, "battery"):
                out = self.set_mode(switch_mode, source="rc")
                if not out.accepted:
                    self.say(SEV_WARNING, out.reason)

    def _bind_stick_params(self) -> None:
        """run_sticks' parameters as it tests them, read once per parameter version."""
        p = self._params
        self._stick_version = p.version
        self._cal_gesture_on = bool(p.get("RC_CAL_GESTURE"))
        self._aq_alt_hold = int(p.get("ALT_HOLD_TYPE")) == 1
        self._aq_nav = int(p.get("AQ_NAV")) == 1
        self._alt_autoland = bool(p.get("ALT_AUTOLAND"))

    def gcs_heartbeat(self) -> None:
        self._gcs_seen_us = self._now()
        if self.failsafe == "gcs_loss":
            self.failsafe = None
            self.say(SEV_NOTICE, "Ground station link regained")

    def crash(self, time_s: float, impact_m_s: float) -> None:
        """The vehicle hit the ground: motors off and arming refused until a reboot."""
        if self.crashed:
            return
        self.crashed = True
        self.failsafe = "crash"
        self.say(SEV_CRITICAL, f"CRASH at t={time_s:.2f} s, impact {impact_m_s:.1f} m/s")
        if self.armed:
            self.disarm(force=True, source="crash")
            self.failsafe = "crash"
        self.say(SEV_CRITICAL, "Motors off: reboot to fly again")

    def check_failsafes(self, rc_lost: bool, rc_in_control: bool, offboard_age_s: float | None,
                        battery_alarm: bool, gyro_ok: bool, accel_ok: bool, in_flight: bool,
                        pilot_present: bool = True) -> None:
        """Decide the failsafe of this frame; the first that triggers wins."""
        if not self.armed:
            return
        if self._params.version != self._fs_version:
            self._bind_failsafe_params()
        if in_flight and not gyro_ok:
            self.say(SEV_EMERGENCY, "Gyro failed in flight: motors stopped")
            self.failsafe = "gyro_failure"
            self.disarm(force=True, source="failsafe")
            return
        if in_flight and not accel_ok and self.failsafe != "accel_failure":
            self._trigger("accel_failure", FlightMode.AUTO_LAND, "Accelerometer failed: landing")
        fs_rc = self._fs_rc_enable
        if rc_lost and rc_in_control and fs_rc and self.failsafe != "rc_loss":
            if in_flight:
                self._trigger("rc_loss", FlightMode.AUTO_LAND, "Receiver lost: level and descend")
            else:
                self.disarm(force=True, source="failsafe")
        if (not pilot_present and self.mode in PILOT_MODES and in_flight and fs_rc
                and self.failsafe not in ("rc_loss", "pilot_loss")):
            self._trigger("pilot_loss", FlightMode.AUTO_LAND, "No RC or MANUAL_CONTROL: landing")
        gcs_action = self._fs_gcs_action
        if (gcs_action and self._gcs_seen_us is not None and self.failsafe != "gcs_loss"
                and self._now() - self._gcs_seen_us > self._fs_gcs_timeout_us and in_flight):
            self._trigger("gcs_loss", _action_mode(gcs_action), "Ground station lost")
        if (self.mode is _FM_OFFBOARD and offboard_age_s is not None
                and offboard_age_s > self._fs_offb_timeout_s):
            self._trigger("offboard_timeout", _action_mode(self._fs_offb_action),
                          "Offboard setpoints stopped")
        bat_action = self._fs_bat_action
        if battery_alarm and self.failsafe is None and bat_action:
            if bat_action == 3:
                self._trigger("battery", FlightMode.AUTO_RTL, "Battery low: returning")
            elif bat_action == 2:
                self._trigger("battery", FlightMode.AUTO_LAND, "Battery low: landing")
            elif self.mode in ALTITUDE_MODES and not self._aq_hold_descends():
                # the throttle cap of AeroQuad's auto-descent means nothing to an altitude
                # controller (it holds height whatever the cap); descend under control instead
                self._trigger("battery", FlightMode.AUTO_LAND, "Battery low: auto-descent")
            else:
                self.failsafe = "battery"
                self.say(SEV_CRITICAL, "Battery low: auto-descent")

    def _bind_failsafe_params(self) -> None:
        """check_failsafes' parameters as it tests them, read once per parameter version."""
        p = self._params.get
        self._fs_version = self._params.version
        self._fs_rc_enable = p("FS_RC_ENABLE")
        self._fs_gcs_action = int(p("FS_GCS_ENABLE"))
        self._fs_gcs_timeout_us = p("FS_GCS_TIMEOUT") * 1e6
        self._fs_offb_timeout_s = p("FS_OFFB_TIMEOUT")
        self._fs_offb_action = int(p("FS_OFFB_ACTION"))
        self._fs_bat_action = int(p("FS_BAT_ACTION"))

    def _aq_hold_descends(self) -> bool:
        """AeroQuad's altitude-hold form of the auto-descent (FS_BAT_STEP_M > 0): the hold's target descends."""
        p = self._params.get
        if p("FS_BAT_STEP_M") <= 0 or int(p("ALT_HOLD_TYPE")) != 1:
            return False
        return self.mode is FlightMode.ALT_HOLD or (
            int(p("AQ_NAV")) == 1 and self.mode in (FlightMode.POSITION, FlightMode.AUTO_MISSION))

    def _trigger(self, name: str, mode: FlightMode, text: str) -> None:
        self.failsafe = name
        self.say(SEV_CRITICAL, f"Failsafe: {text}")
        if mode is FlightMode.AUTO_RTL:
            out = self.enter_mode(mode, True)        # RTL needs home and a position
            if not out.accepted:
                self.say(SEV_WARNING, f"{out.reason}: landing")
                mode = FlightMode.AUTO_LAND
                self.enter_mode(mode, False)
        else:
            self.enter_mode(mode, False)
        self.mode = mode
        self.mode_from_gcs = True
        self.on_mode(mode)


def _action_mode(action: int) -> FlightMode:
    """FS_*_ACTION / FS_GCS_ENABLE value → the failsafe's mode."""
    return {ACTION_LAND: FlightMode.AUTO_LAND, ACTION_RTL: FlightMode.AUTO_RTL}.get(action, FlightMode.AUTO_LOITER)
