"""The height Kalman filter's arithmetic as one pure function over a flat buffer.

PX4's pattern, "a pure control law wrapped by a thin module": :func:`height_step` is the
predict and (optionally) the Joseph-form update of
:class:`firmware_model.modules.altitude.HeightKalman`, which keeps its state in this
buffer and has no arithmetic of its own: the readable filter (a Python list, the law as
written) and the compiled one (a ``float64`` array, the law compiled by the builder's
hook, ``Firmware(compile=...)``) run the same lines.  Uses only ``+ - * /`` and
comparisons, IEEE-exact in Python and in numba without fastmath, so the two are equal
bit for bit (tests/perf/test_slow9_altitude_law.py).

x = [height_m, climb_m_s]; F = [[1, dt], [0, 1]], B = [½dt², dt], H = [1, 0],
Q = σa²·[[dt⁴/4, dt³/2], [dt³/2, dt²]] (filterpy's ``Q_discrete_white_noise`` form).
"""
from __future__ import annotations

# buffer layout (float64 slots)
X0 = 0            # state: height, m (up)
X1 = 1            # state: climb, m/s (up)
P00 = 2           # state: covariance, row-major (4)
DT = 6            # const: step, s
B0 = 7            # const: ½dt²
B1 = 8            # const: dt
Q00 = 9           # const: process noise, row-major (4)
PREDICT = 13      # in: 1.0 predict with U first, 0.0 not
U = 14            # in: up acceleration, m/s²
UPDATE = 15       # in: 1.0 fuse Z of variance R (after the predict), 0.0 not
Z = 16            # in: height measurement, m
R = 17            # in: its variance, m²
LEN = 18
#: struct format of the per-step inputs (PREDICT..R)
INPUTS_FORMAT = f"@{R + 1 - PREDICT}d"


def height_step(b):
    """x ← F·x + B·u, P ← F·P·Fᵀ + Q (when ``b[PREDICT]``), then the Joseph-form update with
    ``z`` of variance ``r`` (when ``b[UPDATE]``); returns ``(height_m, climb_m_s)``."""
    if b[PREDICT] != 0.0:
        u = b[U]
        dt = b[DT]
        x1 = b[X1]
        b[X0] = b[X0] + dt * x1 + b[B0] * u
        b[X1] = x1 + b[B1] * u
        p10, p11 = b[P00 + 2], b[P00 + 3]
        f00, f01 = b[P00] + dt * p10, b[P00 + 1] + dt * p11
        b[P00] = f00 + dt * f01 + b[Q00]
        b[P00 + 1] = f01 + b[Q00 + 1]
        b[P00 + 2] = p10 + dt * p11 + b[Q00 + 2]
        b[P00 + 3] = p11 + b[Q00 + 3]
    if b[UPDATE] != 0.0:
        z, r = b[Z], b[R]
        p00, p01, p10, p11 = b[P00], b[P00 + 1], b[P00 + 2], b[P00 + 3]
        y = z - b[X0]
        si = 1.0 / (p00 + r)
        k0, k1 = p00 * si, p10 * si
        b[X0] += k0 * y
        b[X1] += k1 * y
        a00, a01 = (1.0 - k0) * p00, (1.0 - k0) * p01
        a10, a11 = p10 - k1 * p00, p11 - k1 * p01
        b[P00] = a00 * (1.0 - k0) + k0 * r * k0
        b[P00 + 1] = a01 - a00 * k1 + k0 * r * k1
        b[P00 + 2] = a10 * (1.0 - k0) + k1 * r * k0
        b[P00 + 3] = a11 - a10 * k1 + k1 * r * k1
    return b[X0], b[X1]
