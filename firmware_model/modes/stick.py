"""What RATE and ATTITUDE share: the sticks give the setpoint, the throttle stick the thrust.

``stick_setpoint`` reads the sticks as rates or angles by the mode; the throttle goes
through the hover-throttle map (stick centre = hover).  Both need a pilot.
"""
from __future__ import annotations

import math

from firmware_model.lib.control_law import PROG_ATTITUDE, PROG_RATE
from firmware_model.lib.rc import Channel
from firmware_model.messages import FlightMode
from firmware_model.modes.base import Frame, Mode
from firmware_model.modules.flight_control import Setpoint, stick_setpoint


_THROTTLE = Channel.THROTTLE    # bound once (an enum class attribute is slow)


class StickMode(Mode):
    needs_pilot = True
    _version = -1

    def _settings(self) -> None:
        """ATT_MAX_DEG once per parameter version."""
        p = self.fw.params
        self._version = p.version
        self._max_tilt_rad = math.radians(p.get("ATT_MAX_DEG"))

    def program(self) -> tuple[float, float, float] | None:
        """The sticks' setpoint is arithmetic the control law's call runs
        (``FlightControl.fly_sticks``): ``(PROG_RATE or PROG_ATTITUDE, max_tilt_rad, 0.0)`` of
        this parameter version, while the throttle stick is flown as given (the control task
        checks a ground station's joystick per frame); None when its centre is always the
        hover throttle (THR_STICK_CURVE 1)."""
        if self.fw.params.version != self._version:
            self._settings()
        if self.fw.hover.stick_curve() == 1:
            return None
        return (PROG_RATE if self.mode is FlightMode.RATE else PROG_ATTITUDE, self._max_tilt_rad, 0.0)

    def run(self, sp: Setpoint, frame: Frame) -> int:
        fw = self.fw
        if fw.params.version != self._version:
            self._settings()
        cmds = fw.receiver.commands_us
        stick_setpoint(sp, cmds, self.mode, self._max_tilt_rad)
        sp.throttle_us = fw.hover.stick_throttle_us(cmds[_THROTTLE], fw.receiver)
        return cmds[_THROTTLE]
