import math
import struct

import pytest

from pymavlink.dialects.v20 import common as mavlink

from firmware_model.messages import CommandOutcome, FlightMode

from bridge_rig import GCS_COMPID, GCS_SYSID


def mavutil_crc(data: bytes) -> int:
    return mavlink.x25crc(bytearray(data)).crc

ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM


def _ack(rig, msgs, command):
    acks = [m for m in rig.of("COMMAND_ACK", msgs) if m.command == command]
    assert len(acks) == 1, acks
    a = acks[0]
    assert a.get_srcSystem() == 1 and a.get_srcComponent() == 1
    assert (a.target_system, a.target_component) == (GCS_SYSID, GCS_COMPID)
    return a


def test_command_arm_accepted_and_applied(rig):
    got = rig.command(ARM, 1)
    assert _ack(rig, got, ARM).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.calls == [("arm", False)]
    assert rig.vehicle.status().armed


def test_command_arm_denied_with_statustext_reason(rig):
    rig.vehicle.arm_outcome = CommandOutcome(False, "gyro not calibrated")
    got = rig.command(ARM, 1)
    assert _ack(rig, got, ARM).result == mavlink.MAV_RESULT_DENIED
    texts = [m.text for m in rig.of("STATUSTEXT", got)]
    assert any("gyro not calibrated" in t for t in texts)
    assert not rig.vehicle.status().armed


def test_command_arm_temporarily_rejected(rig):
    rig.vehicle.arm_outcome = CommandOutcome(False, "throttle not low", temporarily=True)
    got = rig.command(ARM, 1)
    assert _ack(rig, got, ARM).result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED


def test_command_arm_force_passes_force(rig):
    rig.vehicle.arm_outcome = CommandOutcome(False, "prearm failed")
    got = rig.command(ARM, 1, 21196)
    assert _ack(rig, got, ARM).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.calls == [("arm", True)]


def test_command_arm_retransmit_is_idempotent(rig):
    for _ in range(3):   # MAVSDK resends with confirmation left at 0
        got = rig.command(ARM, 1)
        assert _ack(rig, got, ARM).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.names().count("arm") == 1


def test_command_disarm_to_component_zero(rig):
    rig.command(ARM, 1)
    got = rig.command(ARM, 0, target_component=0)   # MAVProxy's disarm goes to compid 0
    assert _ack(rig, got, ARM).result == mavlink.MAV_RESULT_ACCEPTED
    assert not rig.vehicle.status().armed


def test_command_for_other_system_is_ignored(rig):
    rig.send(rig.gcs.command_long_encode(7, 1, ARM, 0, 1, 0, 0, 0, 0, 0, 0))
    assert rig.of("COMMAND_ACK", rig.step(1)) == []
    assert rig.vehicle.calls == []


def test_command_unknown_is_unsupported(rig):
    got = rig.command(31000)
    assert _ack(rig, got, 31000).result == mavlink.MAV_RESULT_UNSUPPORTED


def test_command_request_message_autopilot_version_ack_then_message(rig):
    rig.step(1)
    rig.clear()
    got = rig.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 148)
    types = [m.get_type() for m in got if m.get_type() in ("COMMAND_ACK", "AUTOPILOT_VERSION")]
    assert types == ["COMMAND_ACK", "AUTOPILOT_VERSION"]
    assert _ack(rig, got, 512).result == mavlink.MAV_RESULT_ACCEPTED
    av = rig.of("AUTOPILOT_VERSION", got)[0]
    caps = av.capabilities
    for bit in (mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2, mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT,
                mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
                mavlink.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET,
                mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST):
        assert caps & bit
    for bit in (mavlink.MAV_PROTOCOL_CAPABILITY_FTP, mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE,
                mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY,
                mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE):
        assert not caps & bit
    assert av.flight_sw_version != 0 and av.vendor_id != 0 and av.product_id != 0
    assert av.uid != 0


def test_command_capabilities_fallback_and_home_and_protocol_version(rig):
    got = rig.command(mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    assert _ack(rig, got, 520).result == mavlink.MAV_RESULT_ACCEPTED
    assert len(rig.of("AUTOPILOT_VERSION", got)) == 1
    got = rig.command(mavlink.MAV_CMD_GET_HOME_POSITION)
    assert _ack(rig, got, 410).result == mavlink.MAV_RESULT_ACCEPTED
    home = rig.of("HOME_POSITION", got)[0]
    assert home.latitude == round(47.397742e7) and home.altitude == 488000
    got = rig.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 300)
    assert _ack(rig, got, 512).result == mavlink.MAV_RESULT_ACCEPTED
    pv = rig.of("UNKNOWN_300", got)   # not in pymavlink's common dialect: arrives undecoded
    assert len(pv) == 1
    raw = bytes(pv[0].data)
    plen = raw[1]                      # MAVLink 2 trims trailing zero bytes of the payload
    payload = raw[10:10 + plen].ljust(22, b"\0")
    assert struct.unpack("<HHH8s8s", payload)[:3] == (200, 100, 200)
    crc = mavutil_crc(raw[1:10 + plen] + bytes([217]))   # CRC_EXTRA of PROTOCOL_VERSION
    assert raw[10 + plen] | (raw[11 + plen] << 8) == crc


