"""Battery monitor at 10 Hz (AeroQuad ``Libraries/AQ_BatteryMonitor/BatteryMonitor.h``).

Voltage and current come from analog pins; cells are configured or
auto-detected (< 5.0 V one, < 8.6 V two, otherwise three); the alarm is below
cells × BAT_ALARM_CELL and the warning below 1.1 × that.

Where this differs from AeroQuad v3.2, and the switch that gives AeroQuad's form:

* AeroQuad re-evaluates the auto cell count on every read (a 2S pack sagging
  below 5.0 V then reads as a healthy 1S); fcsim detects it once and keeps it
  (``BAT_CELLS_LATCH`` = 1; 0 re-evaluates, as AeroQuad);
* AeroQuad's auto-descent (``AeroQuad/FlightControlProcessor.h``) counts alarm
  readings at its 50 Hz throttle rate and acts after 50 of them (1 s; the
  count does not need to be consecutive and is never reset in flight); fcsim
  counts 10 consecutive readings at this monitor's 10 Hz (also 1 s);
* the latch lasts until disarm in both;
* the throttle ceiling: AeroQuad ramps from the throttle at the alarm (at least
  1450) down to 1450 µs over 60 s (:func:`descent_ceiling_us`, with
  ``FS_BAT_THR_US`` = 1450 and ``FS_BAT_RAMP_S`` = 60); fcsim caps at once just
  under the learnt hover throttle (``FS_BAT_THR_US`` = 0), because 1450 µs is
  above this small vehicle's hover and would never descend.
"""
from __future__ import annotations

from firmware_model.hal import PIN_BATTERY_A, PIN_BATTERY_V, Hal
from firmware_model.messages import BatteryStatus, positional_builder
from firmware_model.params import ParamRegistry

ALARM_SAMPLES = 10
#: ``BatteryStatus(*fields)``, positional (the monitor's one message, built every run)
_new_status = positional_builder(BatteryStatus)


def descent_ceiling_us(start_throttle_us: int, target_us: int, elapsed_ms: int, ramp_ms: int) -> int:
    """AeroQuad's auto-descent ceiling: Arduino ``map(elapsed, 0, ramp, start, target)``, not below target.

    ``start_throttle_us`` is the throttle when the ramp began, raised to ``target_us``
    if it was lower; integer arithmetic truncating toward zero, as the AVR's ``long``.
    """
    start = max(int(start_throttle_us), int(target_us))
    if ramp_ms <= 0:
        return int(target_us)
    num = int(elapsed_ms) * (int(target_us) - start)
    step = abs(num) // int(ramp_ms)
    mapped = start + (step if num >= 0 else -step)
    return max(mapped, int(target_us))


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
        # AeroQuad re-detects on every read (BAT_CELLS_LATCH 0); that calls a sagging 2S
        # pack at 4.9 V a healthy 1S one and never raises the alarm, so fcsim keeps the first
        if volts > 0.5 and self._params.get("BAT_CELLS_LATCH"):
            self._auto_cells = n
        return n

    def reset_alarm(self) -> None:
        self._alarm_count = 0
        self.alarm_latched = False

    def run(self) -> None:
        hal = self._hal
        now = hal.clock.now_us()
        read_volts = hal.analog.read_volts
        v = read_volts(PIN_BATTERY_V)
        a = read_volts(PIN_BATTERY_A)
        if self._last_us is not None:
            self.consumed_mah += a * (now - self._last_us) / 3.6e6
        self._last_us = now
        cells = self.cells(v)
        get = self._params.get
        alarm_v = cells * get("BAT_ALARM_CELL")
        below = 0.5 < v < alarm_v
        self._alarm_count = count = self._alarm_count + 1 if below else 0
        if count >= ALARM_SAMPLES:
            self.alarm_latched = True
        cap = get("BAT_CAPACITY")
        mah = self.consumed_mah
        remaining = int(max(0.0, min(100.0, 100.0 * (1.0 - mah / cap)))) if cap > 0 else -1
        # BatteryStatus(now, v, a, mah, remaining, cells, warning=..., critical=...), positional
        self.status = _new_status(now, v, a, mah, remaining, cells, v < 1.1 * alarm_v,
                                  self.alarm_latched)
