"""Altitude estimate from the MaxSonar range finder and the accelerometer.

The thesis asks for "a distance sensor for vertical control" (future work); the
MaxSonar (AeroQuad's sonar builds) is read on an analog pin at 50 Hz, tilt
compensated, and fused with the earth-frame vertical acceleration in a
two-state Kalman filter: x = [height_m, climb_m_s], up positive.  The filter
is written out in plain floats (:class:`HeightKalman`, the same equations as
filterpy's ``KalmanFilter`` with its Joseph-form update; tests/perf checks
they agree to 1e-9) because a filterpy step costs ~70 µs of numpy on 2×2
matrices and this runs at 50 Hz inside a lockstep that should run 100×+.
Above the sonar's range (4.5 m) the GPS altitude (relative to its first fix)
takes over with its own, larger measurement noise.
"""
from __future__ import annotations

import math

from firmware_model.bus import Topic
from firmware_model.hal import PIN_RANGEFINDER, Hal
from firmware_model.messages import AltitudeEstimate, AttitudeEstimate, ImuSample, new_altitude_estimate

#: MaxSonar LV analog output: Vcc/512 per inch, on a 3.3 V board
VOLTS_PER_M = (3.3 / 512.0) / 0.0254
RANGE_MAX_M = 4.5
RANGE_NOISE_M = 0.01
GPS_ALT_NOISE_M = 0.7
ACCEL_NOISE_M_S2 = 0.5


def range_from_volts(volts: float) -> float:
    """MaxSonar analog voltage → distance, m."""
    return volts / VOLTS_PER_M


class HeightKalman:
    """Constant-acceleration-input 2-state Kalman filter on plain floats.

    x = [height_m, climb_m_s]; F = [[1, dt], [0, 1]], B = [½dt², dt], H = [1, 0],
    Q = σa²·[[dt⁴/4, dt³/2], [dt³/2, dt²]] (filterpy's ``Q_discrete_white_noise``
    form).  ``update`` uses the Joseph form, as filterpy's ``KalmanFilter.update``.

    Parameters
    ----------
    dt_s : float
        Step, s.
    accel_noise_m_s2 : float
        σa of the acceleration input, m/s².
    """

    __slots__ = ("x0", "x1", "p00", "p01", "p10", "p11", "_dt", "_b0", "_b1",
                 "_q00", "_q01", "_q10", "_q11")

    def __init__(self, dt_s: float, accel_noise_m_s2: float) -> None:
        dt = dt_s
        q = accel_noise_m_s2 ** 2
        self._dt, self._b0, self._b1 = dt, 0.5 * dt * dt, dt
        self._q00, self._q01 = q * (dt ** 4 / 4), q * (dt ** 3 / 2)
        self._q10, self._q11 = q * (dt ** 3 / 2), q * (dt * dt)
        self.x0 = self.x1 = 0.0
        self.p00, self.p01, self.p10, self.p11 = 1.0, 0.0, 0.0, 1.0

    def predict(self, u_m_s2: float) -> None:
        """x ← F·x + B·u, P ← F·P·Fᵀ + Q."""
        dt = self._dt
        x1 = self.x1
        self.x0 = self.x0 + dt * x1 + self._b0 * u_m_s2
        self.x1 = x1 + self._b1 * u_m_s2
        p10, p11 = self.p10, self.p11
        f00, f01 = self.p00 + dt * p10, self.p01 + dt * p11
        self.p00 = f00 + dt * f01 + self._q00
        self.p01 = f01 + self._q01
        self.p10 = p10 + dt * p11 + self._q10
        self.p11 = p11 + self._q11

    def update(self, z_m: float, r_m2: float) -> None:
        """Fuse a height measurement ``z_m`` of variance ``r_m2`` (Joseph form)."""
        p00, p01, p10, p11 = self.p00, self.p01, self.p10, self.p11
        y = z_m - self.x0
        si = 1.0 / (p00 + r_m2)
        k0, k1 = p00 * si, p10 * si
        self.x0 += k0 * y
        self.x1 += k1 * y
        a00, a01 = (1.0 - k0) * p00, (1.0 - k0) * p01
        a10, a11 = p10 - k1 * p00, p11 - k1 * p01
        self.p00 = a00 * (1.0 - k0) + k0 * r_m2 * k0
        self.p01 = a01 - a00 * k1 + k0 * r_m2 * k1
        self.p10 = a10 * (1.0 - k0) + k1 * r_m2 * k0
        self.p11 = a11 - a10 * k1 + k1 * r_m2 * k1


class AltitudeModule:
    def __init__(self, hal: Hal, imu: Topic[ImuSample], attitude: Topic[AttitudeEstimate],
                 out: Topic[AltitudeEstimate], rate_hz: int = 50) -> None:
        self._hal = hal
        self._imu = imu
        self._att = attitude
        self._out = out
        self._dt = 1.0 / rate_hz
        self._kf = HeightKalman(self._dt, ACCEL_NOISE_M_S2)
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
        kf = self._kf
        kf.predict(up_accel)
        rng = self._read_volts(PIN_RANGEFINDER) / VOLTS_PER_M   # range_from_volts
        self.range_m = rng
        valid = 0.02 < rng < RANGE_MAX_M * 0.98 and cos_tilt > 0.7
        source = "rangefinder" if self.present else "none"
        fix = self._gps_latest()
        if fix is not None and fix.fix_type >= 3 and self._gps_ref_m is None:
            self._gps_ref_m = fix.altitude_msl_m
        if valid:
            h = rng * cos_tilt
            if self._ground_range_m is None:
                self._ground_range_m = h
            kf.update(h - self._ground_range_m, self._r_range)
        elif fix is not None and self._gps_ref_m is not None and fix.timestamp_us != self._gps_seen_us:
            self._gps_seen_us = fix.timestamp_us
            kf.update(fix.altitude_msl_m - self._gps_ref_m, self._r_gps)
            valid, source = True, "gps"
        elif fix is not None and now - self._gps_seen_us < 500_000:
            valid, source = True, "gps"
        height, climb = kf.x0, kf.x1
        # valid is a bool already (a comparison, or True)
        self._out.publish(new_altitude_estimate(now, height, climb, source,
                                                valid and (self.present or source == "gps")
                                                and math.isfinite(height)))
