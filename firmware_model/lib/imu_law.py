"""The IMU's per-frame numeric core: oversampled means, scaling, the 4th-order accel filter.

PX4's pattern, "a pure control law wrapped by a thin module": :func:`imu_step` is what
:meth:`firmware_model.modules.sensors.ImuModule.run_frame` computes from the drivers'
oversampling sums -- ``Itg3200.evaluate`` (C-truncated integer mean, minus the zero,
9DOF signs, times the LSB), ``Adxl345.evaluate`` (mean times scale plus bias),
:class:`firmware_model.lib.filters.AccelFilter` and the RAW_IMU counts -- over one
``float64`` array, so that a compiler (numba, chosen by whoever builds the firmware)
runs it in one call.  The same operations in the same order as the readable code:
equal bit for bit (tests/perf/test_fw_laws.py); the readable code stays the reference.

Sums of int16 counts are exact in a float64 (below 2**53), and the truncated quotient
``floor(|s| / n)`` of two such integers equals C's ``|s| / n`` (the rounding error of
the float quotient is far below the 1/n gap to the next integer).  ``round`` is
half-to-even in Python and in numba alike (checked by a test).
"""
from __future__ import annotations

import math

from firmware_model.lib.filters import CHEBY2_A, CHEBY2_B

# the per-frame inputs G_SUM..A_INT are contiguous (ImuModule writes them in one
# struct.pack_into); the outputs GYRO..ACCEL_RAW are also imu_step's return value
G_SUM = 0          # 3: in: gyro sums per body axis (counts)
G_N = 3            # 1: in: gyro samples summed
A_SUM = 4          # 3: in: accel sums
A_N = 7            # 1: in: accel samples summed
G_INT = 8          # 1: in: gyro integer mean (1.0) or float mean
A_INT = 9          # 1: in: accel integer mean
ZERO = 10          # 3: gyro zero (counts)
SCALE = 13         # 3: accel m/s^2 per LSB (signed)
BIAS = 16          # 3: accel bias m/s^2
SIGN = 19          # 3: gyro 9DOF signs
LSB = 22           # 1: gyro rad/s per LSB
COEF = 23          # 10: CHEBY2_B (5), CHEBY2_A (5)
GYRO = 33          # 3: state/out: gyro rate rad/s (kept when no sample arrived)
ACCEL = 36         # 3: state/out: accel m/s^2 (kept when no sample arrived)
FILTERED = 39      # 3: out: filtered accel
GYRO_RAW = 42      # 3: out: RAW_IMU gyro counts
ACCEL_RAW = 45     # 3: out: RAW_IMU accel counts
TAPS = 48          # 24: per axis x1..x4, y1..y4
LEN = 72
#: struct formats of the inputs (G_SUM..A_INT) and the constants (ZERO..BIAS)
INPUTS_FORMAT = f"@{A_INT + 1 - G_SUM}d"
CONSTS_FORMAT = f"@{BIAS + 3 - ZERO}d"


def imu_step(b):
    """One ``evaluateGyroRate`` + ``evaluateMetersPerSec`` + accel filter + RAW_IMU counts.

    The outputs stay in the buffer (GYRO..ACCEL_RAW) and are returned as the sample's tuples:
    ``(gyro_rad_s, accel_m_s2, accel_filtered_m_s2, gyro_raw, accel_raw)``, counts as ints."""
    n = b[G_N]
    if n > 0.0:
        for i in range(3):
            s = b[G_SUM + i]
            if b[G_INT] != 0.0:
                # Python's int arithmetic has no -0: 0.0 - q and the + 0.0 keep +0.0 where
                # ``float(SIGN * (mean - zero))`` of the integers is +0.0
                q = math.floor(abs(s) / n)
                mean = q if s >= 0.0 else 0.0 - q
                b[GYRO + i] = (b[SIGN + i] * (mean - b[ZERO + i]) + 0.0) * b[LSB]
            else:
                b[GYRO + i] = b[SIGN + i] * (s / n - b[ZERO + i]) * b[LSB]
    n = b[A_N]
    if n > 0.0:
        for i in range(3):
            s = b[A_SUM + i]
            if b[A_INT] != 0.0:
                q = math.floor(abs(s) / n)
                mean = q if s >= 0.0 else 0.0 - q
            else:
                mean = s / n
            b[ACCEL + i] = mean * b[SCALE + i] + b[BIAS + i]
    b0, b1, b2, b3, b4 = b[COEF], b[COEF + 1], b[COEF + 2], b[COEF + 3], b[COEF + 4]
    a1, a2, a3, a4 = b[COEF + 6], b[COEF + 7], b[COEF + 8], b[COEF + 9]
    for i in range(3):
        t = TAPS + 8 * i
        x = b[ACCEL + i]
        y = (b0 * x + b1 * b[t] + b2 * b[t + 1] + b3 * b[t + 2] + b4 * b[t + 3]
             - a1 * b[t + 4] - a2 * b[t + 5] - a3 * b[t + 6] - a4 * b[t + 7])
        b[t + 3], b[t + 2], b[t + 1], b[t] = b[t + 2], b[t + 1], b[t], x
        b[t + 7], b[t + 6], b[t + 5], b[t + 4] = b[t + 6], b[t + 5], b[t + 4], y
        b[FILTERED + i] = y
    for i in range(3):
        v = b[GYRO + i] / b[LSB] * b[SIGN + i]
        w = (b[ACCEL + i] - b[BIAS + i]) / b[SCALE + i]
        if not (math.isfinite(v) and math.isfinite(w)):
            raise ValueError("cannot convert a non-finite IMU value to RAW_IMU counts")
        b[GYRO_RAW + i] = float(round(v)) + b[ZERO + i]
        b[ACCEL_RAW + i] = float(round(w))
    # the sample's five vectors as the message holds them (a compiler boxes them in one go:
    # no unpack, no tuple building, no int() per count in the module); the counts are exact
    # integers below 2**53, so int() of the float is the integer the readable code computes
    # (float() is a no-op compiled and gives Python floats, not numpy scalars, run as Python)
    return ((float(b[GYRO]), float(b[GYRO + 1]), float(b[GYRO + 2])),
            (float(b[ACCEL]), float(b[ACCEL + 1]), float(b[ACCEL + 2])),
            (float(b[FILTERED]), float(b[FILTERED + 1]), float(b[FILTERED + 2])),
            (int(b[GYRO_RAW]), int(b[GYRO_RAW + 1]), int(b[GYRO_RAW + 2])),
            (int(b[ACCEL_RAW]), int(b[ACCEL_RAW + 1]), int(b[ACCEL_RAW + 2])))


def coefficients() -> tuple[float, ...]:
    """The filter's ten coefficients in :data:`COEF` order."""
    return CHEBY2_B + CHEBY2_A
