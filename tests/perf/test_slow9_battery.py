"""The battery monitor's run (HAL reads bound, the status built positionally) leaves what the
readable run left: the same BatteryStatus, alarm count and latch, consumed charge, over a
seeded discharge through the warning and alarm levels, with auto-detected and configured
cells, the latch switched, the capacity unknown, a pack unplugged, and parameter sets."""
from __future__ import annotations

import numpy as np

from firmware_model.hal import PIN_BATTERY_A, PIN_BATTERY_V
from firmware_model.messages import BatteryStatus
from firmware_model.modules.battery import ALARM_SAMPLES, BatteryModule
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry


class ReadableRun(BatteryModule):
    """The monitor's run as it was written (the reference)."""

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


class _Clock:
    t = 0

    def now_us(self):
        return self.t


class _Analog:
    def __init__(self):
        self.volts = {PIN_BATTERY_V: 0.0, PIN_BATTERY_A: 0.0}

    def read_volts(self, pin):
        return self.volts.get(pin, 0.0)


class _Hal:
    def __init__(self):
        self.clock, self.analog = _Clock(), _Analog()


def test_battery_run_equals_the_readable_run():
    hal = _Hal()
    pf, pr = ParamRegistry(FIRMWARE_PARAMS), ParamRegistry(FIRMWARE_PARAMS)
    fast, ref = BatteryModule(hal, pf), ReadableRun(hal, pr)
    rng = np.random.default_rng(21)
    sets = {400: ("BAT_CAPACITY", 0.0), 700: ("BAT_CAPACITY", 1500.0), 900: ("BAT_CELLS", 3),
            1200: ("BAT_ALARM_CELL", 3.6), 1500: ("BAT_CELLS", 0), 1600: ("BAT_CELLS_LATCH", 0)}
    latched = alarms = 0
    remaining = set()
    for k in range(2000):
        hal.clock.t = k * 100_000
        v = 8.4 - 1.4 * k / 1000 + float(rng.normal(0.0, 0.05))       # 2S sagging below 3.4 V/cell
        if 1000 <= k < 1010 or k % 333 == 0:
            v = 0.0                                                    # unplugged
        hal.analog.volts[PIN_BATTERY_V] = v
        hal.analog.volts[PIN_BATTERY_A] = float(rng.uniform(0.0, 20.0))
        if k in sets:
            for p in (pf, pr):
                assert p.set(*sets[k]).name == "OK"
        if k % 500 == 250:
            fast.reset_alarm()
            ref.reset_alarm()
        fast.run()
        ref.run()
        assert fast.status == ref.status and repr(fast.status) == repr(ref.status), k
        assert type(fast.status) is BatteryStatus
        assert (fast._alarm_count, fast.alarm_latched, fast.consumed_mah, fast._auto_cells) == (
            ref._alarm_count, ref.alarm_latched, ref.consumed_mah, ref._auto_cells), k
        latched += fast.alarm_latched
        alarms += fast.status.warning
        remaining.add(fast.status.remaining_pct)
    assert latched > 100 and alarms > 100                             # the alarm paths flown
    assert -1 in remaining and max(remaining) > 0                     # capacity unknown and known
