"""IMU and magnetometer acquisition: AeroQuad's measureCriticalSensors and friends.

``spin()`` runs on every pass of the main loop between frames (AeroQuad
oversamples the I2C IMU: one gyro and one accel burst per pass, summed);
``run_frame()`` is the 100 Hz ``evaluateGyroRate`` / ``evaluateMetersPerSec``
plus the 4th-order accel filter; ``run_mag()`` is the 10 Hz magnetometer read.
Calibration is non-blocking (the board blocks in ``while(!calibrateGyro())``;
a lockstep firmware cannot): until the gyro zero is known the IMU publishes
nothing and the commander refuses to arm.
"""
from __future__ import annotations

import struct

from firmware_model.bus import Topic
from firmware_model.drivers.adxl345 import Adxl345
from firmware_model.drivers.calibration import AccelCalibration, GyroCalibration
from firmware_model.drivers.hmc5883l import Hmc5883l
from firmware_model.drivers.itg3200 import RAD_S_PER_LSB as GYRO_LSB
from firmware_model.drivers.itg3200 import SIGN as GYRO_SIGN
from firmware_model.drivers.itg3200 import Itg3200
import numpy as np

from firmware_model.hal import Hal
from firmware_model.lib import imu_law as IL
from firmware_model.lib.filters import ACCEL_Z_SEED_M_S2, AccelFilter
from firmware_model.lib.law_compiler import compiled
from firmware_model.messages import ImuSample, MagSample, new_imu_sample, new_mag_sample
from firmware_model.params import ParamRegistry

# the IMU law's inputs and constants, each one struct call on its buffer (for run_frame)
_IL_PACK_INPUTS = struct.Struct(IL.INPUTS_FORMAT).pack_into
_IL_PACK_CONSTS = struct.Struct(IL.CONSTS_FORMAT).pack_into
_IL_IN_AT, _IL_CONSTS_AT = 8 * IL.G_SUM, 8 * IL.ZERO

#: consecutive failed transactions after which a device counts as dead
DEAD_AFTER_FAILURES = 10


class _LawFilter:
    """:class:`AccelFilter`'s ``reset`` on the taps in the IMU law's buffer."""

    __slots__ = ("_m",)

    def __init__(self, m: memoryview) -> None:
        self._m = m
        self.reset()

    def reset(self, initial_m_s2=(0.0, 0.0, ACCEL_Z_SEED_M_S2)) -> None:
        for i in range(3):
            for k in range(8):
                self._m[IL.TAPS + 8 * i + k] = initial_m_s2[i]


