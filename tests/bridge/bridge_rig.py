"""Bridge test rig (a uniquely named module: every test folder has a conftest): FakeVehicle + MavlinkBridge on a LoopbackTransport, driven by
the real Scheduler with a fake clock (no sleeps, no sockets)."""
from __future__ import annotations

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)

from pymavlink.dialects.v20 import common as mavlink

from fake_vehicle import FakeClock, FakeVehicle
from firmware_model.scheduler import Scheduler
from gcs_bridge.bridge import MavlinkBridge
from gcs_bridge.transport import LoopbackTransport

LOOP_HZ = 100
TICK_US = 1_000_000 // LOOP_HZ
GCS_SYSID, GCS_COMPID = 255, 190


class Rig:
    def __init__(self, **bridge_kwargs) -> None:
        self.clock = FakeClock(0)
        self.vehicle = FakeVehicle(self.clock)
        self.vehicle_end, self.gcs_end = LoopbackTransport.pair()
        self.persisted = 0
        kwargs = {"persist": self._persist, "loop_rate_hz": LOOP_HZ}
        kwargs.update(bridge_kwargs)
        self.bridge = MavlinkBridge(self.vehicle, [self.vehicle_end], **kwargs)
        self.scheduler = Scheduler(LOOP_HZ, self.bridge.tasks())
        self.gcs = mavlink.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        self.parser = mavlink.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=GCS_COMPID)
        self.inbox: list[tuple[int, object]] = []

    def _persist(self) -> None:
        self.persisted += 1

    def pack(self, msg) -> bytes:
        buf = msg.pack(self.gcs)
        self.gcs.seq = (self.gcs.seq + 1) % 256
        return buf

    def send(self, msg) -> None:
        self.gcs_end.send(self.pack(msg))

    def step(self, n: int = 1) -> list:
        """Advance ``n`` frames; returns the messages the GCS received meanwhile."""
        got = []
        for _ in range(n):
            self.clock.advance(TICK_US)
            self.scheduler.tick()
            for chunk in self.gcs_end.poll():
                for m in self.parser.parse_buffer(chunk) or ():
                    self.inbox.append((self.clock.t_us, m))
                    got.append(m)
        return got

    def of(self, type_: str, msgs=None) -> list:
        src = [m for _, m in self.inbox] if msgs is None else msgs
        return [m for m in src if m.get_type() == type_]

    def clear(self) -> None:
        self.inbox.clear()

    def command(self, cmd: int, *params: float, target_component: int = 1,
                confirmation: int = 0):
        p = list(params) + [0.0] * (7 - len(params))
        self.send(self.gcs.command_long_encode(1, target_component, cmd, confirmation, *p))
        return self.step(1)
