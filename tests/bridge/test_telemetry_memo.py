"""The telemetry tick reads the vehicle once per value: the builders of one tick share the
status, the GPS fix and the time; outside a tick every read is fresh."""
from __future__ import annotations

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
from pymavlink.dialects.v20 import common as mavlink

from gcs_bridge import telemetry as tm
from gcs_bridge.streams import STREAMS
from gcs_bridge.wire_pack import FrameEncoder, pack

from fake_vehicle import FakeVehicle


class CountingVehicle(FakeVehicle):
    def __init__(self) -> None:
        super().__init__()
        self.reads: dict[str, int] = {}

    def _count(self, name: str) -> None:
        self.reads[name] = self.reads.get(name, 0) + 1

    def gps(self):
        self._count("gps")
        return super().gps()

    def attitude(self):
        self._count("attitude")
        return super().attitude()

    def altitude(self):
        self._count("altitude")
        return super().altitude()

    def now_us(self):
        self._count("now_us")
        return super().now_us()

    def status(self):
        self._count("status")
        return super().status()


def _ctx(v):
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    return tm.TelemetryContext(v, FrameEncoder(mav), sysid=1, compid=1, capabilities=0), mav


def _frames(ctx, mav) -> list[bytes]:
    out = []
    for sd in STREAMS:
        if sd.default_rate_hz > 0:
            m = sd.builder(ctx)
            if m is not None:
                out.append(pack(m, mav))
    return out


def test_one_tick_reads_each_value_once_and_builds_the_same_bytes():
    v = CountingVehicle()
    v.clock.advance(1_234_567)
    ctx, mav = _ctx(v)
    fresh = _frames(ctx, mav)                   # outside a tick: every builder reads afresh
    assert v.reads["gps"] >= 4 and v.reads["attitude"] >= 4 and v.reads["now_us"] >= 10
    assert v.reads["status"] == 2               # SYS_STATUS and EXTENDED_SYS_STATE
    v.reads.clear()
    ctx.memo_status(True, v.now_us())
    v.reads.clear()
    memo = _frames(ctx, mav)
    ctx.memo_status(False)
    assert memo == fresh
    assert v.reads["gps"] == 1 and v.reads["status"] == 1 and "now_us" not in v.reads, v.reads
    # after the tick the values are read again: a new fix is seen
    v.gps_value = None
    assert ctx.gps() is None and ctx.now_us() == 1_234_567
    v.clock.advance(10_000)
    assert ctx.now_us() == 1_244_567


def test_a_tick_without_a_fix_keeps_none_and_does_not_read_again():
    v = CountingVehicle()
    v.gps_value = None
    ctx, _ = _ctx(v)
    ctx.memo_status(True, 0)
    assert ctx.gps() is None and ctx.gps() is None
    assert v.reads["gps"] == 1
    ctx.memo_status(False)
