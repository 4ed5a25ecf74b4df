"""The bridge's busy telemetry tick as it is now (SYS_STATUS and EXTENDED_SYS_STATE from the
vehicle's ``sys_status_state``, the frames of the due streams framed in the tick's own loop) sends,
datagram by datagram, what the readable paths (``MavlinkBridge.reference = True``: every builder's
message a Frame through ``send``, the sensor flags from ``status()``) send, on a scripted flight
with everything a busy tick meets: a gyro calibration's status texts before arming, arming and a
take-off (the scenario), parameter traffic (a list and a set), a mission upload answered item by
item, REQUEST_DATA_STREAM and SET_MESSAGE_INTERVAL mid-flight, a mode change, a forced disarm and
a reboot, at 100 and at 400 Hz."""
from __future__ import annotations

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
import pytest
from pymavlink.dialects.v20 import common as mavlink

from fcsim.config import load_vehicle
from fcsim.scenario import load_scenario
from fcsim.sitl_app import SitlApp, SitlOptions
from gcs_bridge.transport import LoopbackTransport
from tests.perf.test_bridge_bytes import SCENARIO, _gcs_script

SECONDS = 11.0


def _extra(mav: mavlink.MAVLink) -> dict[float, list]:
    """Sim second -> messages the ground station sends then (besides the pinned script)."""
    cmd = mav.command_long_encode
    return {
        0.5: [cmd(1, 1, mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 1, 0, 0, 0, 0, 0, 0)],
        2.8: [mav.mission_count_encode(1, 1, 2, 0)],
        3.2: [mav.request_data_stream_encode(1, 1, 6, 10, 1)],        # POSITION at 10 Hz
        3.4: [mav.request_data_stream_encode(1, 1, 0, 4, 1)],         # ALL at 4 Hz
        5.0: [cmd(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 105, 20_000, 0, 0, 0, 0, 0)],
        5.5: [mav.request_data_stream_encode(1, 1, 1, 0, 0)],         # RAW_SENSORS off
        6.5: [cmd(1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, 1, 100_000, 0, 0, 0, 0, 0)],
        8.0: [cmd(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 21196, 0, 0, 0, 0, 0)],
        8.6: [cmd(1, 1, mavlink.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 0, 1, 0, 0, 0, 0, 0, 0)],
        9.5: [cmd(1, 1, mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, 0, 1, 0, 0, 0, 0, 0, 0)],
    }


def _fly(reference: bool, loop_rate_hz: int):
    vehicle_end, gcs_end = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end],
                              scenario=load_scenario(SCENARIO), spins_per_frame=2,
                              loop_rate_hz=loop_rate_hz))
    app.bridge.reference = reference
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    script = _gcs_script(mav)              # keyed by 100 Hz frame
    per_s = loop_rate_hz // 100
    extra = {int(round(t * loop_rate_hz)): ms for t, ms in _extra(mav).items()}
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True

    def pack(m) -> bytes:
        b = m.pack(mav)
        mav.seq = (mav.seq + 1) % 256
        return b

    got: list[tuple[int, bytes]] = []
    frame = [0]

    def after_frame(_sim) -> bool:
        k = frame[0]
        frame[0] += 1
        for chunk in gcs_end.poll():
            got.append((k, chunk))
            for m in parser.parse_buffer(chunk) or ():
                if m.get_type() == "MISSION_REQUEST_INT":      # the upload's next item
                    gcs_end.send(pack(mav.mission_item_int_encode(
                        1, 1, m.seq, 3, 16, 0, 1, 0, 0, 0, 0, 473_977_000 + m.seq,
                        85_455_000, 10.0, 0)))
        if k % per_s == 0:
            for d in script.get(k // per_s, ()):
                gcs_end.send(d)
        for m in extra.get(k, ()):
            gcs_end.send(pack(m))
        return False

    try:
        app.sim.run(SECONDS, until=after_frame)
        stats = app.bridge.stats()
        fast_used = bool(app.bridge._wire)
    finally:
        app.close()
    return got, stats, fast_used


@pytest.mark.parametrize("loop_rate_hz", [100, 400])
def test_the_busy_tick_sends_the_readable_paths_datagrams(loop_rate_hz):
    fast, fast_stats, used = _fly(False, loop_rate_hz)
    ref, ref_stats, ref_used = _fly(True, loop_rate_hz)
    assert used and not ref_used
    tx, rx = ref_stats.tx, ref_stats.rx
    assert tx["SYS_STATUS"] > 20 and tx["EXTENDED_SYS_STATE"] > 10 and tx["STATUSTEXT"] >= 3
    assert tx.get("MISSION_ACK") == 1 and rx.get("MISSION_ITEM_INT") == 2
    assert rx.get("REQUEST_DATA_STREAM") == 3 and tx.get("PARAM_VALUE", 0) > 20
    assert tx["COMMAND_ACK"] >= 6
    assert len(fast) == len(ref) and len(ref) > 300
    for a, b in zip(fast, ref):
        assert a == b, (a[0], b[0])
    assert fast_stats == ref_stats
