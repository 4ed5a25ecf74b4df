"""Battery monitor at 10 Hz (AeroQuad ``BatteryMonitor.h``, aeroquad.md §6.3).

Voltage and current come from analog pins; cells are configured or
auto-detected (< 5.0 V one, < 8.6 V two, otherwise three); the alarm is below
cells × BAT_ALARM_CELL and the warning below 1.1 × that.  The alarm has to
persist for 50 samples (about 1 s at AeroQuad's rate; 5 s here at 10 Hz →
counted in samples as on the board) before it latches, and it latches until
disarm.
"""
from __future__ import annotations

from firmware_model.hal import PIN_BATTERY_A, PIN_BATTERY_V, Hal
from firmware_model.messages import BatteryStatus
from firmware_model.params import ParamRegistry

ALARM_SAMPLES = 10


class BatteryModule:
    def __init__(self, hal: Hal, params: ParamRegistry) -> None:
        self._hal = hal
        self._params = params
        self._last_us: int | None = None
        self.consumed_mah = 0.0
        self._alarm_count = 0
        self.alarm_latched = False
        self._auto_cells = 0
        self.status = BatteryStatus(0, 0.0, 0.0, 0.0, -1, 0, False, False)

    def cells(self, volts: float) -> int:
        n = int(self._params.get("BAT_CELLS"))
        if n:
            return n
        if self._auto_cells:
            return self._auto_cells
        n = 1 if volts < 5.0 else (2 if volts < 8.6 else 3)
        # AeroQuad detects once at start-up; re-detecting every sample would call a
        # sagging 2S pack at 4.9 V a healthy 1S one and never raise the alarm
        if volts > 0.5:
            self._auto_cells = n
        return n

    def reset_alarm(self) -> None:
        self._alarm_count = 0
        self.alarm_latched = False

    def run(self) -> None:
        now = self._hal.clock.now_us()
        v = self._hal.analog.read_volts(PIN_BATTERY_V)
        a = self._hal.analog.read_volts(PIN_BATTERY_A)
        if self._last_us is not None:
            self.consumed_mah += a * (now - self._last_us) / 3.6e6
        self._last_us = now
        cells = self.cells(v)
        alarm_v = cells * self._params.get("BAT_ALARM_CELL")
        below = 0.5 < v < alarm_v
        self._alarm_count = self._alarm_count + 1 if below else 0
        if self._alarm_count >= ALARM_SAMPLES:
            self.alarm_latched = True
        cap = self._params.get("BAT_CAPACITY")
        remaining = int(max(0.0, min(100.0, 100.0 * (1.0 - self.consumed_mah / cap)))) if cap > 0 else -1
        self.status = BatteryStatus(now, v, a, self.consumed_mah, remaining, cells,
                                    warning=v < 1.1 * alarm_v, critical=self.alarm_latched)
