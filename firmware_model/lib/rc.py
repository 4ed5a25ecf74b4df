"""AeroQuad receiver processing and stick scaling (v3.2
``Libraries/AQ_Receiver/Receiver.h``).

Per channel, every 50 Hz ``readReceiver()``:
``data = int(slope·raw + offset)``; ``smooth = int(filterSmooth(data,
smooth, f))``; then roll/pitch/yaw are centred with the transmitter factor,
``cmd = int((smooth − 1500)·xmitFactor + 1500)``; throttle, mode and AUX pass
through.  The board keeps all three in ``int`` arrays, so each stage
truncates toward zero — kept here because it makes a slow channel (yaw,
f = 0.5) settle one µs short of a rising input.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Sequence

MINCOMMAND_US = 1000
MIDCOMMAND_US = 1500
MAXCOMMAND_US = 2000
MINCHECK_US = 1100
MAXCHECK_US = 1900
MINTHROTTLE_US = 1100
MAX_THROTTLE_US = MAXCOMMAND_US - 150  # throttle ceiling, 1850 (FlightControlProcessor.h)

PWM2RAD = 0.002
RATE_RAD_S_PER_US = 2.5 * PWM2RAD   # 0.005: ±500 µs -> ±2.5 rad/s
ANGLE_RAD_PER_US = 0.0015           # ±500 µs -> ±0.75 rad


class Channel(IntEnum):
    """AeroQuad receiver channel order (``XAXIS`` .. ``AUX5``)."""

    ROLL = 0
    PITCH = 1
    YAW = 2
    THROTTLE = 3
    MODE = 4
    AUX1 = 5
    AUX2 = 6
    AUX3 = 7
    AUX4 = 8
    AUX5 = 9


@dataclass(frozen=True, slots=True)
class ChannelCal:
    """EEPROM ``RECEIVER_DATA`` entry: ``(slope, offset, smooth)``."""

    slope: float = 1.0
    offset: float = 0.0
    smooth_factor: float = 1.0


def default_cals(channel_count: int = 8) -> tuple[ChannelCal, ...]:
    """``initializeEEPROM`` defaults: 1/0/1 on every channel, yaw smooth 0.5."""
    return tuple(ChannelCal(smooth_factor=0.5) if ch == Channel.YAW else ChannelCal()
                 for ch in range(channel_count))


_THROTTLE = int(Channel.THROTTLE)
_EXACT = 2 ** 53                    # integers a float holds exactly


class ReceiverProcessor:
    """Calibration, smoothing and centring of raw receiver pulses.

    Parameters
    ----------
    cals : sequence of ChannelCal
        One per channel; its length is ``LASTCHANNEL`` (6, 8 or 10).
    xmit_factor : float, optional
        ``receiverXmitFactor`` applied to roll, pitch and yaw about 1500 µs.

    Notes
    -----
    The smoothed values start at 0 like the board's zero-initialised arrays,
    so a smoothed channel (yaw) ramps in over the first few reads.
    """

    __slots__ = ("cals", "xmit_factor", "_smooth", "commands_us", "_plan", "_plan_cals")

    def __init__(self, cals: Sequence[ChannelCal] | None = None, xmit_factor: float = 1.0) -> None:
        self.cals: tuple[ChannelCal, ...] = tuple(cals) if cals is not None else default_cals()
        self.xmit_factor = xmit_factor
        self._smooth: list[int] = [0] * len(self.cals)
        self.commands_us: list[int] = [0] * len(self.cals)
        self._plan: tuple[tuple[int, float, float, float, float], ...] = ()
        self._plan_cals: tuple[ChannelCal, ...] | None = None

    def _plan_for(self, cals: tuple[ChannelCal, ...]) -> tuple:
        """Per channel ``(index, slope, offset, 1 - smooth, smooth, unit)``, rebuilt when
        ``cals`` is replaced (the same numbers the per-channel arithmetic reads from the table);
        ``unit``: slope 1, offset 0, no smoothing, where the arithmetic returns an integer pulse
        unchanged (exact below 2**53)."""
        self._plan = tuple((ch, c.slope, c.offset, 1.0 - c.smooth_factor, c.smooth_factor,
                            c.slope == 1.0 and c.offset == 0.0 and c.smooth_factor == 1.0)
                           for ch, c in enumerate(cals))
        self._plan_cals = cals
        return self._plan

    def process(self, raw_us: Sequence[int]) -> list[int]:
        """One ``readReceiver()``; returns (and keeps) ``receiverCommand`` in µs.

        ``raw_us`` may be longer than the calibration table (extra channels
        are ignored); a shorter one raises ``ValueError`` naming both sizes.
        """
        n = len(self.cals)
        if len(raw_us) < n:
            raise ValueError(f"ReceiverProcessor.process: got {len(raw_us)} channels, "
                             f"calibration has {n}")
        sm, cmd, xf = self._smooth, self.commands_us, self.xmit_factor
        plan = self._plan if self._plan_cals is self.cals else self._plan_for(self.cals)
        for ch, slope, offset, keep, f, unit in plan:
            r = raw_us[ch]
            if unit and type(r) is int and -_EXACT < r < _EXACT:
                s = sm[ch] = r                  # int(0·sm + 1·int(1·r + 0)) == r
            else:
                data = int(slope * r + offset)
                s = sm[ch] = int(sm[ch] * keep + data * f)
            cmd[ch] = int((s - MIDCOMMAND_US) * xf + MIDCOMMAND_US) if ch < _THROTTLE else s
        return list(cmd)

    def smooth_state(self) -> tuple[int, ...]:
        """The smoothing history (``receiverData`` smoothed per channel), a copy."""
        return tuple(self._smooth)

    def reset(self) -> None:
        """Forget the smoothing history."""
        self._smooth[:] = [0] * len(self.cals)
        self.commands_us[:] = [0] * len(self.cals)


def stick_to_rate_rad_s(command_us: int) -> float:
    """Rate target (rate mode, and yaw always): ``(cmd − 1500)·0.005`` rad/s.

    Sign is the stick's: the caller applies AeroQuad's nose-down-positive
    pitch convention.
    """
    return (command_us - MIDCOMMAND_US) * RATE_RAD_S_PER_US


def stick_to_angle_rad(command_us: int) -> float:
    """Attitude-mode angle target: ``(cmd − 1500)·0.0015`` rad (±0.75 rad)."""
    return (command_us - MIDCOMMAND_US) * ANGLE_RAD_PER_US


def is_attitude_mode(mode_us: int) -> bool:
    """MODE channel > 1500 µs selects ATTITUDE, otherwise RATE (``FlightCommandProcessor.h``)."""
    return mode_us > MIDCOMMAND_US
