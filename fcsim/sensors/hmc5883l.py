"""Emulated Honeywell HMC5883L magnetometer, register level (I2C 0x1E).

Register map (HMC5883L datasheet, table 2):

====  ==========  =====  ======================================================
reg   name        reset  behaviour here
====  ==========  =====  ======================================================
0x00  CONFIG_A    0x10   bits 4:2 output rate (0.75 … 75 Hz, continuous mode),
                         bits 1:0 measurement mode: 01/10 add the ±(1.16, 1.16,
                         1.08) Ga self-test bias field; averaging bits stored only
0x01  CONFIG_B    0x20   bits 7:5 gain → 1370/1090/820/660/440/390/330/230 LSB/Ga
0x02  MODE        0x01   bits 1:0: 00 continuous, 01 single shot (one measurement
                         6 ms after the write, then MODE reads 0x03 idle), 1x idle
0x03  DATA X,Z,Y  0x00   read-only, big-endian int16 in X, **Z**, Y order;
                         −2048…2047, −4096 on an axis that over-ranges
0x09  STATUS      0x00   bit 0 RDY (data landed, cleared during a conversion),
                         bit 1 LOCK
0x0A  ID A/B/C    'H43'  read-only
====  ==========  =====  ======================================================

Data lock (datasheet "Data Output Register Operation"): once some but not all
six data bytes have been read, or MODE has been read, new results are held
back until all six have been read or CONFIG_A / MODE is written.  The pointer
auto-increments and wraps from 0x0C to 0x00 (HMC5843 manual; the 5883L sheet
only says "+1").  The real part returns 0 for an invalid address and ignores
writes to one; this emulator NACKs a transaction starting on one instead, so a
driver bug is visible.  Not modelled: the first measurement after a gain
change using the previous gain, and averaging reducing the noise.
"""
from __future__ import annotations

import math
import struct

import numpy as np

from fcsim.sensors.chip_signal import GaussianBlock, quantise
from fcsim.sensors.i2c_bus import RegisterFile

ADDRESS = 0x1E
REG_CONFIG_A, REG_CONFIG_B, REG_MODE, REG_DATA_X_MSB, REG_STATUS, REG_ID_A = 0x00, 0x01, 0x02, 0x03, 0x09, 0x0A
MODE_CONTINUOUS, MODE_SINGLE, MODE_IDLE = 0x00, 0x01, 0x03
RDY_BIT, LOCK_BIT = 0x01, 0x02
GAIN_LSB_PER_GAUSS = (1370.0, 1090.0, 820.0, 660.0, 440.0, 390.0, 330.0, 230.0)
OUTPUT_RATE_HZ = (0.75, 1.5, 3.0, 7.5, 15.0, 30.0, 75.0, 75.0)  # 7 is "reserved"
SELF_TEST_GAUSS = (1.16, 1.16, 1.08)  # chip X, Y, Z
SINGLE_SHOT_CONVERSION_US = 6000
OVERFLOW_COUNTS = -4096
COUNT_MIN, COUNT_MAX = -2048, 2047

_RESET = {REG_CONFIG_A: 0x10, REG_CONFIG_B: 0x20, REG_MODE: MODE_SINGLE,
          REG_ID_A: ord("H"), REG_ID_A + 1: ord("4"), REG_ID_A + 2: ord("3")}
_READABLE = frozenset(range(0x00, 0x0D))
_WRITABLE = frozenset((REG_CONFIG_A, REG_CONFIG_B, REG_MODE))
_DATA = frozenset(range(REG_DATA_X_MSB, REG_DATA_X_MSB + 6))
_BE3 = struct.Struct(">hhh")
_ST_X, _ST_Y, _ST_Z = SELF_TEST_GAUSS
_NONE_UNREAD: frozenset[int] = frozenset()


def _next_address(register: int) -> int:
    return 0 if register >= 0x0C else register + 1


