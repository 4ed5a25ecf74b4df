"""Minimal ULog writer for tests (ULog file format, docs.px4.io "ULog File Format").

File = 16-byte header (``ULog\\x01\\x12\\x35``, version 1, uint64 start time µs), then
messages ``uint16 size, uint8 type, payload``: FLAG_BITS 'B' (must come first), FORMAT
'F' (``name:type field;...``), INFO 'I', ADD_LOGGED 'A' (multi_id, msg_id, name) and
DATA 'D' (msg_id + packed fields, little-endian, no padding).
"""

from __future__ import annotations

import struct

_TYPES = {"int8_t": "b", "uint8_t": "B", "int16_t": "h", "uint16_t": "H", "int32_t": "i",
          "uint32_t": "I", "int64_t": "q", "uint64_t": "Q", "float": "f", "double": "d",
          "bool": "?", "char": "c"}


class ULogWriter:
    """Collect formats and samples, then :meth:`to_bytes`.

    ``formats``: name -> list of (type, field, array length or 0); a type may be another
    declared format (nested, e.g. ``esc_report``). The first field must be
    ``uint64_t timestamp`` for logged topics.
    """

    def __init__(self, start_us: int = 0):
        self._buf = bytearray(b"ULog\x01\x12\x35" + bytes([1]) + struct.pack("<Q", start_us))
        self._add(b"B", bytes(16) + struct.pack("<3Q", 0, 0, 0))
        self._formats: dict[str, list] = {}
        self._ids: dict[str, int] = {}

    def _add(self, kind: bytes, payload: bytes) -> None:
        self._buf += struct.pack("<HB", len(payload), kind[0]) + payload

    def info(self, key: str, value: str) -> None:
        k = f"char[{len(value)}] {key}".encode()
        self._add(b"I", bytes([len(k)]) + k + value.encode())

    def add_format(self, name: str, fields: list[tuple[str, str, int]]) -> None:
        self._formats[name] = fields
        body = ";".join(f"{t}[{n}] {f}" if n else f"{t} {f}" for t, f, n in fields) + ";"
        self._add(b"F", f"{name}:{body}".encode())

    def subscribe(self, name: str, multi_id: int = 0) -> None:
        msg_id = len(self._ids)
        self._ids[name] = msg_id
        self._add(b"A", struct.pack("<BH", multi_id, msg_id) + name.encode())

    def _pack(self, name: str, values: dict) -> bytes:
        out = b""
        for typ, field, n in self._formats[name]:
            v = values.get(field, [0] * n if n else 0)
            items = list(v) if n else [v]
            for item in items:
                if typ in _TYPES:
                    out += struct.pack("<" + _TYPES[typ], item)
                else:
                    out += self._pack(typ, item or {})
        return out

    def data(self, name: str, values: dict) -> None:
        self._add(b"D", struct.pack("<H", self._ids[name]) + self._pack(name, values))

    def to_bytes(self) -> bytes:
        return bytes(self._buf)


def hover_ulog_bytes(n: int = 100) -> bytes:
    """1 s of 100 Hz sensor_combined + attitude, 50 Hz actuator_outputs and ESC rpm,
    10 Hz battery; ESC rpm of motor i = 10000 + 100 i; outputs 1500 + 10 i µs."""
    w = ULogWriter(start_us=0)
    w.info("sys_name", "PX4")
    w.add_format("sensor_combined", [("uint64_t", "timestamp", 0), ("float", "gyro_rad", 3),
                                     ("float", "accelerometer_m_s2", 3)])
    w.add_format("vehicle_attitude", [("uint64_t", "timestamp", 0), ("float", "q", 4)])
    w.add_format("actuator_outputs", [("uint64_t", "timestamp", 0),
                                      ("uint32_t", "noutputs", 0), ("float", "output", 16)])
    w.add_format("esc_report", [("uint64_t", "timestamp", 0), ("int32_t", "esc_rpm", 0),
                                ("float", "esc_voltage", 0)])
    w.add_format("esc_status", [("uint64_t", "timestamp", 0), ("uint8_t", "esc_count", 0),
                                ("esc_report", "esc", 4)])
    w.add_format("battery_status", [("uint64_t", "timestamp", 0), ("float", "voltage_v", 0)])
    for name in ("sensor_combined", "vehicle_attitude", "actuator_outputs", "esc_status",
                 "battery_status"):
        w.subscribe(name)
    for i in range(n):
        t = 1_000_000 + i * 10_000
        wob = 0.001 * (i % 7)
        w.data("sensor_combined", {"timestamp": t, "gyro_rad": [0.01 + wob, -0.02 + wob, wob],
                                   "accelerometer_m_s2": [wob, -wob, -9.81 + wob]})
        w.data("vehicle_attitude", {"timestamp": t + 1, "q": [1.0, 0.0, 0.0, 0.0]})
        if i % 2 == 0:
            w.data("actuator_outputs", {"timestamp": t + 2, "noutputs": 4,
                                        "output": [1500 + 10 * k for k in range(1, 5)] + [0] * 12})
            w.data("esc_status", {"timestamp": t + 3, "esc_count": 4,
                                  "esc": [{"timestamp": t, "esc_rpm": 10000 + 100 * k,
                                           "esc_voltage": 16.0} for k in range(1, 5)]})
        if i % 10 == 0:
            w.data("battery_status", {"timestamp": t + 4, "voltage_v": 16.2 - 0.01 * i})
    return w.to_bytes()
