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

:class:`FrameEncoder` stands in for a ``MAVLink`` object's ``<name>_encode`` methods: it returns a
:class:`Frame`, the message class and the encode call's arguments, without building pymavlink's
message object (a header object, a bytearray and a dozen attributes per message); :func:`pack`
serialises a Frame from its arguments. Anything else asked of a Frame (a field, ``get_srcSystem``)
is answered by the pymavlink message built from the same arguments on first use.

:class:`PayloadEncoder` goes one step further for the bridge's telemetry tick, which knows from
the streams table which message each builder encodes: its ``<name>_encode`` returns the payload
bytes themselves (the same ``struct`` over the same arguments), and the tick frames them
(:func:`frame_payload`, with :func:`wire_spec`'s id and CRC_EXTRA); tests check every
message of the dialect this way too.
"""
from __future__ import annotations

import inspect
import struct
from typing import Callable

from pymavlink.dialects.v20 import common as mavlink

from gcs_bridge.framing import MAGIC_V2, _crc16, _mcrf4xx

#: header after the magic byte: len, incompat flags, compat flags, seq, sysid, compid, msgid (3 B)
_HEADER = struct.Struct("<BBBBBBHB")
_MAGIC = bytes((MAGIC_V2,))
_CRC = struct.Struct("<H")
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


def _args_payload_source(cls) -> str:
    """Python source of ``f(a) -> payload`` from the encode call's arguments ``a`` (in the
    class's ``fieldnames`` order, that of its ``__init__``), as :func:`_payload_source` does from
    the message's attributes: ``char`` arrays are the raw argument, the generated ``__init__``
    keeps them as ``_<name>_raw``."""
    pos = {name: i for i, name in enumerate(cls.fieldnames)}
    types = dict(zip(cls.fieldnames, cls.fieldtypes))
    args = []
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths):
        i = pos[name]
        if n and types[name] != "char":
            args.extend(f"a[{i}][{k}]" for k in range(n))
        else:
            args.append(f"a[{i}]")
    return f"def payload(a):\n    return pack({', '.join(args)})\n"


#: message class -> (payload serialiser from a Frame's arguments, msgid low 16 bits, msgid high
#: 8 bits, CRC_EXTRA as a byte)
_FRAME_SPEC: dict[type, tuple[Payload, int, int, bytes]] = {}


def _frame_spec(cls) -> tuple[Payload, int, int, bytes]:
    scope = {"pack": cls.unpacker.pack}
    exec(compile(_args_payload_source(cls), f"<wire_pack args {cls.msgname}>", "exec"), scope)
    spec = _FRAME_SPEC[cls] = (scope["payload"], cls.id & 0xFFFF, cls.id >> 16,
                               _EXTRA[cls.crc_extra])
    return spec


class Frame:
    """An outgoing message: its pymavlink class and the arguments of its encode call."""

    __slots__ = ("cls", "args", "_msg")

    def __init__(self, cls, args: tuple) -> None:
        self.cls = cls
        self.args = args
        self._msg = None

    def get_type(self) -> str:
        """The message name, as pymavlink's ``get_type``."""
        return self.cls.msgname

    def message(self):
        """The pymavlink message of the same arguments (built once, on first use)."""
        m = self._msg
        if m is None:
            m = self._msg = self.cls(*self.args)
        return m

    def pack(self, mav: mavlink.MAVLink, force_mavlink1: bool = False) -> bytes:
        """pymavlink's ``pack`` of :meth:`message`."""
        return self.message().pack(mav, force_mavlink1=force_mavlink1)

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.message(), name)

    def __str__(self) -> str:
        return str(self.message())


def _encode_signature(cls, scope: dict) -> tuple[list[inspect.Parameter], list[str]]:
    """The parameters of ``MAVLink.<name>_encode`` (its defaults too: HEARTBEAT's
    ``mavlink_version=3`` is the encode method's, not the class's; the class's ``__init__``
    without one) and the generated function's signature, each default bound in ``scope``."""
    encode = getattr(mavlink.MAVLink, f"{cls.msgname.lower()}_encode", None)
    params = list(inspect.signature(encode or cls.__init__).parameters.values())[1:]
    sig = []
    for i, p in enumerate(params):
        if p.default is inspect.Parameter.empty:
            sig.append(p.name)
        else:
            scope[f"_d{i}"] = p.default
            sig.append(f"{p.name}=_d{i}")
    return params, sig