class Hmc5883lChip:
    """The HMC5883L as the firmware sees it over I2C.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the additive white noise.
    noise_gauss : float
        1-sigma noise per measurement, gauss (``cfg.sensors.mag.noise_gauss``).
    """

    def __init__(self, rng: np.random.Generator, noise_gauss: float = 0.0, address: int = ADDRESS) -> None:
        self.address = address
        self.noise_gauss = float(noise_gauss)
        self._noise = GaussianBlock(rng)
        self._file = RegisterFile(_RESET, _READABLE, _WRITABLE, _next_address)
        self._t_us = 0
        # Power-on: MODE reads "single" but no conversion is pending (idle until written).
        self._due_us: int | None = None
        self._locked = False
        self._unread: set[int] = set()
        self.measurements = 0
        #: True (default): the single shot's register traffic -- the driver's 6-byte data read
        #: and its one-byte MODE write -- and :meth:`sample`'s conversion written out (the same
        #: bytes and state as the readable paths, tests/perf/test_dev10_mag.py); False: every
        #: transaction through :class:`RegisterFile` and the address sets
        self.fast_registers = True
        self._regs = self._file.regs     # the register space (reset in place: never rebound)

    # -- I2cDevice ----------------------------------------------------------
    def write_registers(self, register: int, data: bytes) -> bool:
        """Write ``data`` from ``register`` on; CONFIG_A / MODE writes unlock the data and (re)start conversions; ``False`` = NACK."""
        if register == REG_MODE and len(data) == 1 and self.fast_registers:
            # the driver's re-trigger, as the general path below runs it for addresses [MODE]
            regs = self._regs
            v = data[0]
            regs[REG_MODE] = v
            self._locked = False
            mode = v & 0x03
            if mode == MODE_SINGLE:
                self._due_us = self._t_us + SINGLE_SHOT_CONVERSION_US
                regs[REG_STATUS] &= ~(LOCK_BIT | RDY_BIT) & 0xFF
            else:
                regs[REG_STATUS] &= ~LOCK_BIT & 0xFF
                self._due_us = (self._t_us + self._continuous_period_us() if mode == MODE_CONTINUOUS
                                else None)
            return True
        addrs = self._file.write(register, data)
        if addrs is None:
            return False
        regs = self._file.regs
        if REG_CONFIG_A in addrs or REG_MODE in addrs:
            self._locked = False
            regs[REG_STATUS] &= ~LOCK_BIT & 0xFF
        if REG_MODE in addrs:
            mode = regs[REG_MODE] & 0x03
            if mode == MODE_SINGLE:
                self._due_us = self._t_us + SINGLE_SHOT_CONVERSION_US
                regs[REG_STATUS] &= ~RDY_BIT & 0xFF
            elif mode == MODE_CONTINUOUS:
                self._due_us = self._t_us + self._continuous_period_us()
            else:
                self._due_us = None
        return True

    def read_registers(self, register: int, count: int) -> bytes | None:
        """Burst read (the pointer wraps after 0x0C); reading MODE or part of the data locks it until all six are read; ``None`` = NACK."""
        if register == REG_DATA_X_MSB and count == 6 and self.fast_registers:
            # all six data bytes and nothing else: every one read, so the data unlocks
            regs = self._regs
            out = bytes(regs[REG_DATA_X_MSB:REG_DATA_X_MSB + 6])
            self._unread = _NONE_UNREAD
            self._locked = False
            regs[REG_STATUS] &= ~LOCK_BIT & 0xFF
            return out
        out = self._file.read(register, count)
        if out is None:
            return None
        touched = self._file.addresses(register, count)
        if REG_MODE in touched:
            self._lock()
        data_read = _DATA.intersection(touched)
        if data_read:
            self._unread -= data_read
            if self._unread:
                self._lock()
            else:
                self._locked = False
                self._file.regs[REG_STATUS] &= ~LOCK_BIT & 0xFF
        return out

    # -- physics side ---------------------------------------------------------
    def set_input(self, value_si: tuple[float, float, float], t_us: int) -> None:
        """Apply flux density ``value_si`` (gauss, chip axes) at ``t_us``.

        A pending conversion whose due time has passed completes with this
        input (the sim steps far faster than the 6 ms conversion).
        """
        self._t_us = t_us
        due = self._due_us
        if due is None or t_us < due or self._locked:
            return
        regs = self._file.regs
        if regs[REG_MODE] & 0x03 == MODE_SINGLE:
            self._due_us = None
            regs[REG_MODE] = (regs[REG_MODE] & 0xFC) | MODE_IDLE
        else:
            period = self._continuous_period_us()
            self._due_us = due + period if due + period > t_us else t_us + period
        self._measure(value_si)

    def sample(self, u0: float, u1: float, u2: float, t_us: int) -> None:
        """:meth:`set_input` taking the three axes apart: no tuple, and with
        :attr:`fast_registers` the conversion written out (the same arithmetic in the same
        order as :meth:`_measure`)."""
        self._t_us = t_us
        due = self._due_us
        if due is None or t_us < due or self._locked:
            return
        if not self.fast_registers:
            self.set_input((u0, u1, u2), t_us)
            return
        regs = self._regs
        mode = regs[REG_MODE]
        if mode & 0x03 == MODE_SINGLE:
            self._due_us = None
            regs[REG_MODE] = (mode & 0xFC) | MODE_IDLE
        else:
            period = self._continuous_period_us()
            self._due_us = due + period if due + period > t_us else t_us + period
        k = GAIN_LSB_PER_GAUSS[regs[REG_CONFIG_B] >> 5]
        sigma = self.noise_gauss
        if sigma > 0.0:
            n0, n1, n2 = self._noise.next3()
        else:
            n0 = n1 = n2 = 0.0
        bias = regs[REG_CONFIG_A] & 0x03
        sign = 1.0 if bias == 1 else -1.0 if bias == 2 else 0.0
        floor = math.floor
        # _counts written out: saturating to one beyond the range then flagging is flagging
        cx = floor((u0 + sigma * n0 + sign * _ST_X) * k + 0.5)
        cy = floor((u1 + sigma * n1 + sign * _ST_Y) * k + 0.5)
        cz = floor((u2 + sigma * n2 + sign * _ST_Z) * k + 0.5)
        _BE3.pack_into(regs, REG_DATA_X_MSB,
                       OVERFLOW_COUNTS if cx < COUNT_MIN or cx > COUNT_MAX else cx,
                       OVERFLOW_COUNTS if cz < COUNT_MIN or cz > COUNT_MAX else cz,
                       OVERFLOW_COUNTS if cy < COUNT_MIN or cy > COUNT_MAX else cy)
        regs[REG_STATUS] |= RDY_BIT
        self._unread = _DATA              # a frozenset: ``-=`` rebinds, never mutates it
        self.measurements += 1

    def _measure(self, b: tuple[float, float, float]) -> None:
        regs = self._file.regs
        k = GAIN_LSB_PER_GAUSS[regs[REG_CONFIG_B] >> 5]
        sigma = self.noise_gauss
        n = self._noise.next3() if sigma > 0.0 else (0.0, 0.0, 0.0)
        bias = regs[REG_CONFIG_A] & 0x03
        sign = 1.0 if bias == 1 else -1.0 if bias == 2 else 0.0
        x, y, z = (b[i] + sigma * n[i] + sign * SELF_TEST_GAUSS[i] for i in range(3))
        _BE3.pack_into(regs, REG_DATA_X_MSB, _counts(x, k), _counts(z, k), _counts(y, k))
        regs[REG_STATUS] |= RDY_BIT
        self._unread = set(_DATA)
        self.measurements += 1

    def _lock(self) -> None:
        self._locked = True
        self._file.regs[REG_STATUS] |= LOCK_BIT

    def _continuous_period_us(self) -> int:
        return round(1e6 / OUTPUT_RATE_HZ[(self._file.regs[REG_CONFIG_A] >> 2) & 0x07])

    @property
    def gain_lsb_per_gauss(self) -> float:
        """Current gain from CONFIG_B."""
        return GAIN_LSB_PER_GAUSS[self._file.regs[REG_CONFIG_B] >> 5]

    @property
    def register_file(self) -> bytearray:
        """The raw 256-byte register space (for inspection in tests)."""
        return self._file.regs


def _counts(value_gauss: float, lsb_per_gauss: float) -> int:
    c = quantise(value_gauss, lsb_per_gauss, COUNT_MIN - 1, COUNT_MAX + 1)
    return OVERFLOW_COUNTS if c < COUNT_MIN or c > COUNT_MAX else c
