"""Horizontal position estimate from the GPS (5 Hz) and the IMU, 50 Hz.

The local origin is the first 3-D fix; positions are metres north/east of it
(flat earth, as ArduPilot's ``Location::get_distance_NE``).  Between fixes the
estimate is propagated with the earth-frame acceleration (attitude estimate ×
accelerometer) and corrected at every new fix by a fixed-gain complementary
filter on position and velocity, the shape of ArduPilot's inertial nav before
the EKF (``AP_InertialNav`` third-order filter).  The firmware never sees the
plant: only the HAL GPS, the IMU and the attitude estimate.
"""
from __future__ import annotations

import math

from firmware_model.bus import Topic
from firmware_model.hal import Hal
from firmware_model.messages import AttitudeEstimate, GpsFix, ImuSample, PositionEstimate, new_position_estimate

EARTH_RADIUS_M = 6_371_000.0
K_POS = 0.05          # position correction per fix (GPS noise 0.3 m: a 4 s time constant)
K_VEL = 0.3           # velocity correction per fix
FIX_STALE_US = 1_000_000


def ne_offset_m(lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """North/east of (lat, lon) from (lat0, lon0), m (flat earth)."""
    n = math.radians(lat_deg - lat0_deg) * EARTH_RADIUS_M
    e = math.radians(lon_deg - lon0_deg) * EARTH_RADIUS_M * math.cos(math.radians(lat0_deg))
    return n, e


class PositionModule:
    def __init__(self, hal: Hal, imu: Topic[ImuSample], attitude: Topic[AttitudeEstimate],
                 out: Topic[PositionEstimate], rate_hz: int = 50) -> None:
        self._hal = hal
        self._imu = imu
        self._att = attitude
        self._out = out
        self._dt = 1.0 / rate_hz
        self.origin: GpsFix | None = None
        self._fix_us = -1
        self.n = self.e = self.vn = self.ve = 0.0
        # the HAL's clock and GPS, bound once (the HAL outlives the module)
        self._now_us = hal.clock.now_us
        self._gps_latest = hal.gps.latest

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float] | None:
        o = self.origin
        return None if o is None else ne_offset_m(lat_deg, lon_deg, o.latitude_deg, o.longitude_deg)

    def run(self) -> None:
        now = self._now_us()
        fix = self._gps_latest()
        att, imu = self._att.latest, self._imu.latest
        if self.origin is None:
            if fix is None or fix.fix_type < 3:
                self._out.publish(new_position_estimate(now, 0.0, 0.0, 0.0, 0.0, False))
                return
            self.origin = fix
            self._fix_us = fix.timestamp_us
            self.vn, self.ve = fix.velocity_ned_m_s[0], fix.velocity_ned_m_s[1]
        dt = self._dt
        if att is not None and imu is not None:
            # specific force, NED: the north and east rows of quat.rotate(q, accel) written
            # out (the same operations in the same order)
            w, x, y, z = att.q_ned_frd
            vx, vy, vz = imu.accel_m_s2
            tx = 2.0 * (y * vz - z * vy)
            ty = 2.0 * (z * vx - x * vz)
            tz = 2.0 * (x * vy - y * vx)
            an = vx + w * tx + (y * tz - z * ty)
            ae = vy + w * ty + (z * tx - x * tz)
        else:
            an = ae = 0.0
        vn, ve = self.vn, self.ve
        n = self.n + (vn * dt + 0.5 * an * dt * dt)
        e = self.e + (ve * dt + 0.5 * ae * dt * dt)
        vn += an * dt
        ve += ae * dt
        if fix is not None and fix.fix_type >= 3:
            fix_us = fix.timestamp_us
            if fix_us != self._fix_us:
                self._fix_us = fix_us
                gn, ge = self.to_local(fix.latitude_deg, fix.longitude_deg)
                n += K_POS * (gn - n)
                e += K_POS * (ge - e)
                v = fix.velocity_ned_m_s
                vn += K_VEL * (v[0] - vn)
                ve += K_VEL * (v[1] - ve)
            valid = now - self._fix_us <= FIX_STALE_US and math.isfinite(n + e)
        else:
            valid = False
        self.n, self.e, self.vn, self.ve = n, e, vn, ve
        self._out.publish(new_position_estimate(now, n, e, vn, ve, valid))
