"""Receiver input at 50 Hz: capture, ground-station overrides, loss detection.

The pilot's sticks arrive as pulse widths (HAL ``RcInput``).  A ground station
may stand in for them: RC_CHANNELS_OVERRIDE replaces individual channels,
MANUAL_CONTROL replaces roll/pitch/yaw/throttle; either expires after
``OVERRIDE_TIMEOUT_US`` without a refresh.  AeroQuad v3.2 has no receiver-loss
detection (it holds the last pulses); here a loss is "no valid frame for
FS_RC_TIMEOUT" or a throttle pulse below ``FS_THROTTLE_US`` (the receiver's
own failsafe output), and the commander decides what to do about it.
"""
from __future__ import annotations

from typing import Sequence

from firmware_model.hal import Hal
from firmware_model.lib.rc import Channel, ChannelCal, ReceiverProcessor, default_cals
from firmware_model.messages import ManualControl
from firmware_model.params import ParamRegistry

CHANNELS = 8
OVERRIDE_TIMEOUT_US = 1_000_000
#: a throttle pulse below this is a receiver's own failsafe output, not a pilot's stick
#: (ArduPilot FS_THR_VALUE default; receivers are set to send ~950 µs on loss)
FS_THROTTLE_US = 975
#: what the firmware uses for a channel that never saw a pulse, µs
NEUTRAL_US = (1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000)
#: channel indices as plain ints (an IntEnum member is a slower list index)
_ROLL, _PITCH, _YAW, _THROTTLE = (int(c) for c in (Channel.ROLL, Channel.PITCH, Channel.YAW,
                                                  Channel.THROTTLE))


class ReceiverModule:
    def __init__(self, hal: Hal, params: ParamRegistry) -> None:
        self._hal = hal
        self._params = params
        self._version = -1
        self._timeout_us = 0             # FS_RC_TIMEOUT in µs, read when the parameters change
        self._proc = ReceiverProcessor(default_cals(CHANNELS))
        self.commands_us: list[int] = list(NEUTRAL_US)
        self.raw_us: list[int] = [0] * CHANNELS
        self._override: list[int] = [0] * CHANNELS
        self._override_us = -OVERRIDE_TIMEOUT_US
        self._manual: ManualControl | None = None
        self.rc_seen = False
        self.rc_lost = False
        #: the inputs of the last run (raw pulses as read, rc_seen, rc_lost, the commands
        #: list it left) when that run was at a fixed point (see run); None: the next run
        #: goes the whole way
        self._still_key: tuple | None = None
        # the HAL's clock and receiver, bound once (the HAL outlives the module)
        self._now_us = hal.clock.now_us
        self._channels_us = hal.rc.channels_us
        self._last_frame_us = hal.rc.last_frame_us

    def set_override(self, channels_us: Sequence[int]) -> None:
        vals = [int(c) if 800 <= c <= 2200 else 0 for c in list(channels_us)[:CHANNELS]]
        self._override[:len(vals)] = vals
        self._override_us = self._hal.clock.now_us()

    def set_manual(self, control: ManualControl) -> None:
        self._manual = control

    def _refresh_params(self) -> None:
        p = self._params
        self._version = p.version
        cals = list(default_cals(CHANNELS))
        cals[Channel.YAW] = ChannelCal(smooth_factor=p.get("RC_YAW_SMOOTH"))
        self._proc.cals = tuple(cals)
        self._proc.xmit_factor = p.get("RC_XMIT_FACTOR")
        self._timeout_us = int(p.get("FS_RC_TIMEOUT") * 1e6)

    def run(self) -> None:
        """50 Hz ``readPilotCommands`` front half: read, merge overrides, smooth.

        A run whose inputs equal those of a run that changed nothing (no ground-station
        override or joystick within the timeout, the same pulses read, the same
        rc_seen/rc_lost, the commands and the smoothing state out equal to those in, the
        same parameter version) would compute the same again: it keeps its results."""
        if self._params.version != self._version:
            self._refresh_params()
            self._still_key = None
        now = self._now_us()
        src = self._channels_us()
        last = self._last_frame_us()
        rc_seen = self.rc_seen or last > 0
        self.rc_seen = rc_seen
        key = self._still_key
        if key is not None and now - self._override_us > OVERRIDE_TIMEOUT_US and (
                self._manual is None or now - self._manual.timestamp_us > OVERRIDE_TIMEOUT_US):
            thr = src[_THROTTLE] if len(src) > _THROTTLE else 0
            rc_lost = rc_seen and (now - last > self._timeout_us or 0 < thr < FS_THROTTLE_US)
            if (rc_lost is key[2] and rc_seen is key[1] and self.commands_us is key[3]
                    and src == key[0]):
                self.rc_lost = rc_lost
                return                       # a fixed point: the same inputs give the same outputs
        self._full_run(now, src, last)

    def _full_run(self, now: int, src: Sequence[int], last: int) -> None:
        """The whole run (see :meth:`run`); notes whether it was a fixed point."""
        raw = list(src)[:CHANNELS]
        if len(raw) < CHANNELS:
            raw += [0] * (CHANNELS - len(raw))
        thr = raw[_THROTTLE]
        self.rc_lost = self.rc_seen and (now - last > self._timeout_us or 0 < thr < FS_THROTTLE_US)
        # a channel without a valid pulse holds its last value once frames were seen
        held = self.commands_us if self.rc_seen else NEUTRAL_US
        merged = [r if 900 <= r <= 2100 else h for r, h in zip(raw, held)]
        if self.rc_lost:
            merged = list(self.commands_us)  # hold the last pulses, like AeroQuad
        gcs = joystick = False
        if now - self._override_us <= OVERRIDE_TIMEOUT_US:
            merged = [o if o else m for o, m in zip(self._override, merged)]
            gcs = True
        mc = self._manual
        if mc is not None and now - mc.timestamp_us <= OVERRIDE_TIMEOUT_US:
            merged[_ROLL] = 1500 + max(-1000, min(1000, mc.y)) // 2
            merged[_PITCH] = 1500 + max(-1000, min(1000, mc.x)) // 2
            merged[_YAW] = 1500 + max(-1000, min(1000, mc.r)) // 2
            merged[_THROTTLE] = 1000 + max(0, min(1000, mc.z))
            gcs = joystick = True
        self.gcs_controlled = gcs
        self.joystick_throttle = joystick
        self.raw_us = raw
        before = self.commands_us
        proc = self._proc
        smooth_in = proc.smooth_state()
        out = proc.process(merged)
        still = not gcs and out == before and proc.smooth_state() == smooth_in
        self.commands_us = before if still else out
        self._still_key = (list(src), self.rc_seen, self.rc_lost, before) if still else None

    gcs_controlled = False
    joystick_throttle = False      # the throttle is a ground station's MANUAL_CONTROL z

    @property
    def rc_present(self) -> bool:
        """A receiver is delivering valid frames."""
        return self.rc_seen and not self.rc_lost

    @property
    def pilot_present(self) -> bool:
        """Someone is flying: RC, or MANUAL_CONTROL / RC_CHANNELS_OVERRIDE within the timeout."""
        return (self.rc_seen and not self.rc_lost) or self.gcs_controlled   # rc_present, inline

    @property
    def throttle_us(self) -> int:
        return self.commands_us[Channel.THROTTLE]

    def channel(self, ch: int) -> int:
        return self.commands_us[ch]
