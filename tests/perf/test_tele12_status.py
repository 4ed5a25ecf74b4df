"""The firmware's ``sys_status_state`` (firmware_model/api.py: what SYS_STATUS and
EXTENDED_SYS_STATE say, without building the status) is what ``status()`` says, read through
``sys_status_state_of`` (gcs_bridge/telemetry.py), at every frame of a flight through the
gyro calibration (disarmed, pre-arm failing), arming, a take-off, altitude hold, a landing,
sensor faults (GPS stuck and dead, magnetometer and accelerometer dead, range finder dead,
receiver silent, battery low) and a reboot; and the SYS_STATUS masks remembered per state
are the masks computed afresh."""
from __future__ import annotations

from pathlib import Path

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)

from fcsim.config import load_vehicle
from fcsim.scenario import load_scenario
from fcsim.sitl_app import SitlApp, SitlOptions
from firmware_model.messages import LandedState
from gcs_bridge import telemetry as tm
from gcs_bridge.transport import LoopbackTransport

SCENARIO = Path(__file__).resolve().parents[2] / "benchmarks" / "hover_steps.toml"

#: frame (100 Hz) -> what happens before it
_FAULTS = {
    700: ("SIM_GPS_FAIL", 1), 760: ("SIM_GPS_FAIL", 2), 820: ("SIM_GPS_FAIL", 0),
    850: ("SIM_MAG_FAIL", 2), 1000: ("SIM_MAG_FAIL", 0),
    1001: ("SIM_RC_FAIL", 1), 1150: ("SIM_RC_FAIL", 0),
    1151: ("SIM_BATT_VOLTAGE", 6.0), 1300: ("SIM_BATT_VOLTAGE", 0),
    1301: ("SIM_ACC_FAIL", 2),
}


def test_sys_status_state_is_the_status_through_a_flight_with_faults():
    vehicle_end, _gcs = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end],
                              scenario=load_scenario(SCENARIO), spins_per_frame=1))
    api = app.sim.api
    frame = [0]
    seen: set = set()
    checked = [0]

    def after_frame(sim) -> bool:
        k = frame[0]
        frame[0] += 1
        fast = api.sys_status_state()
        ref = tm.sys_status_state_of(api.status())
        assert fast == ref, (k, fast, ref)
        assert [type(v) for v in fast[3] + fast[4]] == [type(v) for v in ref[3] + ref[4]], k
        seen.add(fast)
        checked[0] += 1
        if k in _FAULTS:
            name, value = _FAULTS[k]
            sim.params.set(name, value)
        if k == 1450:
            api.disarm(force=True)
        if k == 1500:
            assert api.reboot().accepted
        return False

    try:
        app.sim.run(16.0, until=after_frame)
    finally:
        app.close()
    assert checked[0] >= 1590
    landed = {s[2] for s in seen}
    assert {LandedState.ON_GROUND, LandedState.TAKEOFF, LandedState.IN_AIR} <= landed, landed
    assert {s[0] for s in seen} == {False, True} and {s[1] for s in seen} == {False, True}
    assert len({s[3] for s in seen}) >= 3 and len({s[4] for s in seen}) >= 5, seen
    for armed, prearm_ok, _, present, healthy in seen:   # the remembered masks are the masks
        tm._MASKS.clear()
        first = tm.sensor_masks(armed, prearm_ok, present, healthy)
        assert first == tm.sensor_masks(armed, prearm_ok, present, healthy)


def test_the_sys_status_bytes_of_the_state_reader_are_the_status_bytes():
    """SYS_STATUS and EXTENDED_SYS_STATE built from the reader and from ``status()`` frame the
    same bytes, in a tick and outside one, for each state of a disarmed and an armed vehicle."""
    from pymavlink.dialects.v20 import common as mavlink

    from gcs_bridge import wire_pack

    vehicle_end, _gcs = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end],
                              scenario=load_scenario(SCENARIO), spins_per_frame=1))
    api = app.sim.api
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    ctxs = [tm.TelemetryContext(api, wire_pack.PayloadEncoder(mav), sysid=1, compid=1,
                                capabilities=0, state_reader=r)
            for r in (None, api.sys_status_state)]
    try:
        for t in (1.0, 2.0, 3.5, 5.0):
            app.sim.run(t - app.sim.api.now_us() / 1e6)
            for memo in (False, True):
                got = []
                for ctx in ctxs:
                    ctx.memo_status(memo, api.now_us())
                    got.append((tm.sys_status(ctx), tm.extended_sys_state(ctx)))
                    ctx.memo_status(False)
                assert got[0] == got[1], (t, memo)
        assert api.status().armed
    finally:
        app.close()
