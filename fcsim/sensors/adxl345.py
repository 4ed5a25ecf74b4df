"""Emulated Analog Devices ADXL345 accelerometer, register level (I2C 0x53).

Register map (ADXL345 datasheet Rev. E, table 19) -- what is modelled:

====  ===========  =====  =====================================================
reg   name         reset  behaviour here
====  ===========  =====  =====================================================
0x00  DEVID        0xE5   read-only
0x1D  THRESH_TAP   0x00   stored only (tap/activity/free-fall logic not modelled)
0x1E  OFSX..OFSZ   0x00   int8 offset, 15.6 mg/LSB, added to the output
..    ...                 0x21-0x2A stored only
0x2B  ACT_TAP_ST   0x00   read-only, always 0
0x2C  BW_RATE      0x0A   rate code → ODR = 3200 Hz / 2^(15 − code); low-pass at ODR/2
0x2D  POWER_CTL    0x00   bit 3 Measure: data registers stay 0 until set; clearing it
                          holds the last sample (standby)
0x2E  INT_ENABLE   0x00   stored only
0x2F  INT_MAP      0x00   stored only
0x30  INT_SOURCE   0x02   read-only; bit 7 DATA_READY set per new sample, cleared by
                          reading the data registers; bit 1 (watermark) as at reset
0x31  DATA_FORMAT  0x00   bit 3 FULL_RES, bit 2 JUSTIFY, bits 1:0 range ±2/4/8/16 g
0x32  DATAX0..Z1   0x00   read-only, little-endian int16 X, Y, Z
0x38  FIFO_CTL     0x00   stored only (the FIFO is bypassed)
0x39  FIFO_STATUS  0x00   read-only, 0
====  ===========  =====  =====================================================

Scale: full resolution keeps 256 LSB/g (3.9 mg/LSB) with 10 + range bits;
otherwise 10 bits over the range (256, 128, 64, 32 LSB/g).  Registers
0x01-0x1C are "reserved, do not access": this emulator NACKs a transaction
that *starts* on one (a real part ACKs and returns undefined data); a burst
that runs past 0x39 reads 0x00.
"""
from __future__ import annotations

import math
import struct
from math import floor

import numpy as np

from fcsim.sensors.chip_signal import TWO_PI, FirstOrderLowPass3, GaussianBlock, quantise
from fcsim.sensors.burst_read import BurstReadChip
from fcsim.sensors.i2c_bus import RegisterFile
from fcsim.sensors.sim_epoch import epoch_moving

ADDRESS = 0x53
STANDARD_GRAVITY_M_S2 = 9.80665
REG_DEVID, REG_OFSX, REG_BW_RATE, REG_POWER_CTL = 0x00, 0x1E, 0x2C, 0x2D
REG_INT_SOURCE, REG_DATA_FORMAT, REG_DATAX0 = 0x30, 0x31, 0x32
DEVID = 0xE5
MEASURE_BIT = 0x08
FULL_RES_BIT, JUSTIFY_BIT = 0x08, 0x04
DATA_READY_BIT = 0x80
OFFSET_G_PER_LSB = 0.0156
FULL_RES_LSB_PER_G = 256.0
#: range bits D1:D0 → ±g
RANGE_G = (2.0, 4.0, 8.0, 16.0)

_RESET = {REG_DEVID: DEVID, REG_BW_RATE: 0x0A, REG_INT_SOURCE: 0x02}
_READABLE = frozenset([0x00, *range(0x1D, 0x3A)])
_WRITABLE = frozenset([*range(0x1D, 0x2B), *range(0x2C, 0x30), 0x31, 0x38])
_LE3 = struct.Struct("<hhh")
_DATA = frozenset(range(REG_DATAX0, REG_DATAX0 + 6))


def output_data_rate_hz(bw_rate: int) -> float:
    """ODR from BW_RATE's rate code (datasheet table 7); 0x0B → 200 Hz."""
    return 3200.0 / 2 ** (15 - (bw_rate & 0x0F))


