import pytest
from pymavlink.dialects.v20 import common as mavlink

from firmware_model.messages import AttitudeTarget, FlightMode, SensorHealth

from bridge_rig import LOOP_HZ

SET_INTERVAL = mavlink.MAV_CMD_SET_MESSAGE_INTERVAL
GET_INTERVAL = mavlink.MAV_CMD_GET_MESSAGE_INTERVAL


def _rate_hz(rig, type_, seconds=5):
    rig.clear()
    rig.step(seconds * LOOP_HZ)
    return len(rig.of(type_)) / seconds


def test_streams_default_rates(rig):
    rig.step(1)
    rates = {t: _rate_hz(rig, t) for t in ("ATTITUDE", "SYS_STATUS", "GLOBAL_POSITION_INT",
                                           "HOME_POSITION", "BATTERY_STATUS")}
    assert rates == {"ATTITUDE": 10.0, "SYS_STATUS": 2.0, "GLOBAL_POSITION_INT": 5.0,
                     "HOME_POSITION": pytest.approx(0.5, abs=0.21), "BATTERY_STATUS": 1.0}


def test_streams_set_message_interval_changes_measured_rate(rig):
    rig.step(1)
    assert _rate_hz(rig, "ATTITUDE") == 10.0
    got = rig.command(SET_INTERVAL, 30, 40_000)          # 25 Hz
    assert rig.of("COMMAND_ACK", got)[0].result == mavlink.MAV_RESULT_ACCEPTED
    assert _rate_hz(rig, "ATTITUDE") == 25.0
    rig.command(SET_INTERVAL, 30, -1)                    # disable
    assert _rate_hz(rig, "ATTITUDE") == 0.0
    rig.command(SET_INTERVAL, 30, 0)                     # back to default
    assert _rate_hz(rig, "ATTITUDE") == 10.0
    rig.command(SET_INTERVAL, 148, 1_000_000)            # an on-request message, streamed
    assert _rate_hz(rig, "AUTOPILOT_VERSION", 3) == 1.0


def test_streams_get_message_interval(rig):
    rig.command(SET_INTERVAL, 245, 1_000_000)            # MAVSDK's EXTENDED_SYS_STATE request
    got = rig.command(GET_INTERVAL, 245)
    assert rig.of("COMMAND_ACK", got)[0].result == mavlink.MAV_RESULT_ACCEPTED
    mi = rig.of("MESSAGE_INTERVAL", got)[0]
    assert (mi.message_id, mi.interval_us) == (245, 1_000_000)
    mi = rig.of("MESSAGE_INTERVAL", rig.command(GET_INTERVAL, 30))[0]
    assert mi.interval_us == 100_000
    mi = rig.of("MESSAGE_INTERVAL", rig.command(GET_INTERVAL, 9999))[0]
    assert mi.interval_us == 0                           # not available
    got = rig.command(SET_INTERVAL, 9999, 1000)
    assert rig.of("COMMAND_ACK", got)[0].result == mavlink.MAV_RESULT_UNSUPPORTED


def test_streams_request_data_stream_raises_but_never_lowers_all(rig):
    rig.send(rig.gcs.request_data_stream_encode(1, 1, 0, 4, 1))    # MAVProxy on connect
    rig.step(1)
    assert _rate_hz(rig, "ATTITUDE") == 10.0
    assert _rate_hz(rig, "RC_CHANNELS") == 4.0
    rig.send(rig.gcs.request_data_stream_encode(1, 1, 10, 20, 1))  # EXTRA1 at 20 Hz
    rig.step(1)
    assert _rate_hz(rig, "ATTITUDE") == 20.0


def test_streams_sys_status_sensor_and_prearm_bits(rig):
    rig.vehicle.set_status(healthy=SensorHealth(gyro=True, accel=True), prearm_ok=False)
    rig.step(60)
    ss = rig.of("SYS_STATUS")[-1]
    prearm = mavlink.MAV_SYS_STATUS_PREARM_CHECK
    gyro, mag = mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO, mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
    assert ss.onboard_control_sensors_present & gyro and ss.onboard_control_sensors_present & mag
    assert ss.onboard_control_sensors_enabled & prearm
    assert ss.onboard_control_sensors_health & gyro
    assert not ss.onboard_control_sensors_health & mag
    assert not ss.onboard_control_sensors_health & prearm
    assert ss.voltage_battery == 12400 and ss.current_battery == 500
    rig.vehicle.set_status(prearm_ok=True, healthy=rig.vehicle.status().present)
    rig.clear()
    rig.step(60)
    ss = rig.of("SYS_STATUS")[-1]
    en, health = ss.onboard_control_sensors_enabled, ss.onboard_control_sensors_health
    assert health & prearm and (en & health) == en        # QGC: all healthy, ready to fly


