"""ALT_HOLD: attitude from the sticks, height held by the altitude controller (PX4 ALTCTL).

``ALT_HOLD_TYPE`` chooses the controller:

* 0 (fcsim): the throttle stick outside the dead band round centre climbs or
  descends at ALT_RATE_M_S; inside it the height captured on entry is held
  (ArduCopter ``mode_althold.cpp`` shape), through the Kalman height and the
  altitude + climb-rate PIDs of :mod:`firmware_model.modules.flight_control`;
* 1 (AeroQuad v3.2): :class:`~firmware_model.modules.altitude_aq.AeroQuadAltitudeHold`
  on the raw range finder at 50 Hz, with the throttle held at engagement, in
  rate or attitude mode as the MODE switch says.  That hold is shared with
  AeroQuad's GPS position hold and navigation (``AQ_NAV`` 1; :meth:`AltHoldMode.aq_enter`,
  :meth:`AltHoldMode.aq_throttle`): moving between them keeps the engaged
  target, as on the board, where one altitude hold runs under all three; it
  also runs the AUX3 auto-land (``ALT_AUTOLAND``) and the battery descent's
  altitude-hold form (``FS_BAT_STEP_M``).
"""
from __future__ import annotations

import math

from firmware_model.lib.control_law import PROG_ALT_HOLD
from firmware_model.lib.rc import Channel
from firmware_model.messages import FlightMode
from firmware_model.lib.pid import PidGains
from firmware_model.modes.base import Frame, Mode
from firmware_model.modules.altitude_aq import AUX1_ENGAGE_BELOW_US, AeroQuadAltitudeHold
from firmware_model.modules.flight_control import ALT_STICK_DEADBAND_US, Setpoint, stick_setpoint

_THROTTLE, _ATTITUDE = Channel.THROTTLE, FlightMode.ATTITUDE    # bound once (enum attributes are slow)
#: the modes that fly on AeroQuad's one altitude hold (POSITION and AUTO_MISSION with AQ_NAV 1)
AQ_HOLD_MODES = (FlightMode.ALT_HOLD, FlightMode.POSITION, FlightMode.AUTO_MISSION)


def hold_altitude(fw, sp: Setpoint, stick_us: int, frame: Frame, rate_m_s: float | None = None) -> None:
    """Climb/descend at ALT_RATE_M_S (``rate_m_s``: the caller's copy of it) outside the stick
    dead band, else hold the target."""
    ctl = fw.control
    if ctl.altitude_target_m is None:
        ctl.altitude_target_m = frame.height_m
    rate = fw.params.get("ALT_RATE_M_S") if rate_m_s is None else rate_m_s
    if stick_us > 1500 + ALT_STICK_DEADBAND_US:
        sp.climb_m_s = rate
    elif stick_us < 1500 - ALT_STICK_DEADBAND_US:
        sp.climb_m_s = -rate
    else:
        sp.climb_m_s = 0.0
    sp.altitude_m = ctl.altitude_target_m + sp.climb_m_s * frame.dt_s