def _encoder_for(cls) -> Callable[..., Frame]:
    """``<name>_encode`` with the signature of ``MAVLink.<name>_encode`` (its defaults too:
    HEARTBEAT's ``mavlink_version=3`` is the encode method's, not the class's), returning a
    :class:`Frame` of the arguments (the generated encode passes them to ``cls`` in this
    order)."""
    scope: dict = {"Frame": Frame, "cls": cls}
    params, sig = _encode_signature(cls, scope)
    names = ", ".join(p.name for p in params)
    src = (f"def encode({', '.join(sig)}):\n"
           f"    return Frame(cls, ({names}{',' if len(params) == 1 else ''}))\n")
    exec(compile(src, f"<wire_pack encode {cls.msgname}>", "exec"), scope)
    return scope["encode"]


#: message class -> its ``<name>_encode`` (shared by every encoder: a new bridge, e.g. after a
#: reboot or the next run of a batch, compiles none again)
_ENCODERS: dict[type, Callable[..., Frame]] = {}
_CLASS_BY_ENCODE = {f"{cls.msgname.lower()}_encode": cls for cls in mavlink.mavlink_map.values()}


class _GeneratedEncoders:
    """A ``MAVLink`` object's ``<name>_encode`` methods replaced by generated functions, each
    built on its first look-up (once per process, in the subclass's ``_built``: they hold no
    encoder state); anything else, and an encode of a message outside the dialect, is the
    wrapped object's."""

    _built: dict[type, Callable]
    _build: Callable[[type], Callable]

    def __init__(self, mav: mavlink.MAVLink) -> None:
        self._mav = mav

    def __getattr__(self, name: str):
        cls = _CLASS_BY_ENCODE.get(name)
        if cls is None:
            return getattr(self._mav, name)
        built = self._built
        fn = built.get(cls)
        if fn is None:
            fn = built[cls] = type(self)._build(cls)
        setattr(self, name, fn)          # later look-ups find it in the instance
        return fn


class FrameEncoder(_GeneratedEncoders):
    """The ``<name>_encode`` methods of a ``MAVLink`` object, returning :class:`Frame` objects."""

    _built = _ENCODERS
    _build = staticmethod(_encoder_for)


def _payload_encoder_for(cls) -> Callable[..., bytes]:
    """``<name>_encode`` with the signature (and defaults) of ``MAVLink.<name>_encode`` that
    returns the message's whole payload: the class's ``struct`` over the arguments in its
    ``ordered_fieldnames`` order, numeric arrays spread, ``char`` arrays raw, as
    :func:`_args_payload_source` serialises a :class:`Frame`'s arguments (same expression per
    field, from the parameter at the same position)."""
    scope: dict = {"pack": cls.unpacker.pack}
    params, sig = _encode_signature(cls, scope)
    if len(params) != len(cls.fieldnames):
        raise TypeError(f"wire_pack: {cls.msgname}: encode takes {len(params)} arguments, "
                        f"the message has {len(cls.fieldnames)} fields")
    name_at = {name: params[i].name for i, name in enumerate(cls.fieldnames)}
    types = dict(zip(cls.fieldnames, cls.fieldtypes))
    args = []
    for name, n in zip(cls.ordered_fieldnames, cls.array_lengths):
        if n and types[name] != "char":
            args.extend(f"{name_at[name]}[{k}]" for k in range(n))
        else:
            args.append(name_at[name])
    src = f"def encode({', '.join(sig)}):\n    return pack({', '.join(args)})\n"
    exec(compile(src, f"<wire_pack payload encode {cls.msgname}>", "exec"), scope)
    return scope["encode"]


#: message class -> its payload ``<name>_encode`` (shared by every PayloadEncoder)
_PAYLOAD_ENCODERS: dict[type, Callable[..., bytes]] = {}