def test_streams_no_gps_means_no_position_messages(rig):
    rig.vehicle.gps_value = None
    rig.step(200)
    for t in ("GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "GPS_RAW_INT"):
        assert rig.of(t) == []
    assert rig.of("ATTITUDE")


def test_streams_position_from_gps_home_and_altitude(rig):
    v = rig.vehicle
    v.gps_value = v.gps_value.__class__(0, 3, 47.397742 + 1e-4, 8.545594, 498.0, (1.0, 0.0, -0.5),
                                        12, 1.0, 2.0)
    v.altitude_value = v.altitude_value.__class__(0, 10.0, 0.5, "baro", True)
    rig.step(30)
    lp = rig.of("LOCAL_POSITION_NED")[-1]
    assert lp.x == pytest.approx(11.13, abs=0.02) and lp.y == pytest.approx(0.0, abs=1e-3)
    assert lp.z == pytest.approx(-10.0) and lp.vx == pytest.approx(1.0)
    gp = rig.of("GLOBAL_POSITION_INT")[-1]
    assert gp.relative_alt == 10000 and gp.alt == 498000 and gp.vx == 100 and gp.vz == -50


def test_streams_attitude_target_only_while_offboard(rig):
    v = rig.vehicle
    v.target = AttitudeTarget(0, (1.0, 0.0, 0.0, 0.0), None, 0.5)
    rig.step(100)
    assert rig.of("ATTITUDE_TARGET") == []
    v.set_status(mode=FlightMode.OFFBOARD)
    rig.clear()
    rig.step(100)
    at = rig.of("ATTITUDE_TARGET")
    assert len(at) == 10 and at[-1].thrust == 0.5 and at[-1].type_mask == 7


def test_streams_statustext_from_vehicle_and_long_text_chunked(rig):
    from firmware_model.messages import StatusText
    rig.vehicle.texts.append(StatusText(0, 4, "Failsafe: GCS lost"))
    rig.vehicle.texts.append(StatusText(0, 2, "x" * 120))
    got = rig.step(1)
    st = rig.of("STATUSTEXT", got)
    assert st[0].text == "Failsafe: GCS lost" and st[0].severity == 4 and st[0].id == 0
    chunks = st[1:]
    assert [c.chunk_seq for c in chunks] == [0, 1, 2] and len({c.id for c in chunks}) == 1
    assert "".join(c.text for c in chunks) == "x" * 120


def test_streams_timesync_and_ping_answered(rig):
    rig.step(10)
    rig.send(rig.gcs.timesync_encode(0, 123456))
    rig.send(rig.gcs.ping_encode(777, 5, 0, 0))
    got = rig.step(1)
    ts = rig.of("TIMESYNC", got)[0]
    assert ts.ts1 == 123456 and ts.tc1 == rig.clock.t_us * 1000
    ping = rig.of("PING", got)[0]
    assert (ping.time_usec, ping.seq, ping.target_system, ping.target_component) == (777, 5, 255, 190)


def test_streams_ftp_request_gets_nak(rig):
    payload = [0] * 251
    payload[0], payload[3] = 9, 4        # seq 9, OpenFileRO
    rig.send(rig.gcs.file_transfer_protocol_encode(0, 1, 1, payload))
    ftp = rig.of("FILE_TRANSFER_PROTOCOL", rig.step(1))[0]
    p = bytes(ftp.payload)
    assert p[0] | (p[1] << 8) == 10 and p[3] == 129 and p[5] == 4 and p[12] == 10


def test_streams_statustext_same_text_once_per_second(rig):
    from firmware_model.messages import CommandOutcome, StatusText
    rig.vehicle.arm_outcome = CommandOutcome(False, "Arming denied: throttle high")
    rig.vehicle.texts.append(StatusText(0, 4, "Arming denied: throttle high"))  # commander's own
    got = rig.command(400, 1)
    got += rig.command(400, 1)                                   # GCS retry
    assert [m.text for m in rig.of("STATUSTEXT", got)] == ["Arming denied: throttle high"]
    rig.step(100)
    got = rig.command(400, 1)
    assert len(rig.of("STATUSTEXT", got)) == 1                  # a second later: reported again


def test_due_over_the_streaming_rows_only_is_the_full_table_walk():
    """``due`` walks the rows that stream (kept when rates change); a walk over the whole table,
    skipping disabled and fixed rows as the scheduler once did, gives the same rows, times and
    next due time through random rate changes."""
    import random
    from gcs_bridge.streams import STREAMS, StreamScheduler

    def full_walk(s: StreamScheduler, now: int):
        if now < s.next_due_us:
            return []
        out, soonest = [], now + 3_600_000_000
        for i, sd in enumerate(s._defs):
            iv = s._interval[i]
            if iv <= 0 or sd.msg_id in s._fixed:
                continue
            t = s._next[i]
            if now >= t:
                out.append(sd)
                t += iv
                if t <= now:
                    t = now + iv
                s._next[i] = t
            soonest = min(soonest, t)
        s.next_due_us = soonest
        return out

    rng = random.Random(6)
    a, b = StreamScheduler(STREAMS, 0), StreamScheduler(STREAMS, 0)
    ids = [sd.msg_id for sd in STREAMS] + [9999]
    now = 0
    for step in range(3000):
        now += rng.choice((1_000, 10_000, 10_000, 2_500, 250_000))
        r = rng.random()
        if r < 0.03:
            mid, iv = rng.choice(ids), rng.choice((-1, 0, 5_000, 20_000, 1_000_000))
            assert a.set_interval(mid, iv, now) == b.set_interval(mid, iv, now)
        elif r < 0.05:
            g, hz, start = rng.choice((0, 1, 2, 3, 6, 10, 11, 12)), rng.choice((0, 1, 4, 10)), \
                rng.random() < 0.7
            assert a.set_group_rate(g, hz, start, now) == b.set_group_rate(g, hz, start, now)
        got, want = a.due(now), full_walk(b, now)
        assert [s.msg_id for s in got] == [s.msg_id for s in want], step
        assert a.next_due_us == b.next_due_us and a._next == b._next, step
