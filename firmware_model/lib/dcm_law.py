"""The DCM estimator's per-frame numeric core as one pure function over a flat buffer.

PX4's pattern, "a pure control law wrapped by a thin module": :func:`dcm_step` is
:class:`firmware_model.lib.dcm.DcmEstimator`'s ``update`` (propagation, row
normalisation, drift correction), its ``euler_rad`` and its ``q_ned_frd``
(``quat.from_matrix``) written over one ``float64`` array, so that a compiler
(numba, chosen by whoever builds the firmware) can run a whole frame in one call.
The same products in the same order as the readable class: the two are equal bit
for bit (tests/perf/test_fw_laws.py).  :class:`DcmLaw` is the thin shell with the
readable class's interface; the readable class stays the reference.

Uses only ``+ - * /``, ``sqrt``, ``abs``, comparisons (IEEE-exact in Python and in
numba without fastmath) and libm's ``atan2``/``asin``/``cos``/``sin``.  With a
magnetometer field in (``HAS_HDG`` = 2) the step first computes
:func:`firmware_model.lib.dcm.heading_vector` at the last step's roll and pitch, with
CPython's own two-argument ``math.hypot`` written out (``Modules/mathmodule.c``,
``vector_norm``: exact scaling by a power of two, Dekker's exact squares, a
compensated sum and one Newton correction), so the heading is the readable
function's to the bit (tests/firmware/test_dcm_law.py).
"""
from __future__ import annotations

import math
import struct

import numpy as np

from firmware_model.lib.dcm import ONE_G_M_S2, DcmGains

# buffer layout (float64 slots)
R = 0             # 9: body->NED matrix, row-major
WP = 9            # 3: proportional correction omega_p
WI = 12           # 3: integral correction omega_i
GAINS = 15        # 4: kp_roll_pitch, ki_roll_pitch, kp_yaw, ki_yaw
ONE_G = 19        # 1: accelOneG, m/s^2
GYRO = 20         # 3: in: body rates, rad/s
ACCEL = 23        # 3: in: filtered specific force, m/s^2
DT = 26           # 1: in: dt, s
HDG = 27          # 2: in: (hdgX, hdgY) (HAS_HDG 1); out: the heading computed (HAS_HDG 2)
HAS_HDG = 29      # 1: in: 0.0 no heading (no magnetometer), 1.0 HDG holds one, 2.0 from MAG
STEP = 30         # 1: in: 1.0 update then outputs, 0.0 outputs only (after a reset)
MAG = 31          # 3: in: magnetometer field, body FRD, any unit (HAS_HDG 2)
EULER = 34        # 3: out: roll, pitch, yaw, rad
Q = 37            # 4: out: q_ned_frd (w, x, y, z), w >= 0
Q_NORM = 41       # 1: out: the norm quat.normalize saw (not > 0 or not finite: no quaternion)
LEN = 42
#: HAS_HDG values
NO_HDG, HDG_GIVEN, HDG_FROM_MAG = 0.0, 1.0, 2.0
#: struct format of the per-step inputs (GYRO..MAG)
INPUTS_FORMAT = f"@{MAG + 3 - GYRO}d"
_pack_inputs = struct.Struct(INPUTS_FORMAT).pack_into
#: 2**-1022, the smallest normal double (C's DBL_MIN)
_DBL_MIN = 2.2250738585072014e-308
_INF = math.inf


