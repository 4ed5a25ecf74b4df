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
numba without fastmath) and libm's ``atan2``/``asin``.  The heading vector
(``math.hypot``, which CPython computes itself) stays in Python with the caller.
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
HDG = 27          # 2: in: (hdgX, hdgY)
HAS_HDG = 29      # 1: in: 1.0 when HDG holds a heading, 0.0 without a magnetometer
STEP = 30         # 1: in: 1.0 update then outputs, 0.0 outputs only (after a reset)
EULER = 31        # 3: out: roll, pitch, yaw, rad
Q = 34            # 4: out: q_ned_frd (w, x, y, z), w >= 0
Q_NORM = 38       # 1: out: the norm quat.normalize saw (not > 0 or not finite: no quaternion)
LEN = 39
#: struct formats of the per-step inputs (GYRO..STEP) and the outputs (EULER..Q_NORM)
INPUTS_FORMAT = f"@{STEP + 1 - GYRO}d"
OUTPUTS_FORMAT = f"@{Q_NORM + 1 - EULER}d"
_pack_inputs = struct.Struct(INPUTS_FORMAT).pack_into
_unpack_outputs = struct.Struct(OUTPUTS_FORMAT).unpack_from


def dcm_step(b):
    """One ``calculateKinematics`` (when ``b[STEP]``), then the Euler angles and quaternion."""
    if b[STEP] != 0.0:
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
        if b[HAS_HDG] == 0.0:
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
    if not (n > 0.0 and math.isfinite(n)):
        b[Q], b[Q + 1], b[Q + 2], b[Q + 3] = qw, qx, qy, qz     # q_ned_frd raises on reading
        return
    inv = 1.0 / n
    qw, qx, qy, qz = qw * inv, qx * inv, qy * inv, qz * inv
    if qw >= 0.0:
        b[Q], b[Q + 1], b[Q + 2], b[Q + 3] = qw, qx, qy, qz
    else:
        b[Q], b[Q + 1], b[Q + 2], b[Q + 3] = -qw, -qx, -qy, -qz


_IN_AT, _OUT_AT = 8 * GYRO, 8 * EULER


class DcmLaw:
    """:class:`~firmware_model.lib.dcm.DcmEstimator`'s interface over :func:`dcm_step`.

    ``step`` is ``dcm_step`` itself (the Python law) or its compiled twin; the matrix,
    corrections and outputs live in one buffer, read back as Python floats.
    """

    __slots__ = ("_b", "_m", "_step", "_gains")

    def __init__(self, gains: DcmGains = DcmGains(), one_g_m_s2: float = ONE_G_M_S2,
                 heading_xy: tuple[float, float] | None = None, step=dcm_step) -> None:
        self._b = np.zeros(LEN)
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
            m[HAS_HDG] = 0.0
        else:
            m[HAS_HDG] = 1.0
            m[HDG], m[HDG + 1] = heading_xy
        m[STEP] = 1.0
        self._step(self._b)

    def step(self, gyro_rad_s, accel_m_s2, dt_s: float,
             heading_xy: tuple[float, float] | None = None):
        """:meth:`update`, then the outputs at once: ``(q_ned_frd, euler_rad)`` as the two
        properties read them (the inputs in one ``pack_into``, the outputs in one ``unpack_from``)."""
        b = self._b
        gx, gy, gz = gyro_rad_s
        ax, ay, az = accel_m_s2
        if heading_xy is None:
            _pack_inputs(b, _IN_AT, gx, gy, gz, ax, ay, az, dt_s, 0.0, 0.0, 0.0, 1.0)
        else:
            hx, hy = heading_xy
            _pack_inputs(b, _IN_AT, gx, gy, gz, ax, ay, az, dt_s, hx, hy, 1.0, 1.0)
        self._step(b)
        o = _unpack_outputs(b, _OUT_AT)
        q, n = (o[3], o[4], o[5], o[6]), o[7]
        if not (n > 0.0 and math.isfinite(n)):          # as quat.normalize, when read
            raise ValueError(f"quat.normalize: cannot normalise {q!r} (norm {n})")
        return q, (o[0], o[1], o[2])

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
