"""The bridge's receive and telemetry rows as closures (``MavlinkBridge.tasks()``, shortcuts on:
their idle tick with the bridge's parts bound once) send, log and count what the rows that are
the methods themselves send (``tasks(shortcuts=False)``), tick by tick, through everything
tests/bridge/test_tick_paths.py's script does to a tick (every stream due, rates set and reset
mid-flight, texts in bursts, an arm, home moving, raising builders, the mission index, reached
items, OFFBOARD), with and without the vehicle's ``outbox_quiet`` and ``outbox``, and on a
heartbeat check's ticks."""
from __future__ import annotations

import io

import pytest

from bridge_rig import Rig
from firmware_model.scheduler import Scheduler
from gcs_bridge.bridge import STATUS_CHECK_EVERY, MavlinkBridge
from gcs_bridge.tlog import TlogWriter
from test_tick_paths import (TICKS, NoOutboxVehicle, OutboxOnlyVehicle, ReachingVehicle,
                             _script)


class CountingQuiet(ReachingVehicle):
    """Counts the quiet questions."""

    def __init__(self, clock=None) -> None:
        super().__init__(clock)
        self.asked = 0

    def outbox_quiet(self, before_us, home, current):
        self.asked += 1
        return super().outbox_quiet(before_us, home, current)


def _default_rates(rig: Rig, k: int) -> None:
    """The script at the default stream rates (no 100 Hz streams from tick 5): most ticks are
    quiet, and the arm, mode, home, texts, index and reached items land between streams."""
    if k != 5:
        _script(rig, k)
    if k == 63:
        rig.vehicle.set_status(armed=False)      # a state change on a quiet stretch


def _run(shortcuts: bool, vehicle, script=_script):
    tlog_file = io.BytesIO()
    rig = Rig(tlog=TlogWriter(tlog_file))
    rig.vehicle = vehicle(rig.clock)
    rig.bridge = MavlinkBridge(rig.vehicle, [rig.vehicle_end], loop_rate_hz=100,
                               tlog=rig.bridge._tlog)
    rows = rig.bridge.tasks(shortcuts=shortcuts)
    methods = {t.name: t.fn == getattr(rig.bridge, n) for t, (_, n, *_r) in
               zip(rows, __import__("gcs_bridge.bridge", fromlist=["TASKS"]).TASKS)}
    assert methods == {"gcs_rx": not shortcuts, "gcs_telemetry": not shortcuts,
                       "gcs_heartbeat": True, "gcs_params": True}
    rig.scheduler = Scheduler(100, rows)
    sent: list[bytes] = []
    ticks = []
    for k in range(TICKS):
        script(rig, k)
        if k == 333:
            rig.bridge.reference = True          # the readable paths from here, then back
        if k == 366:
            rig.bridge.reference = False
        rig.clock.advance(10_000)
        rig.scheduler.tick()
        sent.append(b"".join(rig.gcs_end.poll()))
        ticks.append(rig.bridge._status_tick)
    stats = rig.bridge.stats()
    rig.bridge.close()
    return sent, tlog_file.getvalue(), stats, ticks, getattr(rig.vehicle, "asked", None)


@pytest.mark.parametrize("script", [_script, _default_rates])
@pytest.mark.parametrize("vehicle", [CountingQuiet, OutboxOnlyVehicle, NoOutboxVehicle])
def test_the_row_closures_send_what_the_methods_send_tick_by_tick(vehicle, script):
    fast, fast_tlog, fast_stats, fast_ticks, asked = _run(True, vehicle, script)
    ref, ref_tlog, ref_stats, ref_ticks, ref_asked = _run(False, vehicle, script)
    for k, (a, b) in enumerate(zip(fast, ref)):
        assert a == b, f"tick {k} differs"
    assert fast_tlog == ref_tlog and len(ref_tlog) > (100_000 if script is _script else 10_000)
    assert fast_stats == ref_stats and ref_stats.tx["STATUSTEXT"] == 54
    if script is _default_rates:
        assert sum(1 for b in ref if not b) > TICKS // 2      # mostly quiet ticks
        assert ref_stats.tx["HEARTBEAT"] >= 5                 # arm, disarm, mode: extra beats
    assert fast_ticks == ref_ticks and STATUS_CHECK_EVERY - 1 in ref_ticks
    if vehicle is CountingQuiet:
        assert asked == ref_asked > 0           # once a tick, as the method asks


def test_a_quiet_vehicle_is_asked_once_a_tick_by_the_closure_and_nothing_else_runs():
    rig = Rig()
    rig.vehicle = CountingQuiet(rig.clock)
    rig.bridge = MavlinkBridge(rig.vehicle, [rig.vehicle_end], loop_rate_hz=100)
    rig.scheduler = Scheduler(100, rig.bridge.tasks())
    rig.step(150)                                  # booted: the first streams went
    rig.gcs_end.poll()
    start = rig.clock.now_us()
    nxt = rig.bridge.streams.next_due_us
    quiet_ticks = (nxt - start) // 10_000 - 1
    assert quiet_ticks >= 3
    asked0, sent0 = rig.vehicle.asked, rig.bridge._mav.seq
    tick0 = rig.bridge._status_tick
    rig.step(quiet_ticks)
    checks = sum(1 for k in range(1, quiet_ticks + 1)
                 if (tick0 + k) % STATUS_CHECK_EVERY == 0)
    assert rig.bridge._mav.seq == sent0            # nothing sent
    # once a tick: by the closure, or on a heartbeat check's tick by the method alone
    assert checks >= 1 and rig.vehicle.asked - asked0 == quiet_ticks