class PayloadEncoder(_GeneratedEncoders):
    """The ``<name>_encode`` methods of a ``MAVLink`` object returning the message's payload
    bytes (before MAVLink 2 truncation) instead of a message: what the bridge's telemetry tick
    frames itself (:func:`frame_payload`) when it knows which message a builder encodes (the
    streams table's id)."""

    _built = _PAYLOAD_ENCODERS
    _build = staticmethod(_payload_encoder_for)


#: message id -> (name, msgid low 16 bits, msgid high 8 bits, CRC_EXTRA as a byte)
_WIRE_SPEC: dict[int, tuple[str, int, int, bytes]] = {}


def wire_spec(msg_id: int) -> tuple[str, int, int, bytes] | None:
    """``(name, id low 16 bits, id high 8 bits, CRC_EXTRA byte)`` of a dialect message (None
    outside the dialect): what :func:`frame_payload` needs besides the payload."""
    spec = _WIRE_SPEC.get(msg_id)
    if spec is None:
        cls = mavlink.mavlink_map.get(msg_id)
        if cls is None:
            return None
        spec = _WIRE_SPEC[msg_id] = (cls.msgname, msg_id & 0xFFFF, msg_id >> 16,
                                     _EXTRA[cls.crc_extra])
    return spec


#: the X.25 checksum (CRC-16/MCRF4XX) of ``data`` from ``crc``: fastcrc's C function when
#: pymavlink has it, else pymavlink's Python one (which always starts at 0xFFFF)
crc_x25: Callable[[bytes, int], int] = (_mcrf4xx if _mcrf4xx is not None
                                        else lambda data, _crc: _crc16(data))


#: ``(magic byte, header pack, CRC pack, crc_x25)``: the parts of :func:`frame_payload`, for a
#: caller that frames many payloads in one loop (the bridge's busy telemetry tick writes its steps
#: out; tests/bridge/test_tele12_framing.py holds the two to the same bytes)
FRAMING = (_MAGIC, _HEADER.pack, _CRC.pack, crc_x25)


def frame_payload(payload: bytes, lo: int, hi: int, extra: bytes, seq: int, sysid: int,
                  compid: int) -> bytes:
    """The unsigned MAVLink 2 frame of a message's whole ``payload`` (what :func:`pack` builds
    from the same payload): truncated, header, X.25 CRC over header, body and CRC_EXTRA."""
    body = payload.rstrip(b"\0") or payload[:1]      # MAVLink 2 truncation keeps one byte
    frame = _HEADER.pack(len(body), 0, 0, seq, sysid, compid, lo, hi) + body
    return _MAGIC + frame + _CRC.pack(crc_x25(frame + extra, 0xFFFF))


def _payload_for(msg_id: int) -> Payload | None:
    cls = mavlink.mavlink_map.get(msg_id)
    if cls is None:
        return None
    scope = {"pack": cls.unpacker.pack}
    exec(compile(_payload_source(cls), f"<wire_pack {cls.msgname}>", "exec"), scope)
    return scope["payload"]


def pack(msg, mav: mavlink.MAVLink) -> bytes:
    """The frame ``msg.pack(mav)`` would return (sequence number ``mav.seq``), without its side
    copies on ``msg``, for a pymavlink message or a :class:`Frame`; pymavlink's own ``pack`` for
    a signed link or a message class of our own."""
    if type(msg) is Frame:
        if mav.signing.sign_outgoing:
            return msg.pack(mav)
        spec = _FRAME_SPEC.get(msg.cls)
        if spec is None:
            spec = _frame_spec(msg.cls)
        fn, lo, hi, extra = spec
        return frame_payload(fn(msg.args), lo, hi, extra, mav.seq, mav.srcSystem, mav.srcComponent)
    else:
        cls = type(msg)
        mid = cls.id
        if mav.signing.sign_outgoing or mavlink.mavlink_map.get(mid) is not cls:
            return msg.pack(mav)
        fn = _PAYLOAD.get(mid)
        if fn is None:
            fn = _PAYLOAD[mid] = _payload_for(mid)
        payload = fn(msg)
    return frame_payload(payload, mid & 0xFFFF, mid >> 16, _EXTRA[cls.crc_extra], mav.seq,
                         mav.srcSystem, mav.srcComponent)
