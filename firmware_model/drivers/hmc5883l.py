"""HMC5883L magnetometer driver as AeroQuad v3.2 drives it on the SparkFun 9DOF stick.

Sources: ``Libraries/AQ_Compass/Magnetometer_HMC58xx.h`` (``SPARKFUN_9DOF_5883L``) of
AeroQuad v3.2; the Honeywell HMC5883L datasheet for the registers.

* Detection: CONFIG_A (0x00) reads 0x10 (its reset value).
* Init: CONFIG_B 0x01 ← 0x20 (±1.3 Ga, 1090 LSB/Ga), MODE 0x02 ← 0x01
  (single shot).
* :meth:`Hmc5883l.measure` (10 Hz task): 6 big-endian bytes from 0x03, the
  registers being X, Z, Y = r0, r1, r2; SparkFun 9DOF signs x = −r0, z = −r1,
  y = +r2; then MODE ← 0x01 re-triggers the next single shot.
* Units as in AeroQuad: raw counts **plus** ``magBias`` (body axes), no scale;
  :attr:`Hmc5883l.field_gauss` divides by the gain as a convenience.
"""
from __future__ import annotations

import struct

from firmware_model.drivers.i2c_device import I2cDeviceDriver
from firmware_model.hal import I2cBus

ADDRESS = 0x1E
REG_CONFIG_A, REG_CONFIG_B, REG_MODE, REG_DATA = 0x00, 0x01, 0x02, 0x03
CONFIG_A_RESET = 0x10
CONFIG_B_GAIN = 0x20
MODE_SINGLE = 0x01
GAIN_LSB_PER_GAUSS = 1090.0  # CONFIG_B 0x20 on the 5883L (1300 on the 5843)
#: body axis i ← register REG_INDEX[i] of (X, Z, Y), times SIGN[i] (SparkFun 9DOF)
REG_INDEX = (0, 2, 1)
SIGN = (-1, 1, -1)
_BE3 = struct.Struct(">hhh")
_S0, _S1, _S2 = SIGN          # unpacked for measure()
_I0, _I1, _I2 = REG_INDEX
_TRIGGER = bytes((MODE_SINGLE,))   # the re-trigger's one data byte (immutable: built once)


class Hmc5883l(I2cDeviceDriver):
    """AeroQuad's HMC5883L driver over a :class:`firmware_model.hal.I2cBus`.

    Parameters
    ----------
    bus : I2cBus
        The board's I2C master.
    bias_counts : tuple of 3 float
        ``magBias`` per body axis, counts (from the Configurator / EEPROM).
    """

    def __init__(self, bus: I2cBus, address: int = ADDRESS,
                 bias_counts: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        super().__init__(bus, address)
        self.bias_counts = tuple(float(v) for v in bias_counts)
        self.gain_lsb_per_gauss = GAIN_LSB_PER_GAUSS
        #: last raw reading in body axes (signs applied, no bias), counts
        self.raw_body: tuple[int, int, int] = (0, 0, 0)
        #: raw_body + bias_counts: what AeroQuad calls ``measuredMag``
        self.mag_counts: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.overflow = False

    def initialize(self) -> bool:
        """Detect (CONFIG_A == 0x10), set the gain, trigger the first single shot."""
        return self._detect_and_init(REG_CONFIG_A, lambda b: b == CONFIG_A_RESET,
                                     ((REG_CONFIG_B, CONFIG_B_GAIN), (REG_MODE, MODE_SINGLE)))

    def measure(self) -> bool:
        """Read the last single shot into body axes, then re-trigger (``measureMagnetometer``).

        The re-trigger is attempted even when the read failed, so a device that
        comes back starts converting again.
        """
        bus, address = self.bus, self.address
        data = bus.read(address, REG_DATA, 6)
        ok = data is not None and len(data) == 6
        if ok:
            r = _BE3.unpack(data)
            self.overflow = -4096 in r
            x, y, z = _S0 * r[_I0], _S1 * r[_I1], _S2 * r[_I2]
            self.raw_body = (x, y, z)
            b0, b1, b2 = self.bias_counts
            self.mag_counts = (x + b0, y + b1, z + b2)
        trig = bus.write(address, REG_MODE, _TRIGGER)
        return self._record(ok and trig)

    @property
    def field_gauss(self) -> tuple[float, float, float]:
        """:attr:`mag_counts` divided by the gain, gauss (body FRD)."""
        k = self.gain_lsb_per_gauss
        m = self.mag_counts
        return (m[0] / k, m[1] / k, m[2] / k)
