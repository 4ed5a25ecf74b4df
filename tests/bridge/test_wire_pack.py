"""gcs_bridge.wire_pack frames every message of the dialect byte for byte as pymavlink's pack."""
from __future__ import annotations

import random

import gcs_bridge  # noqa: F401  (sets MAVLINK20 before any mavutil import)
import pytest
from pymavlink.dialects.v20 import common as mavlink

from gcs_bridge import wire_pack
from gcs_bridge.identity import protocol_version
from gcs_bridge.signing import MavSigning

_INT_RANGE = {"int8_t": (-128, 127), "uint8_t": (0, 255), "int16_t": (-32768, 32767),
              "uint16_t": (0, 65535), "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1),
              "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}


def _value(rng: random.Random, ftype: str, zero: bool):
    if ftype in ("float", "double"):
        return 0.0 if zero else rng.uniform(-1e6, 1e6)
    lo, hi = _INT_RANGE[ftype]
    return 0 if zero else rng.randint(lo, hi)


def _message(cls, rng: random.Random, zero_tail: bool):
    """An instance with random fields; ``zero_tail``: the last wire fields zero (truncation)."""
    return cls(*_args(cls, rng, zero_tail))


def _args(cls, rng: random.Random, zero_tail: bool) -> list:
    """Random encode arguments in ``fieldnames`` order (see :func:`_message`)."""
    lengths = dict(zip(cls.ordered_fieldnames, cls.array_lengths))
    wire_pos = {n: i for i, n in enumerate(cls.ordered_fieldnames)}
    cut = rng.randrange(len(cls.ordered_fieldnames)) if zero_tail else len(cls.ordered_fieldnames)
    args = []
    for name, ftype in zip(cls.fieldnames, cls.fieldtypes):
        zero = wire_pos[name] >= cut
        n = lengths[name]
        if ftype == "char":
            k = 0 if zero else rng.randint(1, max(n, 1))
            args.append(bytes(rng.randint(32, 126) for _ in range(k)))
        elif n:
            args.append([_value(rng, ftype, zero or rng.random() < 0.3) for _ in range(n)])
        else:
            args.append(_value(rng, ftype, zero))
    return args


@pytest.mark.parametrize("zero_tail", [False, True])
def test_every_dialect_message_is_framed_as_pymavlink_frames_it(zero_tail):
    rng = random.Random(16)
    classes = sorted(mavlink.mavlink_map.values(), key=lambda c: c.id)
    assert len(classes) > 150
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    for k, cls in enumerate(classes):
        for rep in range(3):
            mav.seq = rng.randrange(256)
            mav.srcSystem, mav.srcComponent = rng.randint(1, 255), rng.randint(1, 255)
            msg = _message(cls, rng, zero_tail)
            fast = wire_pack.pack(msg, mav)
            assert fast == msg.pack(mav), (cls.msgname, rep)
            back = mav.decode(bytearray(fast))       # and pymavlink reads it back
            assert back.get_type() == cls.msgname


def test_an_all_zero_payload_keeps_one_byte():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = mav.attitude_encode(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    fast = wire_pack.pack(msg, mav)
    assert fast[1] == 1 and len(fast) == 10 + 1 + 2
    assert fast == msg.pack(mav)


def test_a_message_class_of_our_own_and_a_signed_link_use_pymavlinks_pack():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    msg = protocol_version(None)
    assert wire_pack.pack(msg, mav) == msg.pack(mav)
    signing = MavSigning(b"k" * 32, epoch_us=1_700_000_000_000_000)
    signing.attach(mav)
    frame = wire_pack.pack(mav.attitude_encode(1, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0), mav)
    assert frame[2] & 0x01 and len(frame) == 10 + frame[1] + 2 + 13    # signed: flag and signature


@pytest.mark.parametrize("zero_tail", [False, True])
def test_every_dialect_message_encoded_as_a_frame_is_framed_as_pymavlink_frames_it(zero_tail):
    rng = random.Random(17)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    enc = wire_pack.FrameEncoder(mav)
    for cls in sorted(mavlink.mavlink_map.values(), key=lambda c: c.id):
        name = f"{cls.msgname.lower()}_encode"
        assert hasattr(mav, name), name
        for rep in range(3):
            mav.seq = rng.randrange(256)
            args = _args(cls, rng, zero_tail)
            frame = getattr(enc, name)(*args)
            assert isinstance(frame, wire_pack.Frame) and frame.get_type() == cls.msgname
            assert wire_pack.pack(frame, mav) == getattr(mav, name)(*args).pack(mav), cls.msgname


def test_a_frame_takes_the_encode_defaults_and_answers_fields_like_the_message():
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    enc = wire_pack.FrameEncoder(mav)
    frame = enc.statustext_encode(6, b"hello")                 # id and chunk_seq default to 0
    assert wire_pack.pack(frame, mav) == mav.statustext_encode(6, b"hello").pack(mav)
    assert (frame.text, frame.id, frame.severity) == ("hello", 0, 6)
    assert enc.seq is mav.seq and enc.signing is mav.signing    # the rest is the MAVLink object's
    signing = MavSigning(b"k" * 32, epoch_us=1_700_000_000_000_000)
    signing.attach(mav)
    signed = wire_pack.pack(enc.attitude_encode(1, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0), mav)
    assert signed[2] & 0x01 and len(signed) == 10 + signed[1] + 2 + 13


def test_every_encode_default_of_the_mavlink_object_is_the_frame_encoders():
    """HEARTBEAT's ``mavlink_version`` defaults to 3 in ``MAVLink.heartbeat_encode`` but has no
    default in the message class: the Frame encoder takes the encode method's signature."""
    import inspect
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    enc = wire_pack.FrameEncoder(mav)
    hb = enc.heartbeat_encode(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 1, 7 << 16, 3)
    assert wire_pack.pack(hb, mav) == mav.heartbeat_encode(
        mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, 1, 7 << 16, 3).pack(mav)
    assert hb.mavlink_version == 3
    for cls in mavlink.mavlink_map.values():
        name = f"{cls.msgname.lower()}_encode"
        want = {p.name: p.default for p in inspect.signature(getattr(mav, name)).parameters.values()}
        got = {p.name: p.default for p in inspect.signature(getattr(enc, name)).parameters.values()}
        assert got == want, name


def test_encoders_are_built_once_per_process_and_shared_by_every_encoder():
    a = wire_pack.FrameEncoder(mavlink.MAVLink(None, srcSystem=1, srcComponent=1))
    b = wire_pack.FrameEncoder(mavlink.MAVLink(None, srcSystem=2, srcComponent=1))
    assert a.attitude_encode is b.attitude_encode      # no compile for a second bridge
    mav_b = b._mav
    frame = b.attitude_encode(5, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0)
    assert wire_pack.pack(frame, mav_b) == mav_b.attitude_encode(
        5, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0).pack(mav_b)


@pytest.mark.parametrize("zero_tail", [False, True])
def test_every_dialect_message_encoded_as_a_payload_and_framed_is_pymavlinks_frame(zero_tail):
    """The bridge's telemetry tick: ``PayloadEncoder`` serialises, ``frame_payload`` frames (with
    the message's ``wire_spec``); the bytes are pymavlink's, encode defaults included."""
    import inspect
    rng = random.Random(18)
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    enc = wire_pack.PayloadEncoder(mav)
    for cls in sorted(mavlink.mavlink_map.values(), key=lambda c: c.id):
        name = f"{cls.msgname.lower()}_encode"
        want = {p.name: p.default for p in inspect.signature(getattr(mav, name)).parameters.values()}
        got = {p.name: p.default for p in inspect.signature(getattr(enc, name)).parameters.values()}
        assert got == want, name
        msg_name, lo, hi, extra = wire_pack.wire_spec(cls.id)
        assert msg_name == cls.msgname
        for rep in range(3):
            mav.seq = rng.randrange(256)
            mav.srcSystem, mav.srcComponent = rng.randint(1, 255), rng.randint(1, 255)
            args = _args(cls, rng, zero_tail)
            payload = getattr(enc, name)(*args)
            assert type(payload) is bytes
            frame = wire_pack.frame_payload(payload, lo, hi, extra, mav.seq, mav.srcSystem,
                                            mav.srcComponent)
            assert frame == getattr(mav, name)(*args).pack(mav), cls.msgname
    assert wire_pack.wire_spec(300) is None          # outside the dialect: nothing to frame
    assert enc.seq is mav.seq                          # the rest is the MAVLink object's
