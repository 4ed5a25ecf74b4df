"""Emulated InvenSense ITG-3200 gyro, register level (I2C 0x68 on the SparkFun 9DOF stick).

Register map (ITG-3200 product specification rev 1.4, section 8):

====  ============  =====  ====================================================
reg   name          reset  behaviour here
====  ============  =====  ====================================================
0x00  WHO_AM_I      0x68   R/W; bits 6:1 are the address (``& 0x7E == 0x68``)
0x15  SMPLRT_DIV    0x00   F_sample = F_internal / (div + 1)
0x16  DLPF_FS       0x00   bits 4:3 FS_SEL (only 3 = ±2000 °/s is a datasheet
                           mode; with any other value the data read 0),
                           bits 2:0 DLPF_CFG → 256/188/98/42/20/10/5 Hz
                           (F_internal 8 kHz for 0, 1 kHz otherwise; 7 = reserved,
                           treated as 256 Hz)
0x17  INT_CFG       0x00   stored only
0x1A  INT_STATUS    0x00   read-only; bit 0 RAW_DATA_RDY set per sample, cleared
                           when INT_STATUS is read
0x1B  TEMP_OUT_H/L         read-only, big-endian; 280 LSB/°C, −13200 at 35 °C
0x1D  GYRO_X..Z H/L 0x00   read-only, big-endian int16 X, Y, Z, 14.375 LSB/(°/s)
0x3E  PWR_MGM       0x00   bit 7 H_RESET: all registers to reset values, filter and
                           data cleared (the bit self-clears); bit 6 SLEEP: no new
                           samples; STBY_x / CLK_SEL stored only
====  ============  =====  ====================================================

Any other start register is NACKed (the real part ACKs and returns undefined
data); a burst that runs over an absent register reads 0x00.  The internal
low-pass is :class:`~fcsim.sensors.chip_signal.FirstOrderLowPass3` at the DLPF
corner (the real filter is higher order; the first-order stand-in has the same
−3 dB point and DC gain -- docs/sensors.md).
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

ADDRESS = 0x68
REG_WHO_AM_I, REG_SMPLRT_DIV, REG_DLPF_FS, REG_INT_STATUS = 0x00, 0x15, 0x16, 0x1A
REG_TEMP_OUT_H, REG_GYRO_XOUT_H, REG_PWR_MGM = 0x1B, 0x1D, 0x3E
H_RESET_BIT, SLEEP_BIT, RAW_DATA_RDY_BIT = 0x80, 0x40, 0x01
FS_SEL_2000DPS = 3
LSB_PER_DEG_S = 14.375
LSB_PER_RAD_S = LSB_PER_DEG_S * 180.0 / math.pi
#: DLPF_CFG → (corner Hz, internal sample rate Hz); index 7 is reserved
DLPF_TABLE = ((256.0, 8000.0), (188.0, 1000.0), (98.0, 1000.0), (42.0, 1000.0),
              (20.0, 1000.0), (10.0, 1000.0), (5.0, 1000.0), (256.0, 8000.0))
TEMP_LSB_PER_C, TEMP_OFFSET_LSB, TEMP_OFFSET_C = 280.0, -13200.0, 35.0

_RESET = {REG_WHO_AM_I: 0x68}
_READABLE = frozenset([0x00, 0x15, 0x16, 0x17, 0x1A, *range(0x1B, 0x23), 0x3E])
_WRITABLE = frozenset([0x00, 0x15, 0x16, 0x17, 0x3E])
_BE3 = struct.Struct(">hhh")
_BE1 = struct.Struct(">h")


class Itg3200Chip(BurstReadChip):
    """The ITG-3200 as the firmware sees it over I2C.

    Parameters
    ----------
    rng : numpy.random.Generator
        Source of the additive white noise.
    noise_rad_s : float
        1-sigma noise per output sample, rad/s (``cfg.sensors.gyro.noise_rad_s``).
    temperature_c : float
        Die temperature reported in TEMP_OUT (a constant; no thermal model).
    address : int
        0x68 (AD0 low, the 9DOF stick) or 0x69.
    """

    STATUS_REG = REG_INT_STATUS
    STATUS_CLEAR_MASK = ~RAW_DATA_RDY_BIT & 0xFF

    noise_rad_s = epoch_moving("_noise_rad_s", "1-sigma noise per output sample, rad/s; setting it moves the sensor "
                              "epoch, so the frame burst's stamped check asks again")

    def __init__(self, rng: np.random.Generator, noise_rad_s: float = 0.0,
                 temperature_c: float = 25.0, address: int = ADDRESS) -> None:
        self.address = address
        self._noise_rad_s = float(noise_rad_s)
        self.temperature_c = float(temperature_c)
        self._noise = GaussianBlock(rng)
        self._init_burst_reads(RegisterFile(_RESET, _READABLE, _WRITABLE))
        self._lpf = FirstOrderLowPass3(None)
        self._power_on()

    def _power_on(self) -> None:
        self._file.reset()
        self._lpf.reset()
        self._next_sample_us: int | None = None
        self._write_temperature()
        self._configure()

    # -- I2cDevice ----------------------------------------------------------
    def write_registers(self, register: int, data: bytes) -> bool:
        """Write ``data`` from ``register`` on; H_RESET powers the chip on again, DLPF_FS / SMPLRT_DIV reconfigure; ``False`` = NACK."""
        if self.held_by is not None:        # (before the count: the holder reloads after a write)
            self.held_by()
        self.writes += 1
        addrs = self._file.write(register, data)
        if addrs is None:
            return False
        regs = self._file.regs
        if REG_PWR_MGM in addrs and regs[REG_PWR_MGM] & H_RESET_BIT:
            self._power_on()
        elif REG_DLPF_FS in addrs or REG_SMPLRT_DIV in addrs:
            self._configure()
        return True

    def _burst_clears(self, addresses: list[int]) -> bool:
        """Reading INT_STATUS clears its RAW_DATA_RDY flag."""
        return REG_INT_STATUS in addresses

    # -- physics side ---------------------------------------------------------
    def set_input(self, value_si: tuple[float, float, float], t_us: int) -> None:
        """Apply angular rate ``value_si`` (rad/s, chip axes, right-handed) at ``t_us``."""
        if self.held_by is not None:
            self.held_by()
        y = self._lpf.step(value_si, t_us)
        regs = self._file.regs
        if regs[REG_PWR_MGM] & SLEEP_BIT:
            self._next_sample_us = None
            return
        nxt = self._next_sample_us
        if nxt is not None and t_us < nxt:
            return
        nxt = t_us if nxt is None else nxt
        self._next_sample_us = nxt + self._period_us if nxt + self._period_us > t_us else t_us + self._period_us
        if not self._fs_ok:
            _BE3.pack_into(regs, REG_GYRO_XOUT_H, 0, 0, 0)
        else:
            sigma = self.noise_rad_s
            n = self._noise.next3() if sigma > 0.0 else (0.0, 0.0, 0.0)
            k = LSB_PER_RAD_S
            _BE3.pack_into(regs, REG_GYRO_XOUT_H,
                           quantise(y[0] + sigma * n[0], k, -32768, 32767),
                           quantise(y[1] + sigma * n[1], k, -32768, 32767),
                           quantise(y[2] + sigma * n[2], k, -32768, 32767))
        regs[REG_INT_STATUS] |= RAW_DATA_RDY_BIT

    def sample(self, u0: float, u1: float, u2: float, t_us: int) -> None:
        """:meth:`set_input` fused into one call (the per-pass fast path, same bytes).

        The low-pass step, noise draw and quantisations of :meth:`set_input`
        written out inline on plain floats, same order and arithmetic
        (tests/perf proves the register bytes and flights identical).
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
        if regs[REG_PWR_MGM] & SLEEP_BIT:
            self._next_sample_us = None
            return
        nxt = self._next_sample_us
        if nxt is not None and t_us < nxt:
            return
        nxt = t_us if nxt is None else nxt
        per = self._period_us
        self._next_sample_us = nxt + per if nxt + per > t_us else t_us + per
        if not self._fs_ok:
            _BE3.pack_into(regs, REG_GYRO_XOUT_H, 0, 0, 0)
        else:
            sigma = self.noise_rad_s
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
            k = LSB_PER_RAD_S
            c0 = floor((y0 + sigma * n0) * k + 0.5)
            c1 = floor((y1 + sigma * n1) * k + 0.5)
            c2 = floor((y2 + sigma * n2) * k + 0.5)
            _BE3.pack_into(regs, REG_GYRO_XOUT_H,
                           -32768 if c0 < -32768 else 32767 if c0 > 32767 else c0,
                           -32768 if c1 < -32768 else 32767 if c1 > 32767 else c1,
                           -32768 if c2 < -32768 else 32767 if c2 > 32767 else c2)
        regs[REG_INT_STATUS] |= RAW_DATA_RDY_BIT

    def set_temperature_c(self, temperature_c: float) -> None:
        """Change the reported die temperature."""
        self.temperature_c = float(temperature_c)
        self._write_temperature()

    @property
    def dlpf_cutoff_hz(self) -> float:
        """Corner of the internal low-pass selected by DLPF_CFG."""
        return DLPF_TABLE[self._file.regs[REG_DLPF_FS] & 0x07][0]

    @property
    def sample_period_us(self) -> int:
        """Output sample period from DLPF_CFG and SMPLRT_DIV."""
        return self._period_us

    @property
    def register_file(self) -> bytearray:
        """The raw 256-byte register space (for inspection in tests)."""
        return self._file.regs

    def _write_temperature(self) -> None:
        counts = quantise(self.temperature_c - TEMP_OFFSET_C, TEMP_LSB_PER_C, -32768, 32767)
        _BE1.pack_into(self._file.regs, REG_TEMP_OUT_H, max(-32768, min(32767, counts + int(TEMP_OFFSET_LSB))))

    def _configure(self) -> None:
        regs = self._file.regs
        cutoff_hz, internal_hz = DLPF_TABLE[regs[REG_DLPF_FS] & 0x07]
        self._fs_ok = (regs[REG_DLPF_FS] >> 3) & 0x03 == FS_SEL_2000DPS
        self._period_us = max(1, round(1e6 * (regs[REG_SMPLRT_DIV] + 1) / internal_hz))
        self._lpf.set_cutoff(cutoff_hz)