def test_command_request_message_qgc_extras_unsupported(rig):
    for msg_id in (435, 397, 395):
        got = rig.command(mavlink.MAV_CMD_REQUEST_MESSAGE, msg_id, 1)
        assert _ack(rig, got, 512).result == mavlink.MAV_RESULT_UNSUPPORTED


def test_command_request_message_heartbeat_answers_a_heartbeat(rig):
    """REQUEST_MESSAGE for HEARTBEAT (id 0): the builder encodes through the bridge's Frame
    encoder, whose heartbeat_encode takes MAVLink's default mavlink_version = 3."""
    rig.step(2)                     # past the start-up heartbeat
    rig.clear()
    got = rig.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 0)
    assert _ack(rig, got, 512).result == mavlink.MAV_RESULT_ACCEPTED
    hbs = rig.of("HEARTBEAT", got)
    assert len(hbs) == 1
    assert hbs[0].mavlink_version == 3 and hbs[0].autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert rig.bridge.stats().handler_errors == 0


def test_command_request_home_without_home_is_temporarily_rejected(rig):
    rig.vehicle.home_value = None
    got = rig.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 242)
    assert _ack(rig, got, 512).result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert rig.of("HOME_POSITION", got) == []


def test_command_set_mode_px4_layout(rig):
    got = rig.command(mavlink.MAV_CMD_DO_SET_MODE, 129, 6, math.nan)   # MAVSDK offboard
    assert _ack(rig, got, 176).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.calls == [("set_mode", FlightMode.OFFBOARD)]
    got = rig.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 4, 3)            # AUTO.LOITER (hold)
    assert rig.vehicle.calls[-1] == ("set_mode", FlightMode.AUTO_LOITER)
    hb = rig.of("HEARTBEAT", got)[-1]
    assert hb.custom_mode == (4 << 16) | (3 << 24)
    got = rig.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 4, 3)            # retransmit
    assert _ack(rig, got, 176).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.names().count("set_mode") == 2


def test_command_set_mode_unknown_denied(rig):
    got = rig.command(mavlink.MAV_CMD_DO_SET_MODE, 1, 99, 0)
    assert _ack(rig, got, 176).result == mavlink.MAV_RESULT_DENIED
    assert rig.vehicle.calls == []


def test_command_takeoff_land_mission_start(rig):
    # PX4 meaning: p7 is AMSL; the fake vehicle's home is at 488 m
    got = rig.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan, 491.0)
    assert _ack(rig, got, 22).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.calls[-1] == ("takeoff", 3.0)
    rig.command(mavlink.MAV_CMD_NAV_LAND)
    assert rig.vehicle.calls[-1] == ("land",)
    rig.command(mavlink.MAV_CMD_MISSION_START)
    assert rig.vehicle.calls[-1] == ("start_mission",)


def test_command_calibration_rejected_when_armed(rig):
    got = rig.command(mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, 1, 0, 0, 0, 1)
    assert _ack(rig, got, 241).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.calls == [("calibrate", True, True)]
    rig.command(ARM, 1)
    got = rig.command(mavlink.MAV_CMD_PREFLIGHT_CALIBRATION, 1)
    assert _ack(rig, got, 241).result == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert rig.vehicle.names().count("calibrate") == 1


def test_command_preflight_storage_write_and_reset(rig):
    rig.vehicle.params.set("RATE_RLL_P", 0.5)
    got = rig.command(mavlink.MAV_CMD_PREFLIGHT_STORAGE, 1)
    assert _ack(rig, got, 245).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.persisted == 1
    got = rig.command(mavlink.MAV_CMD_PREFLIGHT_STORAGE, 2)
    assert _ack(rig, got, 245).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.params.get("RATE_RLL_P") == rig.vehicle.params.handle(
        "RATE_RLL_P").definition.validate(0.15)[1]
    assert rig.persisted == 2
    got = rig.command(mavlink.MAV_CMD_PREFLIGHT_STORAGE, 0)    # no reload callback given
    assert _ack(rig, got, 245).result == mavlink.MAV_RESULT_UNSUPPORTED


def test_command_int_takeoff(rig):
    # frame 6 GLOBAL_RELATIVE_ALT_INT: z is above home (488 m), x = y = 0 "not given"
    rig.send(rig.gcs.command_int_encode(1, 1, 6, mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0,
                                        0, 0, 0, math.nan, 0, 0, 4.0))
    got = rig.step(1)
    assert _ack(rig, got, 22).result == mavlink.MAV_RESULT_ACCEPTED
    assert rig.vehicle.calls == [("takeoff", pytest.approx(4.0, abs=1e-4))]
