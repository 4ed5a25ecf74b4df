"""The telemetry row's closure answers the heartbeat check's tick (every STATUS_CHECK_EVERY-th)
itself when it is quiet: tick by tick it sends what the method rows (``tasks(shortcuts=False)``)
send, asks the vehicle as often, and an arm, a mode or a system-state change that no message
announced still gets its extra heartbeat at the next check."""
from __future__ import annotations

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)

from bridge_rig import Rig
from fake_vehicle import FakeVehicle
from firmware_model.messages import FlightMode, StatusText, SystemState
from firmware_model.scheduler import Scheduler
from gcs_bridge.bridge import MavlinkBridge
from gcs_bridge.framing import datagram_frames


class ProbedVehicle(FakeVehicle):
    """outbox/outbox_quiet as the firmware's, counting what the telemetry row asks."""

    def __init__(self, clock=None) -> None:
        super().__init__(clock)
        self.calls = {"quiet": 0, "outbox": 0, "state": 0}

    def drain_mission_reached(self) -> list[int]:
        return []

    def outbox(self):
        self.calls["outbox"] += 1
        return (self.clock.now_us(), self.home_value, len(self.texts), 0, self.current)

    def outbox_quiet(self, before_us: int, home, current: int) -> bool:
        self.calls["quiet"] += 1
        return (self.clock.now_us() < before_us and self.home_value is home and not self.texts
                and self.current == current)

    def heartbeat_state(self):
        self.calls["state"] += 1
        return super().heartbeat_state()


def _script(v: ProbedVehicle, k: int) -> None:
    if k == 103:
        v.set_status(armed=True, system_state=SystemState.ACTIVE)
    if k == 131:
        v.set_status(mode=FlightMode.ALT_HOLD)
    if k == 150:
        v.texts.append(StatusText(v.now_us(), 6, "a text between two checks"))
    if k == 177:
        v.set_status(system_state=SystemState.CRITICAL)
    if k == 244:
        v.set_status(armed=False, system_state=SystemState.STANDBY)


def _run(shortcuts: bool, ticks: int = 320):
    rig = Rig()
    v = rig.vehicle = ProbedVehicle(rig.clock)
    rig.bridge = MavlinkBridge(v, [rig.vehicle_end], loop_rate_hz=100)
    rig.scheduler = Scheduler(100, rig.bridge.tasks(shortcuts=shortcuts))
    sent, heartbeats = [], []
    for k in range(ticks):
        _script(v, k)
        rig.clock.advance(10_000)
        rig.scheduler.tick()
        chunk = b"".join(rig.gcs_end.poll())
        sent.append(chunk)
        for a, b in datagram_frames(chunk) or ():
            if chunk[a + 7] == 0 and chunk[a + 8] == 0 and chunk[a + 9] == 0:   # HEARTBEAT id
                heartbeats.append(k)
    stats = rig.bridge.stats()
    rig.bridge.close()
    return sent, heartbeats, dict(v.calls), stats


def test_the_row_closure_answers_the_check_tick_as_the_method_row():
    fast, fast_hb, fast_calls, fast_stats = _run(True)
    ref, ref_hb, ref_calls, ref_stats = _run(False)
    for k, (a, b) in enumerate(zip(fast, ref)):
        assert a == b, f"tick {k} differs"
    assert fast_calls == ref_calls and fast_stats == ref_stats
    assert fast_hb == ref_hb
    # each unannounced change got its heartbeat within STATUS_CHECK_EVERY ticks (50 ms)
    for change in (103, 131, 177, 244):
        assert any(change <= k < change + 5 for k in fast_hb), (change, fast_hb)
    # every tick asked outbox_quiet (after the first); 1 Hz heartbeats + 4 changes' extras
    assert fast_calls["quiet"] >= 300 and len(fast_hb) == 4 + 4
