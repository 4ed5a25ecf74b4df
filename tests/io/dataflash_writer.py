"""Write tiny ArduPilot DataFlash ``.bin`` logs for tests (ArduPilot LogStructure.h).

Each record is ``0xA3 0x95 <type>`` + payload packed little-endian. FMT (type 128,
length 89) records declare the others: Type(B) Length(B) Name(4s) Format(16s)
Columns(64s); Length counts the 3 header bytes.
"""

from __future__ import annotations

import math
import struct

_STRUCT = {"B": "B", "b": "b", "H": "H", "h": "h", "I": "I", "i": "i", "f": "f", "d": "d",
           "Q": "Q", "q": "q", "n": "4s", "N": "16s", "Z": "64s", "c": "h", "C": "H",
           "e": "i", "E": "I", "L": "i", "M": "B"}


class DataFlashWriter:
    """Declare formats with :meth:`fmt`, then append records with :meth:`write`."""

    def __init__(self):
        self._buf = bytearray()
        self._fmts: dict[str, tuple[int, str, struct.Struct]] = {}
        self.fmt(128, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns")

    def fmt(self, type_id: int, name: str, fmt: str, columns: str) -> None:
        st = struct.Struct("<" + "".join(_STRUCT[c] for c in fmt))
        self._fmts[name] = (type_id, fmt, st)
        if name != "FMT" or not self._buf:
            self.write("FMT", type_id, 3 + st.size, name.encode(), fmt.encode(),
                       columns.encode())

    def write(self, name: str, *values) -> None:
        type_id, _, st = self._fmts[name]
        self._buf += b"\xa3\x95" + bytes([type_id]) + st.pack(*values)

    def to_bytes(self) -> bytes:
        return bytes(self._buf)


def hover_bin_bytes(n: int = 100) -> bytes:
    """1 s at 100 Hz IMU/ATT, 50 Hz RCOU + ESC, 10 Hz BAT. Roll = 10 deg, yaw = 90 deg;
    RCOU Ck = 1500 + 10 k µs; ESC i RPM = 20000 + 100 i; gyro x = 0.1 + small wobble."""
    w = DataFlashWriter()
    w.fmt(129, "IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.fmt(130, "ATT", "QccccCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
    w.fmt(131, "RCOU", "QHHHHHHHH", "TimeUS,C1,C2,C3,C4,C5,C6,C7,C8")
    w.fmt(132, "BAT", "QBff", "TimeUS,Inst,Volt,Curr")
    w.fmt(133, "ESC", "QBeff", "TimeUS,Instance,RPM,Volt,Curr")
    for i in range(n):
        t = 500_000 + i * 10_000
        wob = 0.001 * math.sin(i)
        w.write("IMU", t, 0, 0.1 + wob, wob, -wob, 0.2 + wob, -wob, -9.8 + wob)
        w.write("IMU", t, 1, 9.0, 9.0, 9.0, 9.0, 9.0, 9.0)  # second IMU: must be ignored
        w.write("ATT", t + 1, 1000, 1000, 0, 0, 9000, 9000)
        if i % 2 == 0:
            w.write("RCOU", t + 2, *(1500 + 10 * k for k in range(1, 9)))
            for k in range(4):
                w.write("ESC", t + 3, k, (20000 + 100 * (k + 1)) * 100, 15.0, 2.0)
        if i % 10 == 0:
            w.write("BAT", t + 4, 0, 15.5, 3.0)
    return w.to_bytes()