class ImuModule:
    """Gyro + accelerometer over I2C, oversampled, calibrated, filtered.

    ``compile``: the builder's hook (``firmware_model.lib.law_compiler``); None evaluates with
    the drivers' ``evaluate`` and :class:`AccelFilter` (the reference), a hook with
    :func:`~firmware_model.lib.imu_law.imu_step` compiled.
    """

    def __init__(self, hal: Hal, params: ParamRegistry, topic: Topic[ImuSample], compile=None,
                 buffer=None) -> None:
        # buffer: the law's float64 buffer when the composition root holds it (a view of the
        # fast loop's chain buffer, firmware_model/lib/chain_law.py); None: its own
        self._hal = hal
        #: the HAL's clock, bound once (the HAL hands its clock in at construction)
        self._now_us = hal.clock.now_us
        self._params = params
        self._topic = topic
        self.gyro = Itg3200(hal.i2c)
        self.accel = Adxl345(hal.i2c)
        #: (gyro, accel) handles of the bus engine's periodic bursts (None: the passes read)
        self._engine = None
        self._gyro_cal: GyroCalibration | None = GyroCalibration()
        self._accel_cal: AccelCalibration | None = None
        self._law = None if compile is None else compiled(IL.imu_step, compile)
        if self._law is None:
            self._filter = AccelFilter()
        else:
            self._b = np.zeros(IL.LEN) if buffer is None else buffer
            self._m = memoryview(self._b)
            self._m[IL.COEF:IL.COEF + 10] = np.array(IL.coefficients())
            self._m[IL.SIGN:IL.SIGN + 3] = np.array(GYRO_SIGN, dtype=float)
            self._m[IL.LSB] = GYRO_LSB
            self._filter = _LawFilter(self._m)
            #: the gyro zero, accel scale and accel bias tuples last packed (the drivers replace
            #: them whole, so an identity check finds every change; None: never packed)
            self._c_zero = self._c_scale = self._c_bias = None
        self._bias_version = -1
        self._gyro_zero_known = False
        self.present = False

    def boot(self) -> None:
        g = self.gyro.initialize()
        a = self.accel.initialize()
        self.present = g and a
        self._load_bias()
        # ArduPilot's backends register their periodic read with the bus; the engine may then
        # run it at each pass and the pass consumes the accumulation (see spin)
        hg, ha = self.gyro.register_periodic(), self.accel.register_periodic()
        self._engine = None if hg is None or ha is None else (hg, ha)
        self._sync_engine()

    def _sync_engine(self) -> None:
        """The periodic bursts are the engine's only while neither chip is calibrating (a
        calibration reads raw samples itself, pass by pass)."""
        if self._engine is not None:
            active = self._gyro_cal is None and self._accel_cal is None
            for h in self._engine:
                h.active = active

    def _load_bias(self) -> None:
        p = self._params
        self.accel.bias_m_s2 = (p.get("ACC_BIAS_X"), p.get("ACC_BIAS_Y"), p.get("ACC_BIAS_Z"))
        self._bias_version = p.version

    @property
    def gyro_cal(self) -> GyroCalibration | None:
        """The gyro calibration running (None: the zero is known or was never asked)."""
        return self._gyro_cal

    @gyro_cal.setter
    def gyro_cal(self, cal: GyroCalibration | None) -> None:
        self._gyro_cal = cal
        self._sync_engine()

    @property
    def accel_cal(self) -> AccelCalibration | None:
        """The accelerometer calibration running, or None."""
        return self._accel_cal

    @accel_cal.setter
    def accel_cal(self, cal: AccelCalibration | None) -> None:
        self._accel_cal = cal
        self._sync_engine()

    @property
    def calibrating(self) -> bool:
        return self._gyro_cal is not None or self._accel_cal is not None

    @property
    def gyro_calibrated(self) -> bool:
        return self._gyro_zero_known

    def healthy(self) -> tuple[bool, bool]:
        """(gyro alive, accel alive): fewer than DEAD_AFTER_FAILURES failures in a row."""
        return (self.gyro.detected and self.gyro.consecutive_failures < DEAD_AFTER_FAILURES,
                self.accel.detected and self.accel.consecutive_failures < DEAD_AFTER_FAILURES)

    def start_calibration(self, gyro: bool, accel: bool) -> None:
        """The calibrate gesture / MAV_CMD_PREFLIGHT_CALIBRATION (vehicle at rest)."""
        if gyro:
            self.gyro_cal = GyroCalibration()
        if accel:
            self.accel_cal = AccelCalibration(self.accel.scale_m_s2_per_lsb)

    def spin(self) -> None:
        """One pass of the main loop: one burst per chip (or a calibration sample).  When the bus
        engine ran the periodic bursts at the passes since the last spin, this spin takes their
        results instead (the same sums, count and health as a read per pass)."""
        e = self._engine
        if e is not None:
            g, a = self.gyro, self.accel
            if g.served or a.served:         # the engine delivered the passes' bursts (add_passes)
                g.served = a.served = False
                return
            rg = e[0].take()
            ra = e[1].take()
            if rg or ra:
                self.gyro.add_samples(rg)
                self.accel.add_samples(ra)
                return
        if self._gyro_cal is None:
            self.gyro.measure()
        else:
            self._gyro_cal_sample()
        if self._accel_cal is None:
            self.accel.measure()
        else:
            self._accel_cal_sample()

    def _gyro_cal_sample(self) -> None:
        """A gyro calibration sample (the zero is known once it completes)."""
        raw = self.gyro.read_raw()
        if raw is not None:
            if self._gyro_cal.feed(raw, self._hal.clock.now_us()):
                self.gyro.zero = self._gyro_cal.result
                self.gyro_cal = None
                self._gyro_zero_known = True

    def _accel_cal_sample(self) -> None:
        """An accelerometer calibration sample (the bias stored once it completes)."""
        raw = self.accel.read_raw()
        if raw is not None:
            if self._accel_cal.feed(raw, self._hal.clock.now_us()):
                bx, by, bz = self._accel_cal.result.bias_m_s2
                for name, v in (("ACC_BIAS_X", bx), ("ACC_BIAS_Y", by), ("ACC_BIAS_Z", bz)):
                    self._params.set(name, v)
                self._load_bias()
                self._filter.reset()
                self.accel_cal = None

    def run_frame(self) -> None:
        """100 Hz: evaluate the sums, filter, publish (not while the gyro is uncalibrated).

        With the law: the sums in (one ``pack_into``), the sample's tuples out (the law's
        return value), the sums reset; otherwise :meth:`_run_reference`."""
        if self._params.version != self._bias_version:
            self._load_bias()
        if self._gyro_cal is not None or self._accel_cal is not None:
            return
        law = self._law
        if law is None:
            self._run_reference()
            return
        g, a, b = self.gyro, self.accel, self._b
        zero, scale, bias = g.zero, a.scale_m_s2_per_lsb, a.bias_m_s2
        if zero is not self._c_zero or scale is not self._c_scale or bias is not self._c_bias:
            self._c_zero, self._c_scale, self._c_bias = zero, scale, bias
            (z0, z1, z2), (k0, k1, k2), (b0, b1, b2) = zero, scale, bias
            _IL_PACK_CONSTS(b, _IL_CONSTS_AT, z0, z1, z2, k0, k1, k2, b0, b1, b2)
        gs, as_ = g._sum, a._sum
        _IL_PACK_INPUTS(b, _IL_IN_AT, gs[0], gs[1], gs[2], g._count, as_[0], as_[1], as_[2], a._count,
                        g.integer_mean, a.integer_mean)
        gs[0] = gs[1] = gs[2] = 0
        g._count = 0
        as_[0] = as_[1] = as_[2] = 0
        a._count = 0
        gyro, accel, filtered, gyro_raw, accel_raw = law(b)
        g.rate_rad_s = gyro
        a.accel_m_s2 = accel
        now = self._now_us()
        self._topic.publish(new_imu_sample(now, gyro, accel, filtered, gyro_raw, accel_raw), now)

    def _run_reference(self) -> None:
        """The readable evaluation: the drivers' ``evaluate``, :class:`AccelFilter`, RAW_IMU."""
        gyro = self.gyro.evaluate()
        accel = self.accel.evaluate()
        filtered = self._filter.step(accel)
        now = self._hal.clock.now_us()
        # RAW_IMU carries the frame's mean counts in body-axis order
        z, gs = self.gyro.zero, GYRO_SIGN
        gyro_raw = tuple(int(round(gyro[i] / GYRO_LSB * gs[i])) + z[i] for i in range(3))
        k, b = self.accel.scale_m_s2_per_lsb, self.accel.bias_m_s2
        accel_raw = tuple(int(round((accel[i] - b[i]) / k[i])) for i in range(3))
        self._topic.publish(ImuSample(now, gyro, accel, filtered, gyro_raw, accel_raw))


class MagModule:
    """HMC5883L single-shot reads at 10 Hz (AeroQuad 10 Hz task 1)."""

    def __init__(self, hal: Hal, params: ParamRegistry, topic: Topic[MagSample]) -> None:
        self._hal = hal
        self._params = params
        self._topic = topic
        self.mag = Hmc5883l(hal.i2c)
        self._now_us = hal.clock.now_us      # the HAL's clock, bound once
        self.present = False
        self._bias_version = -1

    def boot(self) -> None:
        self.present = self.mag.initialize()

    def healthy(self) -> bool:
        return self.mag.detected and self.mag.consecutive_failures < DEAD_AFTER_FAILURES

    def run(self) -> None:
        p, mag = self._params, self.mag
        if p.version != self._bias_version:      # the bias, once per parameter version
            self._bias_version = p.version
            mag.bias_counts = (p.get("MAG_BIAS_X"), p.get("MAG_BIAS_Y"), p.get("MAG_BIAS_Z"))
        if mag.measure():
            self._topic.publish(new_mag_sample(self._now_us(), mag.field_gauss, mag.raw_body))
