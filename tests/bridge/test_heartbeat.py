from pymavlink.dialects.v20 import common as mavlink

from firmware_model.messages import FlightMode, SystemState

from bridge_rig import LOOP_HZ


def test_heartbeat_fields_from_status(rig):
    rig.step(1)
    hb = rig.of("HEARTBEAT")[0]
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert hb.custom_mode == FlightMode.ATTITUDE.custom_mode == 7 << 16
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == SystemState.STANDBY
    assert hb.mavlink_version == 3


def test_heartbeat_rate_is_1hz_over_10_simulated_seconds(rig):
    rig.step(10 * LOOP_HZ)
    times = [t for t, m in rig.inbox if m.get_type() == "HEARTBEAT"]
    # one immediate heartbeat at start-up, then one per second from the 1 Hz task
    assert len(times) == 11
    gaps = [b - a for a, b in zip(times[1:], times[2:])]
    assert all(g == 1_000_000 for g in gaps)


def test_heartbeat_extra_one_on_arm_and_mode_change(rig):
    rig.step(10)
    rig.clear()
    rig.vehicle.set_status(armed=True, mode=FlightMode.OFFBOARD, system_state=SystemState.ACTIVE)
    got = rig.step(1)
    hbs = rig.of("HEARTBEAT", got)
    assert len(hbs) == 1
    hb = hbs[0]
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
    assert hb.custom_mode == 6 << 16
    assert hb.system_status == SystemState.ACTIVE
    assert rig.of("HEARTBEAT", rig.step(5)) == []   # no repeat while nothing changes


def test_heartbeat_from_gcs_reaches_api(rig):
    rig.send(rig.gcs.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0))
    rig.send(rig.gcs.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, 0, 0, 0, 0))  # not a GCS
    rig.step(1)
    assert rig.vehicle.names().count("gcs_heartbeat") == 1


def test_heartbeat_of_state_is_the_heartbeat_of_the_status_it_comes_from():
    """The bridge builds its heartbeats from heartbeat_state() (no full status): byte for byte
    the message build_heartbeat makes of the status, with either encoder."""
    import gcs_bridge  # noqa: F401
    from gcs_bridge import wire_pack
    from gcs_bridge.heartbeat import build_heartbeat, heartbeat_of_state
    from fake_vehicle import FakeVehicle

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    enc = wire_pack.FrameEncoder(mav)
    v = FakeVehicle()
    seen = set()
    for armed in (False, True):
        for mode in FlightMode:
            for state in (SystemState.STANDBY, SystemState.ACTIVE, SystemState.CRITICAL):
                v.set_status(armed=armed, mode=mode, system_state=state)
                want = build_heartbeat(mav, v.status()).pack(mav)
                for e in (mav, enc):
                    got = wire_pack.pack(heartbeat_of_state(e, v.heartbeat_state()), mav)
                    assert got == want, (armed, mode, state)
                seen.add(want)
    assert len(seen) > 20          # the states give different heartbeats
