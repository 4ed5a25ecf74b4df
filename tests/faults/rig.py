"""A SITL vehicle (SitlApp: simulation + bridge + SIM_ faults) with pymavlink ground
stations on LoopbackTransports, stepped in lockstep: no sockets, no sleeps."""
from __future__ import annotations

import gcs_bridge  # noqa: F401  (MAVLink 2 before any mavutil import)

from pymavlink.dialects.v20 import common as mavlink

from fcsim.config import load_vehicle
from fcsim.sitl_app import SitlApp, SitlOptions
from gcs_bridge.transport import LoopbackTransport

GCS_SYSID = 255


class Gcs:
    """One pymavlink peer: a packer, a parser and its end of the loopback."""

    def __init__(self, end: LoopbackTransport, compid: int, key: bytes | None = None) -> None:
        self.end = end
        self.mav = mavlink.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=compid)
        self.parser = mavlink.MAVLink(None, srcSystem=GCS_SYSID, srcComponent=compid)
        self.parser.robust_parsing = True
        if key is not None:
            for m in (self.mav, self.parser):
                m.signing.secret_key = key
                m.signing.sign_outgoing = True
                m.signing.link_id = compid & 0xFF
        self.inbox: list = []
        self.sent = 0

    def send(self, msg) -> None:
        self.end.send(msg.pack(self.mav))
        self.mav.seq = (self.mav.seq + 1) % 256
        self.sent += 1

    def heartbeat(self) -> None:
        self.send(self.mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))

    def param_set(self, name: str, value: float) -> None:
        self.send(self.mav.param_set_encode(1, 1, name.encode(), value, mavlink.MAV_PARAM_TYPE_REAL32))

    def param_read(self, name: str) -> None:
        self.send(self.mav.param_request_read_encode(1, 1, name.encode(), -1))

    def command(self, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(self.mav.command_long_encode(1, 1, cmd, 0, *p))

    def poll(self) -> list:
        got = []
        for chunk in self.end.poll():
            for m in self.parser.parse_buffer(chunk) or ():
                if m.get_type() != "BAD_DATA":
                    got.append(m)
        self.inbox.extend(got)
        return got

    def of(self, type_: str) -> list:
        return [m for m in self.inbox if m.get_type() == type_]


class SitlRig:
    """``SitlApp`` with ``n_gcs`` loopback ground stations."""

    def __init__(self, n_gcs: int = 1, *, seed: int = 3, signing_key: bytes | None = None,
                 gcs_keys: list | None = None, **opts) -> None:
        pairs = [LoopbackTransport.pair() for _ in range(n_gcs)]
        self.app = SitlApp(SitlOptions(vehicle=opts.pop("vehicle", None) or load_vehicle(), seed=seed,
                                       transports=[a for a, _ in pairs], signing_key=signing_key, **opts))
        self.sim = self.app.sim
        keys = gcs_keys or [None] * n_gcs
        self.gcs = [Gcs(b, 190 + i, keys[i]) for i, (_, b) in enumerate(pairs)]

    @property
    def bridge(self):
        return self.app.bridge

    def step(self, frames: int = 1, heartbeat_every: int = 0) -> None:
        """Advance ``frames`` firmware frames; each GCS sends a heartbeat every N frames."""
        for k in range(frames):
            if heartbeat_every and self.sim.frames % heartbeat_every == 0:
                for g in self.gcs:
                    g.heartbeat()
            self.sim.step_frame()
            for g in self.gcs:
                g.poll()

    def run_s(self, seconds: float, heartbeat_every: int = 0) -> None:
        self.step(int(round(seconds * 1e6 / self.sim.frame_us)), heartbeat_every)

    def close(self) -> None:
        self.app.close()
