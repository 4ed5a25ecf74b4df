"""What RATE and ATTITUDE share: the sticks give the setpoint, the throttle stick the thrust.

``stick_setpoint`` reads the sticks as rates or angles by the mode; the throttle goes
through the hover-throttle map (stick centre = hover).  Both need a pilot.
"""
from __future__ import annotations

import math

from firmware_model.lib.rc import Channel
from firmware_model.modes.base import Frame, Mode
from firmware_model.modules.flight_control import Setpoint, stick_setpoint


_THROTTLE = Channel.THROTTLE    # bound once (an enum class attribute is slow)


class StickMode(Mode):
    needs_pilot = True
    _version = -1

    def run(self, sp: Setpoint, frame: Frame) -> int:
        fw = self.fw
        p = fw.params
        if p.version != self._version:       # ATT_MAX_DEG once per parameter version
            self._version = p.version
            self._max_tilt_rad = math.radians(p.get("ATT_MAX_DEG"))
        cmds = fw.receiver.commands_us
        stick_setpoint(sp, cmds, self.mode, self._max_tilt_rad)
        sp.throttle_us = fw.hover.stick_throttle_us(cmds[_THROTTLE], fw.receiver)
        return cmds[_THROTTLE]