def dcm_step(b):
    """One ``calculateKinematics`` (when ``b[STEP]``), then the Euler angles and quaternion.

    Returns ``(q_ned_frd, euler_rad, norm)``: the outputs as Python tuples (also left in the
    buffer); ``q`` is a quaternion only when ``norm`` is > 0 and finite."""
    if b[STEP] != 0.0:
        if b[HAS_HDG] == HDG_FROM_MAG:
            # heading_vector(MAG, roll, pitch) at the last step's angles
            mx, my, mz = b[MAG], b[MAG + 1], b[MAG + 2]
            roll, pitch = b[EULER], b[EULER + 1]
            cr, sr = math.cos(roll), math.sin(roll)
            cp, sp = math.cos(pitch), math.sin(pitch)
            m_x = mx * cp + my * sr * sp + mz * cr * sp
            m_y = my * cr - mz * sr
            # n = math.hypot(m_x, m_y), CPython's vector_norm for two values
            x0, x1 = abs(m_x), abs(m_y)
            if x0 == _INF or x1 == _INF:
                n = _INF
            elif x0 != x0 or x1 != x1:
                n = math.nan
            else:
                top = x0 if x0 > x1 else x1
                if top == 0.0:
                    n = top
                else:
                    unscale = 1.0
                    e = math.frexp(top)[1]
                    if e < -1023:             # subnormal: scaled up exactly first
                        x0, x1, top, unscale = x0 / _DBL_MIN, x1 / _DBL_MIN, top / _DBL_MIN, _DBL_MIN
                        e = math.frexp(top)[1]
                    scale = math.ldexp(1.0, -e)
                    csum, frac1, frac2 = 1.0, 0.0, 0.0
                    for x in (x0 * scale, x1 * scale):
                        # Dekker's exact square (Veltkamp split)
                        t = x * 134217729.0
                        hi = t - (t - x)
                        lo = x - hi
                        p = hi * hi
                        q = hi * lo + lo * hi
                        z = p + q
                        zz = p - z + q + lo * lo
                        t = csum + z                  # fast two-sum
                        frac2 += csum - t + z
                        csum = t
                        frac1 += zz
                    h = math.sqrt(csum - 1.0 + (frac1 + frac2))
                    t = -h * 134217729.0              # the exact product -h * h
                    hi = t - (t + h)
                    lo = -h - hi
                    t2 = h * 134217729.0
                    hi2 = t2 - (t2 - h)
                    lo2 = h - hi2
                    p = hi * hi2
                    q = hi * lo2 + lo * hi2
                    z = p + q
                    zz = p - z + q + lo * lo2
                    t = csum + z
                    frac2 += csum - t + z
                    csum = t
                    frac1 += zz
                    x = csum - 1.0 + (frac1 + frac2)
                    h += x / (2.0 * h)
                    n = h / scale * unscale
            if n == 0.0:
                b[HDG], b[HDG + 1] = 1.0, 0.0
            else:
                b[HDG], b[HDG + 1] = m_x / n, -m_y / n
        dt = b[DT]
        p = (b[GYRO] - b[WI] - b[WP]) * dt
        q = (b[GYRO + 1] - b[WI + 1] - b[WP + 1]) * dt
        w = (b[GYRO + 2] - b[WI + 2] - b[WP + 2]) * dt
        for row in (0, 3, 6):
            r0, r1, r2 = b[row], b[row + 1], b[row + 2]
            b[row] = r0 + r1 * w - r2 * q
            b[row + 1] = r1 + r2 * p - r0 * w
            b[row + 2] = r2 + r0 * q - r1 * p
        # _normalize_rows
        a0, a1, a2, b0, b1, b2 = b[0], b[1], b[2], b[3], b[4], b[5]
        err = -0.5 * (a0 * b0 + a1 * b1 + a2 * b2)
        x0, x1, x2 = a0 + err * b0, a1 + err * b1, a2 + err * b2
        y0, y1, y2 = b0 + err * a0, b1 + err * a1, b2 + err * a2
        z0, z1, z2 = x1 * y2 - x2 * y1, x2 * y0 - x0 * y2, x0 * y1 - x1 * y0
        s = 0.5 * (3.0 - (x0 * x0 + x1 * x1 + x2 * x2))
        b[0], b[1], b[2] = x0 * s, x1 * s, x2 * s
        s = 0.5 * (3.0 - (y0 * y0 + y1 * y1 + y2 * y2))
        b[3], b[4], b[5] = y0 * s, y1 * s, y2 * s
        s = 0.5 * (3.0 - (z0 * z0 + z1 * z1 + z2 * z2))
        b[6], b[7], b[8] = z0 * s, z1 * s, z2 * s
        # _drift_correction
        ax, ay, az = b[ACCEL], b[ACCEL + 1], b[ACCEL + 2]
        mag = math.sqrt(ax * ax + ay * ay + az * az) / b[ONE_G]
        weight = 1.0 - 2.0 * abs(1.0 - mag)
        weight = 0.0 if weight < 0.0 else (1.0 if weight > 1.0 else weight)
        r6, r7, r8 = b[6], b[7], b[8]
        ex, ey, ez = ay * r8 - az * r7, az * r6 - ax * r8, ax * r7 - ay * r6
        kp, ki = b[GAINS] * weight, b[GAINS + 1] * weight
        b[WP], b[WP + 1], b[WP + 2] = kp * ex, kp * ey, kp * ez
        b[WI] += ki * ex
        b[WI + 1] += ki * ey
        b[WI + 2] += ki * ez
        if b[HAS_HDG] == NO_HDG:
            b[WP + 2] = 0.0
            b[WI + 2] = 0.0
        else:
            err_course = b[0] * b[HDG + 1] - b[3] * b[HDG]
            kpc, kic = b[GAINS + 2] * err_course, b[GAINS + 3] * err_course
            b[WP] += kpc * r6
            b[WP + 1] += kpc * r7
            b[WP + 2] += kpc * r8
            b[WI] += kic * r6
            b[WI + 1] += kic * r7
            b[WI + 2] += kic * r8
    # euler_rad
    s = b[6]
    s = 1.0 if s > 1.0 else (-1.0 if s < -1.0 else s)
    b[EULER] = math.atan2(b[7], b[8])
    b[EULER + 1] = -math.asin(s)
    b[EULER + 2] = math.atan2(b[3], b[0])
    # q_ned_frd: quat.from_matrix (Shepperd), normalize, w >= 0
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7], b[8]
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        qw, qx, qy, qz = 0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        qw, qx, qy, qz = (r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        qw, qx, qy, qz = (r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        qw, qx, qy, qz = (r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    b[Q_NORM] = n
    if n > 0.0 and math.isfinite(n):
        inv = 1.0 / n
        qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv
        if qw < 0.0:
            qw, qx, qy, qz = -qw, -qx, -qy, -qz
    # (else q_ned_frd raises on reading)
    b[Q], b[Q + 1], b[Q + 2], b[Q + 3] = qw, qx, qy, qz
    # float(): Python floats when run as Python (a no-op compiled)
    return ((float(b[Q]), float(b[Q + 1]), float(b[Q + 2]), float(b[Q + 3])),
            (float(b[EULER]), float(b[EULER + 1]), float(b[EULER + 2])), float(n))


_IN_AT = 8 * GYRO


class DcmLaw:
    """:class:`~firmware_model.lib.dcm.DcmEstimator`'s interface over :func:`dcm_step`.

    ``step`` is ``dcm_step`` itself (the Python law) or its compiled twin; the matrix,
    corrections and outputs live in one buffer, read back as Python floats.
    """

    __slots__ = ("_b", "_m", "_step", "_gains")

    def __init__(self, gains: DcmGains = DcmGains(), one_g_m_s2: float = ONE_G_M_S2,
                 heading_xy: tuple[float, float] | None = None, step=dcm_step, buffer=None) -> None:
        # buffer: a float64 buffer of LEN slots to use (a view of a chain's), None: its own
        self._b = np.zeros(LEN) if buffer is None else buffer
        self._m = memoryview(self._b)
        self._step = step
        self.one_g_m_s2 = one_g_m_s2
        self.gains = gains
        self.reset(heading_xy)

    @property
    def one_g_m_s2(self) -> float:
        return self._m[ONE_G]

    @one_g_m_s2.setter
    def one_g_m_s2(self, v: float) -> None:
        self._m[ONE_G] = float(v)

    @property
    def gains(self) -> DcmGains:
        return self._gains

    @gains.setter
    def gains(self, g: DcmGains) -> None:
        self._gains = g
        m = self._m
        m[GAINS], m[GAINS + 1], m[GAINS + 2], m[GAINS + 3] = (
            float(g.kp_roll_pitch), float(g.ki_roll_pitch), float(g.kp_yaw), float(g.ki_yaw))

    def reset(self, heading_xy: tuple[float, float] | None = None) -> None:
        """Level attitude with yaw from ``(hdgX, hdgY)``; corrections zeroed (as the class)."""
        c, s = (1.0, 0.0) if heading_xy is None else heading_xy
        n = math.hypot(c, s)
        c, s = (1.0, 0.0) if n == 0.0 else (c / n, s / n)
        m = self._m
        for i, v in enumerate((c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)):
            m[R + i] = v
        m[STEP] = 0.0
        self._step(self._b)

    def update(self, gyro_rad_s, accel_m_s2, dt_s: float,
               heading_xy: tuple[float, float] | None = None) -> None:
        """One ``calculateKinematics`` step (see ``DcmEstimator.update``)."""
        m = self._m
        m[GYRO], m[GYRO + 1], m[GYRO + 2] = gyro_rad_s
        m[ACCEL], m[ACCEL + 1], m[ACCEL + 2] = accel_m_s2
        m[DT] = dt_s
        if heading_xy is None:
            m[HAS_HDG] = NO_HDG
        else:
            m[HAS_HDG] = HDG_GIVEN
            m[HDG], m[HDG + 1] = heading_xy
        m[STEP] = 1.0
        self._step(self._b)

    def step(self, gyro_rad_s, accel_m_s2, dt_s: float,
             heading_xy: tuple[float, float] | None = None):
        """:meth:`update`, then the outputs at once: ``(q_ned_frd, euler_rad)`` as the two
        properties read them (the inputs in one ``pack_into``, the outputs the law's return value)."""
        b = self._b
        gx, gy, gz = gyro_rad_s
        ax, ay, az = accel_m_s2
        if heading_xy is None:
            _pack_inputs(b, _IN_AT, gx, gy, gz, ax, ay, az, dt_s, 0.0, 0.0, NO_HDG, 1.0, 0.0, 0.0, 0.0)
        else:
            hx, hy = heading_xy
            _pack_inputs(b, _IN_AT, gx, gy, gz, ax, ay, az, dt_s, hx, hy, HDG_GIVEN, 1.0, 0.0, 0.0, 0.0)
        q, euler, n = self._step(b)
        if not 0.0 < n < _INF:                          # as quat.normalize, when read
            raise ValueError(f"quat.normalize: cannot normalise {q!r} (norm {n})")
        return q, euler

    def step_field(self, gyro_rad_s, accel_m_s2, dt_s: float, field=None):
        """:meth:`step` with the heading the law computes from a magnetometer ``field`` (body
        FRD), as ``heading_vector(field, *euler_rad[:2])`` at the last step's roll and pitch;
        ``None``: no heading.  One ``pack_into``, one call."""
        b = self._b
        gx, gy, gz = gyro_rad_s
        ax, ay, az = accel_m_s2
        if field is None:
            _pack_inputs(b, _IN_AT, gx, gy, gz, ax, ay, az, dt_s, 0.0, 0.0, NO_HDG, 1.0, 0.0, 0.0, 0.0)
        else:
            mx, my, mz = field
            _pack_inputs(b, _IN_AT, gx, gy, gz, ax, ay, az, dt_s, 0.0, 0.0, HDG_FROM_MAG, 1.0, mx, my, mz)
        q, euler, n = self._step(b)
        if not 0.0 < n < _INF:                          # as quat.normalize, when read
            raise ValueError(f"quat.normalize: cannot normalise {q!r} (norm {n})")
        return q, euler

    @property
    def R(self):  # noqa: N802 - as DcmEstimator.R
        """Body->NED rotation matrix, row-major 9-tuple."""
        return tuple(self._b[R:R + 9].tolist())

    @property
    def omega_p(self) -> list[float]:
        return self._b[WP:WP + 3].tolist()

    @property
    def omega_i(self) -> list[float]:
        return self._b[WI:WI + 3].tolist()

    @property
    def euler_rad(self):
        """``(roll, pitch, yaw)`` rad, as of the last step or reset."""
        m = self._m
        return (m[EULER], m[EULER + 1], m[EULER + 2])

    @property
    def q_ned_frd(self):
        """The attitude as a unit quaternion (body -> NED), ``w >= 0``."""
        m = self._m
        q = (m[Q], m[Q + 1], m[Q + 2], m[Q + 3])
        n = m[Q_NORM]
        if not (n > 0.0 and math.isfinite(n)):          # as quat.normalize, when read
            raise ValueError(f"quat.normalize: cannot normalise {q!r} (norm {n})")
        return q

    def earth_accel_m_s2(self, accel_m_s2):
        """Kinematic acceleration in NED, ``R·a + (0, 0, oneG)`` (as ``DcmEstimator``)."""
        r = self._m
        ax, ay, az = accel_m_s2
        return (r[0] * ax + r[1] * ay + r[2] * az,
                r[3] * ax + r[4] * ay + r[5] * az,
                r[6] * ax + r[7] * ay + r[8] * az + r[ONE_G])
