"""The SparkFun 9DOF Sensor Stick on a simulated I2C bus: three chips, one mounting.

The simulation calls :meth:`SparkfunImuBoard.update` with body-FRD truth every
plant step; the board rotates it into each chip's axes (:mod:`fcsim.sensors.mount`)
and hands it to the chips, which the firmware then reads over the bus.
"""
from __future__ import annotations

import numpy as np

from fcsim.config import VehicleConfig
from fcsim.sensors.adxl345 import Adxl345Chip
from fcsim.sensors.hmc5883l import Hmc5883lChip
from fcsim.sensors.i2c_bus import SimI2cBus
from fcsim.sensors.itg3200 import Itg3200Chip
from fcsim.sensors.mount import SPARKFUN_9DOF_MOUNTS, AxisMount
from fcsim.sensors.sim_epoch import SENSOR_EPOCH


class SparkfunImuBoard:
    """ADXL345 @0x53, ITG-3200 @0x68 and HMC5883L @0x1E attached to ``bus``.

    Parameters
    ----------
    bus : SimI2cBus
        The bus the firmware's drivers talk to.
    cfg : VehicleConfig
        Noise sigmas from ``cfg.sensors`` (accel m/s², gyro rad/s, mag gauss).
    rng : numpy.random.Generator
        Parent generator; one child per chip is spawned from it (accel, gyro,
        mag in that order), so each chip's noise is reproducible on its own.
    temperature_c : float
        ITG-3200 die temperature reported in TEMP_OUT.
    """

    def __init__(self, bus: SimI2cBus, cfg: VehicleConfig, rng: np.random.Generator,
                 temperature_c: float = 25.0,
                 mounts: dict[str, AxisMount] | None = None) -> None:
        rng_accel, rng_gyro, rng_mag = rng.spawn(3)
        s = cfg.sensors
        self.accel = Adxl345Chip(rng_accel, s.accel.noise_m_s2)
        self.gyro = Itg3200Chip(rng_gyro, s.gyro.noise_rad_s, temperature_c=temperature_c)
        self.mag = Hmc5883lChip(rng_mag, s.mag.noise_gauss)
        for chip in (self.accel, self.gyro, self.mag):
            bus.attach(chip)
        self.bus = bus
        m = mounts or SPARKFUN_9DOF_MOUNTS
        self.mounts = m
        self._a = _flat(m["adxl345"])
        self._g = _flat(m["itg3200"])
        self._m = _flat(m["hmc5883l"])
        self._reference = False
        # the fast path's per-pass calls, bound once (three attribute lookups per pass fewer)
        self._sample = (self.accel.sample, self.gyro.sample, self.mag.sample)

    def update(self, t_us: int, specific_force_frd_m_s2, rate_frd_rad_s, mag_frd_gauss) -> None:
        """Present body-FRD truth to the chips at sim time ``t_us``.

        Parameters
        ----------
        t_us : int
            Simulation time, µs.
        specific_force_frd_m_s2 : sequence of 3 float
            Specific force (acceleration minus gravity) in body FRD, m/s²;
            (0, 0, −9.81) for a level vehicle at rest.
        rate_frd_rad_s : sequence of 3 float
            Body angular rate, FRD, rad/s.
        mag_frd_gauss : sequence of 3 float
            Earth field in body FRD, gauss.
        """
        f, w, b = specific_force_frd_m_s2, rate_frd_rad_s, mag_frd_gauss
        if self._reference:
            a0, s0, a1, s1, a2, s2 = self._a
            self.accel.set_input((s0 * f[a0], s1 * f[a1], s2 * f[a2]), t_us)
            a0, s0, a1, s1, a2, s2 = self._g
            self.gyro.set_input((s0 * w[a0], s1 * w[a1], s2 * w[a2]), t_us)
        else:   # the fused per-chip calls: same arithmetic, no tuples, one call per chip
            accel, gyro, mag = self._sample
            a0, s0, a1, s1, a2, s2 = self._a
            accel(s0 * f[a0], s1 * f[a1], s2 * f[a2], t_us)
            a0, s0, a1, s1, a2, s2 = self._g
            gyro(s0 * w[a0], s1 * w[a1], s2 * w[a2], t_us)
            a0, s0, a1, s1, a2, s2 = self._m
            mag(s0 * b[a0], s1 * b[a1], s2 * b[a2], t_us)
            return
        a0, s0, a1, s1, a2, s2 = self._m
        self.mag.set_input((s0 * b[a0], s1 * b[a1], s2 * b[a2]), t_us)


    @property
    def reference(self) -> bool:
        """True: the readable paths -- the chips' per-stage ``set_input`` (low-pass, noise,
        quantise as separate calls) and every burst read through ``RegisterFile.read``;
        False (default): the fused ``sample`` and the cached burst slices.  Identical bytes
        (tests/perf/test_chip_fast_path.py)."""
        return self._reference

    @reference.setter
    def reference(self, value: bool) -> None:
        self._reference = bool(value)
        SENSOR_EPOCH.bump()
        for chip in (self.accel, self.gyro):
            chip.cached_reads = not value
            chip._fast.clear()


def _flat(mount: AxisMount) -> tuple[int, float, int, float, int, float]:
    (a0, s0), (a1, s1), (a2, s2) = mount.inverse_table()
    return a0, float(s0), a1, float(s1), a2, float(s2)
