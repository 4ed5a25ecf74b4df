"""Hover throttle: learnt in flight, the base of the altitude controller and the joystick centre.

ArduPilot learns MOT_THST_HOVER (``libraries/AP_Motors/AP_MotorsMulticopter.cpp``,
``update_throttle_hover``: a 10 s low-pass of the throttle while hovering,
saved at disarm with MOT_HOVER_LEARN = 2); PX4 has MPC_THR_HOVER and scales
the stick so centre is hover (MPC_THR_CURVE).  Here ALT_HOVER_US is the
value, ALT_HOVER_LEARN 0 off / 1 learn / 2 learn and save at disarm, and
THR_STICK_CURVE says whose throttle stick is centred on hover: 0 a ground
station's joystick only (an RC throttle stick stays AeroQuad's linear
throttle), 1 both, 2 neither.
"""
from __future__ import annotations

from firmware_model.params import ParamRegistry

from firmware_model.lib.control_law import (  # shared with the control law, which learns in its call
    HOVER_MAX_US, HOVER_MIN_US, LEARN_MAX_CLIMB_M_S, LEARN_MAX_TILT_RAD, LEARN_TC_S,
)


class HoverThrottle:
    def __init__(self, params: ParamRegistry) -> None:
        self._params = params
        self._param_seen = float(params.get("ALT_HOVER_US"))
        self.value_us = self._param_seen
        self._version = -1               # parameter version _sync last looked at
        self._consts_version = -1        # ... and _consts

    def _consts(self) -> None:
        """The other parameters, read once per parameter version (every set bumps it)."""
        params = self._params
        self._consts_version = params.version
        g = params.get
        self._learn = g("ALT_HOVER_LEARN")
        self._curve = int(g("THR_STICK_CURVE"))
        self._top_us = float(g("THR_MAX"))

    def _sync(self) -> None:
        params = self._params
        if params.version == self._version:      # no parameter set since the last look
            return
        self._version = params.version
        p = float(params.get("ALT_HOVER_US"))
        if p != self._param_seen:            # set by the user (or loaded): adopt it
            self._param_seen = p
            self.value_us = p

    @property
    def hover_us(self) -> float:
        self._sync()
        return self.value_us

    def learn(self, throttle_us: float, climb_m_s: float, tilt_rad: float, dt_s: float) -> None:
        """One frame of hovering under the altitude controller."""
        self._sync()
        if self._params.version != self._consts_version:
            self._consts()
        if not self._learn:
            return
        if abs(climb_m_s) > LEARN_MAX_CLIMB_M_S or tilt_rad > LEARN_MAX_TILT_RAD:
            return
        v = self.value_us + (throttle_us - self.value_us) * (dt_s / LEARN_TC_S)
        self.value_us = min(HOVER_MAX_US, max(HOVER_MIN_US, v))

    def learning(self) -> bool:
        """Whether :meth:`learn` would learn (ALT_HOVER_LEARN on), after the same parameter look;
        the compiled control law then learns in its own call (``FlightControl.run(hover=...)``)."""
        self._sync()
        if self._params.version != self._consts_version:
            self._consts()
        return bool(self._learn)

    def save(self) -> None:
        """At disarm: store the learnt value (ALT_HOVER_LEARN 2)."""
        if int(self._params.get("ALT_HOVER_LEARN")) == 2 and abs(self.value_us - self._param_seen) >= 1.0:
            v = round(self.value_us)
            if self._params.set("ALT_HOVER_US", v).name == "OK":
                self._param_seen = float(v)
                self.value_us = float(v)

    def stick_curve(self) -> int:
        """THR_STICK_CURVE of this parameter version: 0 a joystick's stick is centred on hover,
        1 every stick, 2 none (:meth:`stick_throttle_us` returns the stick unchanged when not)."""
        if self._params.version != self._consts_version:
            self._consts()
        return self._curve

    def stick_throttle_us(self, stick_us: int, receiver) -> int:
        """The collective for a throttle stick: linear, or centre = hover (piecewise linear)."""
        if self._params.version != self._consts_version:
            self._consts()
        curve = self._curve
        centred = curve == 1 or (curve == 0 and receiver.joystick_throttle)
        if not centred:
            return stick_us
        hover = self.hover_us
        if stick_us <= 1500:
            return int(round(1000 + (stick_us - 1000) * (hover - 1000) / 500.0))
        top = self._top_us
        return int(round(hover + (stick_us - 1500) * (top - hover) / 500.0))