class AltHoldMode(Mode):
    mode = FlightMode.ALT_HOLD
    needs_pilot = True
    needs_altitude = True
    label = "Altitude hold"

    def __init__(self, fw) -> None:
        super().__init__(fw)
        self.aq = AeroQuadAltitudeHold()
        self._aq_last_us: int | None = None
        self._version = -1

    def _settings(self) -> None:
        """The every-frame settings, read once per parameter version (every set bumps it)."""
        p = self.fw.params
        self._version = p.version
        self._aeroquad = int(p.get("ALT_HOLD_TYPE")) == 1
        self._max_tilt_rad = math.radians(p.get("ATT_MAX_DEG"))
        self._rate_m_s = p.get("ALT_RATE_M_S")

    @property
    def aeroquad(self) -> bool:
        if self.fw.params.version != self._version:
            self._settings()
        return self._aeroquad

    def program(self) -> tuple[float, float, float] | None:
        """fcsim's hold (ALT_HOLD_TYPE 0) is arithmetic on the sticks and the height, which the
        control law's call runs (``FlightControl.fly_alt_hold``): ``(PROG_ALT_HOLD, max_tilt_rad,
        rate_m_s)`` of this parameter version; AeroQuad's hold (1) runs here every frame (None)."""
        if self.fw.params.version != self._version:
            self._settings()
        return None if self._aeroquad else (PROG_ALT_HOLD, self._max_tilt_rad, self._rate_m_s)

    def refusal(self) -> str | None:
        if self.aeroquad:   # AeroQuad engages whatever the sensors say (stick passes through)
            return None
        return super().refusal()

    def start(self, frame: Frame) -> None:
        self.fw.control.altitude_target_m = frame.height_m
        self.aq_enter()

    def landing(self) -> bool:
        return self.aeroquad and self.aq.land_state != "off"

    def throttle_is_held(self) -> bool:
        return self.aeroquad and self.aq.state == "on"

    # -- AeroQuad's altitude hold, shared with the AQ_NAV modes -------------------------
    def aq_enter(self) -> None:
        """Entering a mode that flies the hold: keep it if it is engaged and the last mode flew it too."""
        fw = self.fw
        shared = (int(self.params.get("AQ_NAV")) == 1 and fw.commander.mode in AQ_HOLD_MODES
                  and self.aq.initialized)
        if not shared:
            self.aq.reset(keep_pids=bool(self.params.get("PID_STALE_DT")))
            self._aq_last_us = None

    def run(self, sp: Setpoint, frame: Frame) -> int:
        fw = self.fw
        if fw.params.version != self._version:
            self._settings()
        if self._aeroquad:
            return self._run_aeroquad(sp, frame)
        cmds = fw.receiver.commands_us
        stick = cmds[_THROTTLE]
        stick_setpoint(sp, cmds, _ATTITUDE, self._max_tilt_rad)
        hold_altitude(fw, sp, stick, frame, self._rate_m_s)
        return stick

    def _run_aeroquad(self, sp: Setpoint, frame: Frame) -> int:
        cmds = self.fw.receiver.commands_us
        mode = FlightMode.ATTITUDE if cmds[Channel.MODE] > 1500 else FlightMode.RATE
        stick_setpoint(sp, cmds, mode, math.radians(self.params.get("ATT_MAX_DEG")))
        self.aq_throttle(sp, frame)
        return cmds[Channel.THROTTLE]

    def aq_throttle(self, sp: Setpoint, frame: Frame, before_hold=None, extra_us: int = 0) -> bool:
        """AeroQuad's 50 Hz throttle frame, then the switch read of the pilot commands (its frame order).

        ``before_hold()`` runs first in a throttle frame (the GPS navigator's slot);
        ``extra_us`` is added like ``processThrottleCorrection`` (the tilt term).
        Returns whether this was a throttle frame.
        """
        fw, g = self.fw, self.params.get
        cmds = fw.receiver.commands_us
        stick = cmds[Channel.THROTTLE]
        now = fw.hal.clock.now_us()
        tick = self._aq_last_us is None or now - self._aq_last_us >= 19_000   # 50 Hz throttle frame
        stale = bool(g("PID_STALE_DT"))
        if tick:
            self._aq_last_us = now
            if before_hold is not None:
                before_hold()
            rng = fw.altitude.range_m if fw.altitude.present else None
            self.aq.throttle(stick, rng, -frame.climb_m_s, now,   # AeroQuad's vz: down positive
                             PidGains(g("ALT_P"), g("ALT_I"), 0.0, g("ALT_WINDUP")),
                             PidGains(g("ALT_ZDAMP_P"), 0.0, 0.0, 1000.0),
                             g("ALT_LIMIT_US"), g("ALT_BUMP_US"), g("ALT_PANIC_US"),
                             fw.control.in_flight)
            c = fw.commander
            if c.failsafe == "battery" and int(g("FS_BAT_ACTION")) == 1 and g("FS_BAT_STEP_M") > 0:
                self.aq.battery_step(g("FS_BAT_STEP_M"))
            if self.aq.autoland_step(rng) and c.armed:
                c.disarm(force=True, source="auto-land")
            self.aq.switch(True, stick, rng, now, stale)
            if g("ALT_AUTOLAND"):
                self.aq.autoland_switch(cmds[Channel.AUX3] < AUX1_ENGAGE_BELOW_US, True, stick, rng, now, stale)
        thr = self.aq.throttle_us + extra_us + (self.aq.land_correction_us if self.aq.land_state != "off" else 0)
        sp.throttle_us = max(1000, thr)
        return tick
