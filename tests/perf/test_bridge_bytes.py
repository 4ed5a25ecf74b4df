"""The MAVLink bytes a seeded lockstep flight sends are pinned (issue 16: the bridge's fast paths
change no byte).

A scripted ground station on an in-memory link (no sockets, no wall clock: the receive budget is
off in lockstep, signing is off, SYSTEM_TIME has no epoch) flies the benchmark scenario while it
sends heartbeats, a parameter list request, a parameter set, a REQUEST_MESSAGE, a
SET_MESSAGE_INTERVAL, a mode command, MANUAL_CONTROL and a garbage datagram. Every byte the vehicle
sends (telemetry streams, heartbeats, replies, STATUSTEXTs, drop reports) is hashed in order, and the
frames in them are counted (since the bridge's speed work the frames of one tick share a
datagram: the bytes and the frames are what must not change, not the datagram boundaries). The
digest was computed on the code before the bridge's speed work and must never be re-pinned for a
speed change: a fast path that changes one byte is wrong.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
from pymavlink.dialects.v20 import common as mavlink

from fcsim.config import load_vehicle
from fcsim.scenario import load_scenario
from fcsim.sitl_app import SitlApp, SitlOptions
from gcs_bridge.bridge import MAX_DATAGRAM_BYTES
from gcs_bridge.framing import datagram_frames
from gcs_bridge.transport import LoopbackTransport

SCENARIO = Path(__file__).resolve().parents[2] / "benchmarks" / "hover_steps.toml"
#: SHA-256 of every byte sent, in order, computed before the bridge's speed work (issue 16), and
#: the number of frames in them (then one datagram each; since a tick's frames share a datagram)
PINNED_SHA256 = "41e8797c561a5306eac21ff91f351d240f4a74ee9f6d166cd39fcc1df6876b4c"
PINNED_FRAMES = 966


def _gcs_script(gcs: mavlink.MAVLink) -> dict[int, list[bytes]]:
    """Frame number -> datagrams the ground station sends after that frame."""
    def pack(m) -> bytes:
        b = m.pack(gcs)
        gcs.seq = (gcs.seq + 1) % 256
        return b

    plan: dict[int, list] = {}
    for f in range(0, 1000, 100):          # 1 Hz GCS heartbeat
        plan.setdefault(f, []).append(gcs.heartbeat_encode(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE))
    plan.setdefault(30, []).append(gcs.param_request_list_encode(1, 1))
    plan.setdefault(120, []).append(gcs.command_long_encode(
        1, 1, mavlink.MAV_CMD_REQUEST_MESSAGE, 0, 148, 0, 0, 0, 0, 0, 0))
    plan.setdefault(150, []).append(gcs.command_long_encode(
        1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 30, 50_000, 0, 0, 0, 0, 0))
    plan.setdefault(180, []).append(gcs.param_set_encode(
        1, 1, b"ALT_BUMP_US", 80.0, mavlink.MAV_PARAM_TYPE_REAL32))
    plan.setdefault(200, []).append(gcs.timesync_encode(0, 123_456_789))
    plan.setdefault(210, []).append(gcs.ping_encode(2_100_000, 7, 0, 0))
    for f in range(220, 240):
        plan.setdefault(f, []).append(gcs.manual_control_encode(1, 0, 0, 0, 0, 0))
    plan.setdefault(450, []).append(gcs.command_long_encode(
        1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 3 << 16, 0, 0, 0, 0, 0))
    out = {f: [pack(m) for m in ms] for f, ms in plan.items()}
    out.setdefault(300, []).append(b"\xfd\x09garbage, not a frame")
    return out


def _fly(reference: bool = False) -> tuple[str, int, int, int]:
    """(SHA-256 of the sent bytes, frames, bytes, datagrams) of the scripted 10 s flight;
    ``reference``: the bridge's readable paths (``MavlinkBridge.reference``)."""
    vehicle_end, gcs_end = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end],
                              scenario=load_scenario(SCENARIO), spins_per_frame=5))
    app.bridge.reference = reference
    script = _gcs_script(mavlink.MAVLink(None, srcSystem=255, srcComponent=190))
    digest = hashlib.sha256()
    counts = [0, 0, 0, 0]               # sim frames, MAVLink frames, bytes, datagrams

    def after_frame(_sim) -> bool:
        for chunk in gcs_end.poll():
            spans = datagram_frames(chunk)
            assert spans is not None and len(chunk) <= MAX_DATAGRAM_BYTES, chunk   # whole frames
            digest.update(chunk)
            counts[1] += len(spans)
            counts[2] += len(chunk)
            counts[3] += 1
        for d in script.get(counts[0], ()):
            gcs_end.send(d)
        counts[0] += 1
        return False

    try:
        app.sim.run(10.0, until=after_frame)
    finally:
        app.close()
    return digest.hexdigest(), counts[1], counts[2], counts[3]


def test_sent_mavlink_bytes_are_pinned():
    sha, frames, nbytes, datagrams = _fly()
    assert frames > 900 and nbytes > 30_000, (frames, nbytes)
    assert (sha, frames) == (PINNED_SHA256, PINNED_FRAMES)
    assert datagrams < frames / 2           # the frames of a tick leave in one datagram
