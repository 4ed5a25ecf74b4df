"""The first real HAL backend: an I2C bus made of the thesis sketch's serial text.

A SparkFun 9DOF stick on an Arduino running the thesis sketch (appendix A.2,
see :mod:`fcsim.sensors.sketch_stream`) prints ``ACCEL:`` / ``GYRO:`` /
``MAG:`` lines of raw register values.  :class:`SerialImuBus` parses them from
a pyserial port and serves them as the three chips' data registers, so the
unchanged AeroQuad drivers in ``firmware_model.drivers`` run against the real
stick.

Register view per chip: the data registers hold the latest parsed line
(ADXL345 0x32-0x37 little-endian; ITG-3200 0x1D-0x22 and HMC5883L 0x03-0x08
big-endian, the MAG numbers being X, Z, Y exactly as read); until a chip's
first line arrives its data registers NACK.  ID and configuration registers
read back the values the sketch configured (DEVID 0xE5, POWER_CTL 0x08,
DATA_FORMAT 0x00 = ±2 g at 256 LSB/g, WHO_AM_I 0x68, DLPF_FS 0x1B, CONFIG_A
0x10, CONFIG_B 0x20, MODE 0x00, ID 'H43').  Writes to configuration
registers are ACKed and stored for read-back but cannot reach the stick; they
are counted in :attr:`SerialImuBus.ignored_writes`.  Everything else NACKs
(ITG temperature too: the sketch does not stream it).

Parsing is tolerant: ``\\r`` is stripped, the digit-only boot read-backs are
collected in :attr:`SerialImuBus.boot_readbacks`, and any other line that does
not match (garbage, a line cut by a reconnect, values outside int16) is
dropped and counted in :attr:`SerialImuBus.rejected_lines`.
"""
from __future__ import annotations

import re
import struct

from fcsim.sensors.i2c_bus import RegisterFile

ADXL345_ADDRESS, ITG3200_ADDRESS, HMC5883L_ADDRESS = 0x53, 0x68, 0x1E
MAX_LINE_BYTES = 96

_INT = r"(-?\d{1,6})"
_PATTERNS = (
    ("accel", re.compile(rf"ACCEL: ?{_INT}\t{_INT}\t{_INT}")),
    ("gyro", re.compile(rf"GYRO: ?{_INT}\t{_INT}\t{_INT}")),
    ("mag", re.compile(rf"MAG: ?{_INT},{_INT},{_INT}?")),
)
_BOOT = re.compile(r"\d{1,3}")

#: address → (reset values, readable config/ID registers, writable registers,
#:            data register start, struct for the three int16)
_CHIPS = {
    ADXL345_ADDRESS: ({0x00: 0xE5, 0x2C: 0x0A, 0x2D: 0x08, 0x31: 0x00},
                      frozenset((0x00, 0x2C, 0x2D, 0x31)), frozenset((0x2C, 0x2D, 0x31)),
                      0x32, struct.Struct("<hhh")),
    ITG3200_ADDRESS: ({0x00: 0x68, 0x15: 0x00, 0x16: 0x1B, 0x3E: 0x00},
                      frozenset((0x00, 0x15, 0x16, 0x3E)), frozenset((0x15, 0x16, 0x3E)),
                      0x1D, struct.Struct(">hhh")),
    HMC5883L_ADDRESS: ({0x00: 0x10, 0x01: 0x20, 0x02: 0x00, 0x0A: ord("H"), 0x0B: ord("4"), 0x0C: ord("3")},
                       frozenset((0x00, 0x01, 0x02, 0x09, 0x0A, 0x0B, 0x0C)), frozenset((0x00, 0x01, 0x02)),
                       0x03, struct.Struct(">hhh")),
}
_KIND_ADDRESS = {"accel": ADXL345_ADDRESS, "gyro": ITG3200_ADDRESS, "mag": HMC5883L_ADDRESS}


