"""What every flight mode is: ``enter()`` accepts or refuses with a reason, ``run()`` fills the setpoint.

The shape of ArduCopter's ``Mode`` classes (ArduPilot ``ArduCopter/mode.h``,
``mode_althold.cpp``: ``init()`` may refuse, ``run()`` is called every loop):
one class per mode, each in its own file, built once by the composition root
(:func:`firmware_model.modes.build_modes`) against the firmware's modules.
A mode reads the frame's estimates (:class:`Frame`) and the modules it needs
and writes :class:`~firmware_model.modules.flight_control.Setpoint`;
``run`` returns the throttle stick the motor mixer's low-stick rule sees.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from firmware_model.messages import (AttitudeEstimate, CommandOutcome, FlightMode, PositionEstimate,
                                     positional_builder)
from firmware_model.modules.flight_control import Setpoint
from firmware_model.parts import FirmwareParts


@dataclass(frozen=True, slots=True)
class Frame:
    """The estimates one control frame works from."""
    att: AttitudeEstimate | None
    height_m: float
    climb_m_s: float
    yaw_rad: float
    position: PositionEstimate | None
    dt_s: float

    @property
    def position_ne(self) -> tuple[float, float] | None:
        p = self.position
        return (p.north_m, p.east_m) if p is not None and p.valid else None


#: ``Frame(*fields)``, positional and fast (the control task builds one every frame)
new_frame = positional_builder(Frame)


class Mode:
    """One flight mode; subclasses set ``mode`` and the requirement flags."""

    mode: FlightMode
    #: a pilot must be present (RC or MANUAL_CONTROL / RC_CHANNELS_OVERRIDE), as PX4 requires
    needs_pilot = False
    needs_altitude = False
    needs_position = False
    label = ""

    def __init__(self, fw: FirmwareParts) -> None:
        self.fw = fw

    @property
    def params(self):
        return self.fw.params

    def refusal(self) -> str | None:
        """Why this mode cannot be entered now (None: it can)."""
        fw = self.fw
        name = self.label or self.mode.name
        if self.needs_pilot and not fw.receiver.pilot_present:
            return f"{name} denied: no RC or MANUAL_CONTROL"
        if self.needs_altitude:
            alt = fw.altitude_topic.latest
            if alt is None or not alt.valid:
                return f"{name} denied: no altitude estimate"
        if self.needs_position:
            pos = fw.position_topic.latest
            if pos is None or not pos.valid:
                return f"{name} denied: no position estimate (GPS)"
        return None

    def enter(self, frame: Frame, check: bool = True) -> CommandOutcome:
        """Accept (and initialise) or refuse with the reason; failsafes enter unchecked."""
        reason = self.refusal() if check else None
        if reason:
            return CommandOutcome(False, reason)
        self.start(frame)
        return CommandOutcome(True)

    def start(self, frame: Frame) -> None:
        """Initialise on entry (and on arming in this mode)."""

    def run(self, sp: Setpoint, frame: Frame) -> int:
        raise NotImplementedError

    def program(self):
        """The settings of the per-frame arithmetic the control law's call runs for this mode
        while the parameters stay (see ``AltHoldMode.program``); None: ``run`` every frame."""
        return None

    def landing(self) -> bool:
        """Descending to land (EXTENDED_SYS_STATE landed_state LANDING)."""
        return False

    def throttle_is_held(self) -> bool:
        """AeroQuad's altitude hold is ON: the battery descent lowers its target, not a throttle cap."""
        return False


def wrap_pi(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi
