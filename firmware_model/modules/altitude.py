"""Altitude estimate from the MaxSonar range finder and the accelerometer.

The thesis asks for "a distance sensor for vertical control" (future work); the
MaxSonar (AeroQuad's sonar builds) is read on an analog pin at 50 Hz, tilt
compensated, and fused with the earth-frame vertical acceleration in a
two-state Kalman filter: x = [height_m, climb_m_s], up positive.  The filter
is written out on scalars (:class:`HeightKalman` over the pure law
``firmware_model/lib/altitude_law.py``: the same equations as filterpy's
``KalmanFilter`` with its Joseph-form update; tests/perf checks they agree to
1e-9) because a filterpy step costs ~70 µs of numpy on 2×2 matrices and this
runs at 50 Hz inside a lockstep that should run 100×+; the law runs as written
(the reference) or compiled by the firmware's hook, one call a run.
Above the sonar's range (4.5 m) the GPS altitude (relative to its first fix)
takes over with its own, larger measurement noise.
"""
from __future__ import annotations

import math
import struct
from typing import Callable

import numpy as np

from firmware_model.bus import Topic
from firmware_model.lib import altitude_law as AL
from firmware_model.lib.law_compiler import compiled
from firmware_model.hal import PIN_RANGEFINDER, Hal
from firmware_model.messages import AltitudeEstimate, AttitudeEstimate, ImuSample, new_altitude_estimate

#: MaxSonar LV analog output: Vcc/512 per inch, on a 3.3 V board
VOLTS_PER_M = (3.3 / 512.0) / 0.0254
RANGE_MAX_M = 4.5
RANGE_NOISE_M = 0.01
GPS_ALT_NOISE_M = 0.7
ACCEL_NOISE_M_S2 = 0.5
_pack_inputs = struct.Struct(AL.INPUTS_FORMAT).pack_into
_INPUTS_OFFSET = AL.PREDICT * 8


def range_from_volts(volts: float) -> float:
    """MaxSonar analog voltage → distance, m."""
    return volts / VOLTS_PER_M


class HeightKalman:
    """Constant-acceleration-input 2-state Kalman filter on plain floats.

    x = [height_m, climb_m_s]; F = [[1, dt], [0, 1]], B = [½dt², dt], H = [1, 0],
    Q = σa²·[[dt⁴/4, dt³/2], [dt³/2, dt²]] (filterpy's ``Q_discrete_white_noise``
    form).  ``update`` uses the Joseph form, as filterpy's ``KalmanFilter.update``.
    The arithmetic is :func:`firmware_model.lib.altitude_law.height_step` over this
    filter's buffer: as written on a list (``compile`` None, the reference) or compiled
    by the builder's hook on a ``float64`` array; the same lines either way.

    Parameters
    ----------
    dt_s : float
        Step, s.
    accel_noise_m_s2 : float
        σa of the acceleration input, m/s².
    compile : callable, optional
        The firmware's compile hook (``Firmware(compile=...)``); None: the law as written.
    """

    __slots__ = ("_b", "_law", "step")

    def __init__(self, dt_s: float, accel_noise_m_s2: float, compile=None) -> None:
        dt = dt_s
        q = accel_noise_m_s2 ** 2
        consts = (dt, 0.5 * dt * dt, dt, q * (dt ** 4 / 4), q * (dt ** 3 / 2), q * (dt ** 3 / 2),
                  q * (dt * dt))
        if compile is None:
            self._b = b = [0.0] * AL.LEN
            self._law = law = AL.height_step
        else:
            self._b = b = np.zeros(AL.LEN)
            self._law = law = compiled(AL.height_step, compile)
        b[AL.DT:AL.Q00 + 4] = consts
        b[AL.P00:AL.P00 + 4] = (1.0, 0.0, 0.0, 1.0)
        self.step = _list_step(b, law) if compile is None else _array_step(b, law)

    def _set(self, predict: float, u: float, update: float, z: float, r: float) -> None:
        b = self._b
        if type(b) is list:
            b[AL.PREDICT:AL.R + 1] = (predict, u, update, z, r)
        else:
            _pack_inputs(b, _INPUTS_OFFSET, predict, u, update, z, r)

    def predict(self, u_m_s2: float) -> None:
        """x ← F·x + B·u, P ← F·P·Fᵀ + Q."""
        self._set(1.0, u_m_s2, 0.0, 0.0, 0.0)
        self._law(self._b)

    def update(self, z_m: float, r_m2: float) -> None:
        """Fuse a height measurement ``z_m`` of variance ``r_m2`` (Joseph form)."""
        self._set(0.0, 0.0, 1.0, z_m, r_m2)
        self._law(self._b)

    #: step(u_m_s2, z_m, r_m2) -> (x0, x1): :meth:`predict`, then :meth:`update` unless
    #: ``z_m`` is None, in one law call (a closure over the buffer and the law, set in __init__)
    step: Callable[[float, float | None, float], tuple[float, float]]

    # the state, read from the buffer as Python floats
    x0 = property(lambda self: float(self._b[AL.X0]))
    x1 = property(lambda self: float(self._b[AL.X1]))
    p00 = property(lambda self: float(self._b[AL.P00]))
    p01 = property(lambda self: float(self._b[AL.P00 + 1]))
    p10 = property(lambda self: float(self._b[AL.P00 + 2]))
    p11 = property(lambda self: float(self._b[AL.P00 + 3]))


def _list_step(b: list, law: Callable):
    """HeightKalman.step for the reference filter's list buffer."""
    def step(u_m_s2: float, z_m: float | None, r_m2: float) -> tuple[float, float]:
        if z_m is None:
            b[AL.PREDICT:AL.R + 1] = (1.0, u_m_s2, 0.0, 0.0, 0.0)
        else:
            b[AL.PREDICT:AL.R + 1] = (1.0, u_m_s2, 1.0, z_m, r_m2)
        return law(b)
    return step


def _array_step(b, law: Callable):
    """HeightKalman.step for the compiled filter's float64 buffer (the inputs in one pack)."""
    def step(u_m_s2: float, z_m: float | None, r_m2: float) -> tuple[float, float]:
        if z_m is None:
            _pack_inputs(b, _INPUTS_OFFSET, 1.0, u_m_s2, 0.0, 0.0, 0.0)
        else:
            _pack_inputs(b, _INPUTS_OFFSET, 1.0, u_m_s2, 1.0, z_m, r_m2)
        return law(b)
    return step


class AltitudeModule:
    def __init__(self, hal: Hal, imu: Topic[ImuSample], attitude: Topic[AttitudeEstimate],
                 out: Topic[AltitudeEstimate], rate_hz: int = 50, compile=None) -> None:
        self._hal = hal
        self._imu = imu
        self._att = attitude
        self._out = out
        self._dt = 1.0 / rate_hz
        self._kf = HeightKalman(self._dt, ACCEL_NOISE_M_S2, compile)
        self.present = False
        self.range_m = 0.0
        self._ground_range_m: float | None = None
        self._gps_ref_m: float | None = None
        self._gps_seen_us = -1
        self._r_range = RANGE_NOISE_M ** 2
        self._r_gps = GPS_ALT_NOISE_M ** 2
        # the HAL's clock, analog input and GPS, bound once (the HAL outlives the module)
        self._now_us = hal.clock.now_us
        self._read_volts = hal.analog.read_volts
        self._gps_latest = hal.gps.latest

    def boot(self) -> None:
        self.present = self._hal.analog.read_volts(PIN_RANGEFINDER) > 0.0

    def run(self) -> None:
        now = self._now_us()
        att = self._att.latest
        imu = self._imu.latest
        up_accel = 0.0
        cos_tilt = 1.0
        if att is not None and imu is not None:
            # the down row of quat.rotate(q, accel) and quat.to_matrix(q)[8], written out
            # (the same operations in the same order: only the terms used are computed)
            w, x, y, z = att.q_ned_frd
            vx, vy, vz = imu.accel_m_s2
            tx = 2.0 * (y * vz - z * vy)
            ty = 2.0 * (z * vx - x * vz)
            tz = 2.0 * (x * vy - y * vx)
            up_accel = -((vz + w * tz + (x * ty - y * tx)) + 9.8065)
            cos_tilt = 1.0 - 2.0 * (x * x + y * y)
        rng = self._read_volts(PIN_RANGEFINDER) / VOLTS_PER_M   # range_from_volts
        self.range_m = rng
        valid = 0.02 < rng < RANGE_MAX_M * 0.98 and cos_tilt > 0.7
        source = "rangefinder" if self.present else "none"
        fix = self._gps_latest()
        if fix is not None and fix.fix_type >= 3 and self._gps_ref_m is None:
            self._gps_ref_m = fix.altitude_msl_m
        z_m = None                           # this run's measurement (none: predict only)
        r = 0.0
        if valid:
            h = rng * cos_tilt
            if self._ground_range_m is None:
                self._ground_range_m = h
            z_m, r = h - self._ground_range_m, self._r_range
        elif fix is not None and self._gps_ref_m is not None and fix.timestamp_us != self._gps_seen_us:
            self._gps_seen_us = fix.timestamp_us
            z_m, r = fix.altitude_msl_m - self._gps_ref_m, self._r_gps
            valid, source = True, "gps"
        elif fix is not None and now - self._gps_seen_us < 500_000:
            valid, source = True, "gps"
        # the filter's predict with this run's acceleration, then the update with its
        # measurement (nothing above reads the filter): one law call for HeightKalman
        kf = self._kf
        if kf.__class__ is HeightKalman:
            height, climb = kf.step(up_accel, z_m, r)
        else:                                # a stand-in filter (predict/update/x0/x1 only)
            kf.predict(up_accel)
            if z_m is not None:
                kf.update(z_m, r)
            height, climb = kf.x0, kf.x1
        # valid is a bool already (a comparison, or True)
        self._out.publish(new_altitude_estimate(now, height, climb, source,
                                                valid and (self.present or source == "gps")
                                                and math.isfinite(height)))