class SerialImuBus:
    """:class:`firmware_model.hal.I2cBus` over the thesis sketch's text stream.

    Parameters
    ----------
    port : pyserial ``Serial`` (or anything with ``in_waiting``/``read``, or
        ``read_available()`` as :class:`firmware_model.hal.SerialPort`)
        Polled without blocking on every bus transaction.
    """

    def __init__(self, port) -> None:
        self.port = port
        self._buf = bytearray()
        self._files: dict[int, RegisterFile] = {}
        self._data_start: dict[int, int] = {}
        self._struct: dict[int, struct.Struct] = {}
        for addr, (reset, cfg, writable, start, st) in _CHIPS.items():
            data = frozenset(range(start, start + 6))
            self._files[addr] = RegisterFile(reset, cfg | data, writable)
            self._data_start[addr] = start
            self._struct[addr] = st
        self._has_data = {addr: False for addr in _CHIPS}
        self._mag_last = [0, 0, 0]
        self.lines = {"accel": 0, "gyro": 0, "mag": 0}
        self.partial_mag_lines = 0
        self.rejected_lines = 0
        self.boot_readbacks: list[int] = []
        self.ignored_writes = 0
        self.bytes_received = 0

    # -- firmware_model.hal.I2cBus --------------------------------------------------
    def write(self, address: int, register: int, data: bytes) -> bool:
        """ACK and store a configuration write (it cannot reach the stick)."""
        self.poll()
        f = self._files.get(address)
        if f is None or f.write(register, bytes(data)) is None:
            return False
        self.ignored_writes += 1
        return True

    def read(self, address: int, register: int, count: int) -> bytes | None:
        """Serve ID/config read-backs and the latest streamed data registers."""
        self.poll()
        f = self._files.get(address)
        if f is None or count <= 0:
            return None
        start = self._data_start[address]
        touched = f.addresses(register, count)
        if not self._has_data[address] and any(start <= a < start + 6 for a in touched):
            return None
        return f.read(register, count)

    # -- stream -----------------------------------------------------------------------
    def poll(self) -> int:
        """Drain the port without blocking and parse complete lines; returns lines parsed."""
        chunk = self._receive()
        if not chunk:
            return 0
        self.bytes_received += len(chunk)
        self._buf += chunk
        parsed = 0
        while True:
            nl = self._buf.find(b"\n")
            if nl < 0:
                break
            line = bytes(self._buf[:nl]).rstrip(b"\r")
            del self._buf[:nl + 1]
            parsed += self._parse(line)
        if len(self._buf) > MAX_LINE_BYTES:  # no newline in sight: noise, drop it
            self._buf.clear()
            self.rejected_lines += 1
        return parsed

    def _receive(self) -> bytes:
        port = self.port
        if hasattr(port, "read_available"):
            return port.read_available()
        n = port.in_waiting
        return port.read(n) if n else b""

    def _parse(self, line: bytes) -> int:
        try:
            text = line.decode("ascii")
        except UnicodeDecodeError:
            self.rejected_lines += 1
            return 0
        if _BOOT.fullmatch(text):
            self.boot_readbacks.append(int(text))
            return 1
        for kind, pattern in _PATTERNS:
            m = pattern.fullmatch(text)
            if m is None:
                continue
            if kind == "mag" and m.group(3) is None and not text.endswith(","):
                break
            values = [int(g) if g is not None else None for g in m.groups()]
            if any(v is not None and not -32768 <= v <= 32767 for v in values):
                break
            if values[2] is None:
                # the two-value MAG line: keep the previous third register
                self.partial_mag_lines += 1
                values[2] = self._mag_last[2]
            if kind == "mag":
                self._mag_last = values
            self._store(_KIND_ADDRESS[kind], values)
            self.lines[kind] += 1
            return 1
        self.rejected_lines += 1
        return 0

    def _store(self, address: int, values: list[int]) -> None:
        f = self._files[address]
        self._struct[address].pack_into(f.regs, self._data_start[address], *values)
        self._has_data[address] = True
        if address == HMC5883L_ADDRESS:
            f.regs[0x09] = 0x01  # RDY