def format_scale(data_format: int) -> tuple[float, int]:
    """(LSB per g, number of bits) for a DATA_FORMAT value (datasheet table 1)."""
    rng_g = RANGE_G[data_format & 0x03]
    if data_format & FULL_RES_BIT:
        return FULL_RES_LSB_PER_G, 10 + (data_format & 0x03)
    return 1024.0 / (2.0 * rng_g), 10


class Adxl345Chip(BurstReadChip):
    """The ADXL345 as the firmware sees it over I2C.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the additive white noise.
    noise_m_s2 : float
        1-sigma noise per output sample, m/s² (``cfg.sensors.accel.noise_m_s2``).
    address : int
        7-bit address (0x53 with SDO/ALT low, as on the SparkFun 9DOF stick).
    """

    STATUS_REG = REG_INT_SOURCE
    STATUS_CLEAR_MASK = ~DATA_READY_BIT & 0xFF

    noise_m_s2 = epoch_moving("_noise_m_s2", "1-sigma noise per output sample, m/s²; setting it moves the sensor "
                              "epoch, so the frame burst's stamped check asks again")

    def __init__(self, rng: np.random.Generator, noise_m_s2: float = 0.0, address: int = ADDRESS) -> None:
        self.address = address
        self._noise_m_s2 = float(noise_m_s2)
        self._noise = GaussianBlock(rng)
        self._init_burst_reads(RegisterFile(_RESET, _READABLE, _WRITABLE))
        self._lpf = FirstOrderLowPass3(None)
        self._next_sample_us: int | None = None
        self._configure()

    # -- I2cDevice ----------------------------------------------------------
    def write_registers(self, register: int, data: bytes) -> bool:
        """Write ``data`` from ``register`` on; a write to BW_RATE, DATA_FORMAT or OFSx reconfigures; ``False`` = NACK."""
        if self.held_by is not None:        # (before the count: the holder reloads after a write)
            self.held_by()
        self.writes += 1
        addrs = self._file.write(register, data)
        if addrs is None:
            return False
        if REG_BW_RATE in addrs or REG_DATA_FORMAT in addrs or any(REG_OFSX <= a <= REG_OFSX + 2 for a in addrs):
            self._configure()
        return True

    def _burst_clears(self, addresses: list[int]) -> bool:
        """Reading any of DATAX0..DATAZ1 clears INT_SOURCE.DATA_READY."""
        return not _DATA.isdisjoint(addresses)

    # -- physics side ---------------------------------------------------------
    def set_input(self, value_si: tuple[float, float, float], t_us: int) -> None:
        """Apply specific force ``value_si`` (m/s², chip axes) at time ``t_us``."""
        if self.held_by is not None:
            self.held_by()
        y = self._lpf.step(value_si, t_us)
        regs = self._file.regs
        if not regs[REG_POWER_CTL] & MEASURE_BIT:
            self._next_sample_us = None
            return
        nxt = self._next_sample_us
        if nxt is not None and t_us < nxt:
            return  # between output samples the data registers hold
        self._next_sample_us = (t_us if nxt is None else nxt) + self._period_us
        if nxt is not None and self._next_sample_us <= t_us:
            self._next_sample_us = t_us + self._period_us  # caller stepped slower than the ODR
        sigma = self.noise_m_s2
        n = self._noise.next3() if sigma > 0.0 else (0.0, 0.0, 0.0)
        k, lo, hi, off = self._counts_per_m_s2, self._lo, self._hi, self._offset_m_s2
        c = (quantise(y[0] + off[0] + sigma * n[0], k, lo, hi),
             quantise(y[1] + off[1] + sigma * n[1], k, lo, hi),
             quantise(y[2] + off[2] + sigma * n[2], k, lo, hi))
        s = self._justify_shift
        _LE3.pack_into(regs, REG_DATAX0, c[0] << s, c[1] << s, c[2] << s)
        regs[REG_INT_SOURCE] |= DATA_READY_BIT

    def sample(self, u0: float, u1: float, u2: float, t_us: int) -> None:
        """:meth:`set_input` fused into one call (the per-pass fast path, same bytes).

        The board calls this five times per frame: the low-pass step, the noise
        draw and the three quantisations of :meth:`set_input` are written out
        inline here on plain floats, in the same order and with the same
        arithmetic, so the register bytes are identical (tests/perf).
        """
        if self.held_by is not None:
            self.held_by()
        f = self._lpf
        t0 = f._t_us
        f._t_us = t_us
        if t0 is None or f.cutoff_hz is None:
            y0, y1, y2 = u0, u1, u2
        else:
            dt_us = t_us - t0
            if dt_us != f._dt_us:
                f._dt_us = dt_us
                f._alpha = 1.0 - math.exp(-max(dt_us, 0) * 1e-6 * TWO_PI * f.cutoff_hz)
            a = f._alpha
            y0 = f._y0 + a * (u0 - f._y0)
            y1 = f._y1 + a * (u1 - f._y1)
            y2 = f._y2 + a * (u2 - f._y2)
        f._y0, f._y1, f._y2 = y0, y1, y2
        regs = self._file.regs
        if not regs[REG_POWER_CTL] & MEASURE_BIT:
            self._next_sample_us = None
            return
        nxt = self._next_sample_us
        if nxt is not None and t_us < nxt:
            return
        self._next_sample_us = (t_us if nxt is None else nxt) + self._period_us
        if nxt is not None and self._next_sample_us <= t_us:
            self._next_sample_us = t_us + self._period_us
        sigma = self.noise_m_s2
        if sigma > 0.0:
            g = self._noise
            i = g._i
            if i + 3 > len(g._buf):
                g._buf = g._rng.standard_normal(g._block).tolist()
                i = 0
            g._i = i + 3
            b = g._buf
            n0, n1, n2 = b[i], b[i + 1], b[i + 2]
        else:
            n0 = n1 = n2 = 0.0
        k, lo, hi, off = self._counts_per_m_s2, self._lo, self._hi, self._offset_m_s2
        c0 = floor((y0 + off[0] + sigma * n0) * k + 0.5)
        c1 = floor((y1 + off[1] + sigma * n1) * k + 0.5)
        c2 = floor((y2 + off[2] + sigma * n2) * k + 0.5)
        c0 = lo if c0 < lo else hi if c0 > hi else c0
        c1 = lo if c1 < lo else hi if c1 > hi else c1
        c2 = lo if c2 < lo else hi if c2 > hi else c2
        s = self._justify_shift
        _LE3.pack_into(regs, REG_DATAX0, c0 << s, c1 << s, c2 << s)
        regs[REG_INT_SOURCE] |= DATA_READY_BIT

    @property
    def counts_per_m_s2(self) -> float:
        """Current scale factor (LSB per m/s²) from DATA_FORMAT."""
        return self._counts_per_m_s2

    @property
    def register_file(self) -> bytearray:
        """The raw 256-byte register space (for inspection in tests)."""
        return self._file.regs

    def _configure(self) -> None:
        regs = self._file.regs
        lsb_per_g, bits = format_scale(regs[REG_DATA_FORMAT])
        self._counts_per_m_s2 = lsb_per_g / STANDARD_GRAVITY_M_S2
        self._lo, self._hi = -(1 << (bits - 1)), (1 << (bits - 1)) - 1
        self._justify_shift = 16 - bits if regs[REG_DATA_FORMAT] & JUSTIFY_BIT else 0
        odr_hz = output_data_rate_hz(regs[REG_BW_RATE])
        self._period_us = max(1, round(1e6 / odr_hz))
        self._lpf.set_cutoff(odr_hz / 2.0)
        ofs = [b - 256 if b > 127 else b for b in regs[REG_OFSX:REG_OFSX + 3]]
        self._offset_m_s2 = tuple(o * OFFSET_G_PER_LSB * STANDARD_GRAVITY_M_S2 for o in ofs)
