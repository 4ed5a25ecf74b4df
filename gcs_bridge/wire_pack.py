"""MAVLink 2 framing of an outgoing message, byte-identical to pymavlink's ``pack`` at a third
of its cost (issue 16: the bridge packs ~80 messages a second).

pymavlink's generated ``MAVLink_<name>_message.pack`` serialises the payload with the message's
``struct`` and then ``MAVLink_message._pack`` builds a header object, a bytearray, a CRC object
and keeps copies of all of them on the message. This module does the same serialisation with
the same ``struct`` and arguments in the same order (the message's ``ordered_fieldnames``, numeric
arrays spread element by element, ``char`` arrays as their raw bytes, exactly as the generated
``pack`` passes them), strips trailing zero bytes of the payload but the first (MAVLink 2 payload
truncation, mavlink.io/en/guide/serialization.html), and appends the X.25 checksum over header,
payload and the message's CRC_EXTRA.

Only messages whose class is the dialect's own generated class are framed here, and only while
signing is off; anything else (a signed link, a hand-written message class such as
PROTOCOL_VERSION's) goes through pymavlink's ``pack``. tests/bridge/test_wire_pack.py checks
every message of the dialect against pymavlink, byte for byte.
"""
from __future__ import annotations

import struct
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from gcs_bridge.framing import MAGIC_V2, _crc16

#: header after the magic byte: len, incompat flags, compat flags, seq, sysid, compid, msgid (3 B)
_HEADER = struct.Struct("<BBBBBBHB")
_MAGIC = bytes((MAGIC_V2,))
_EXTRA = [bytes((i,)) for i in range(256)]

Payload = Callable[[object], bytes]
#: message id -> payload serialiser (built on first use: a few dozen ids are ever sent)
_PAYLOAD: dict[int, Payload | None] = {}


def _payload_source(cls) -> str:
    """Python source of ``f(m) -> payload``: the generated ``pack``'s arguments, in its order."""
    types = dict(zip(cls.fieldnames, cls.fieldtypes))
    args = []
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths):
        if n and types[name] == "char":
            args.append(f"m._{name}_raw")
        elif n:
            args.extend(f"m.{name}[{i}]" for i in range(n))
        else:
            args.append(f"m.{name}")
    return f"def payload(m):\n    return pack({', '.join(args)})\n"


def _payload_for(msg_id: int) -> Payload | None:
    cls = mavlink.mavlink_map.get(msg_id)
    if cls is None:
        return None
    scope = {"pack": cls.unpacker.pack}
    exec(compile(_payload_source(cls), f"<wire_pack {cls.msgname}>", "exec"), scope)
    return scope["payload"]


def pack(msg, mav: mavlink.MAVLink) -> bytes:
    """The frame ``msg.pack(mav)`` would return (sequence number ``mav.seq``), without its side
    copies on ``msg``; pymavlink's own ``pack`` for a signed link or a class of its own."""
    cls = type(msg)
    mid = cls.id
    if mav.signing.sign_outgoing or mavlink.mavlink_map.get(mid) is not cls:
        return msg.pack(mav)
    fn = _PAYLOAD.get(mid)
    if fn is None:
        fn = _PAYLOAD[mid] = _payload_for(mid)
    payload = fn(msg)
    body = payload.rstrip(b"\0") or payload[:1]       # MAVLink 2 truncation keeps one byte
    head = _HEADER.pack(len(body), 0, 0, mav.seq, mav.srcSystem, mav.srcComponent,
                        mid & 0xFFFF, mid >> 16)
    frame = head + body
    crc = _crc16(frame + _EXTRA[cls.crc_extra])
    return _MAGIC + frame + crc.to_bytes(2, "little")
