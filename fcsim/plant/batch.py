"""The batch path: many plants stepped together inside one compiled loop.

Monte Carlo runs, sweeps and fits step hundreds of vehicles at once; calling
``Plant.advance`` per vehicle from Python costs a numba dispatch (~1 µs) per
call, more than the step itself.  :class:`PlantBatch` stacks the flat kernel
arrays of ``n`` plants (``plant.layout`` slots, one row per vehicle) and runs
the *same* kernel functions (``plant.kernel.advance``) in a compiled loop over
vehicles, so a batch step equals ``n`` single-plant steps bit for bit
(tests/perf) at a fraction of the cost.

Optionally a simple controller flies every vehicle (:func:`hover_pwm`): a
PD attitude loop and a PD altitude loop with hover feed-forward, mixed for a
symmetric frame.  It is *not* the AeroQuad firmware (that is the lockstep
``fcsim.runner``); it exists to close the loop in bulk studies.
"""
from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from fcsim.plant import kernel as K
from fcsim.plant import layout as L
from fcsim.config import VehicleConfig
from fcsim.plant.jit import _enabled as _jit_enabled
from fcsim.plant.jit_kernel import kernel_jit
from fcsim.plant.vehicle import Plant

try:  # the threaded loop needs numba; without it (or FCSIM_JIT=0) it is the serial loop
    from numba import njit as _njit
    from numba import prange
except ImportError:  # pragma: no cover - numba is a declared dependency
    _njit, prange = None, range

#: columns of the controller gain table (one row per vehicle)
G_KP_ATT, G_KD_ATT, G_KP_YAW, G_KD_YAW, G_KP_Z, G_KD_Z = range(6)
G_LEN = 6
#: columns of the setpoint table: down position (m, NED), roll, pitch, yaw (rad)
S_PD, S_ROLL, S_PITCH, S_YAW = range(4)
S_LEN = 4
#: default gains (per unit inertia / mass: the controller scales by the vehicle's own)
DEFAULT_GAINS = (120.0, 18.0, 20.0, 6.0, 6.0, 4.0)


@kernel_jit(inline=False)
def advance_batch(x, pwm_us, n_steps, p, e, dt, delay, rows, heads, work, scratch, y):
    """``n_steps`` plant steps for every vehicle (row) holding its pulses ``pwm_us[i]``."""
    for i in range(x.shape[0]):
        heads[i] = K.advance(x[i], pwm_us[i], n_steps, p[i], e[i], dt[i], delay[i, :rows[i]],
                             heads[i], work[i], scratch[i], y[i])


def _advance_rows(x, pwm_us, n_steps, p, e, dt, delay, rows, heads, work, scratch, y):
    # prange: vehicles are independent, so threads change nothing but the wall time
    for i in prange(x.shape[0]):
        heads[i] = K.advance(x[i], pwm_us[i], n_steps, p[i], e[i], dt[i], delay[i, :rows[i]],
                             heads[i], work[i], scratch[i], y[i])


if _njit is not None and _jit_enabled():
    advance_batch_threaded = _njit(parallel=True, cache=True, error_model="numpy")(_advance_rows)
else:
    advance_batch_threaded = advance_batch


@kernel_jit
def hover_pwm(x, p, gains, setpoint, pwm_out):
    """ESC pulses (µs) from a PD attitude + PD altitude controller for one vehicle.

    Attitude error is the small-angle vector part of q_sp⁻¹ ⊗ q; torques are
    ``I·(−kp·err − kd·ω)``; collective is ``m·(g − kp·Δd − kd·v_d)`` over the
    tilt cosine.  The per-motor force split assumes a frame symmetric about
    both body axes (Σxᵢ = Σyᵢ = Σxᵢyᵢ = 0), as QuadX and Quad+ are.
    """
    n = int(p[L.P_NMOT])
    cr, sr = math.cos(setpoint[S_ROLL] / 2), math.sin(setpoint[S_ROLL] / 2)
    cp, sp = math.cos(setpoint[S_PITCH] / 2), math.sin(setpoint[S_PITCH] / 2)
    cy, sy = math.cos(setpoint[S_YAW] / 2), math.sin(setpoint[S_YAW] / 2)
    sw = cr * cp * cy + sr * sp * sy
    sx = sr * cp * cy - cr * sp * sy
    sy_ = cr * sp * cy + sr * cp * sy
    sz = cr * cp * sy - sr * sp * cy
    w, qx, qy, qz = x[L.X_QW], x[L.X_QX], x[L.X_QY], x[L.X_QZ]
    # e = conj(q_sp) ⊗ q
    ew = sw * w + sx * qx + sy_ * qy + sz * qz
    ex = sw * qx - sx * w - sy_ * qz + sz * qy
    ey = sw * qy + sx * qz - sy_ * w - sz * qx
    ez = sw * qz - sx * qy + sy_ * qx - sz * w
    sgn = 1.0 if ew >= 0.0 else -1.0
    tx = p[L.P_IXX] * (-gains[G_KP_ATT] * 2.0 * sgn * ex - gains[G_KD_ATT] * x[L.X_WX])
    ty = p[L.P_IYY] * (-gains[G_KP_ATT] * 2.0 * sgn * ey - gains[G_KD_ATT] * x[L.X_WY])
    tz = p[L.P_IZZ] * (-gains[G_KP_YAW] * 2.0 * sgn * ez - gains[G_KD_YAW] * x[L.X_WZ])
    tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
    if tilt < 0.5:
        tilt = 0.5
    acc = p[L.P_G] + gains[G_KP_Z] * (x[L.X_PD] - setpoint[S_PD]) + gains[G_KD_Z] * x[L.X_VD]
    thrust = p[L.P_MASS] * acc / tilt
    sxx = 0.0
    syy = 0.0
    for i in range(n):
        sxx += p[L.P_MOTOR_X + i] ** 2
        syy += p[L.P_MOTOR_Y + i] ** 2
    kf = p[L.P_KF] * p[L.P_THRUST_SCALE]
    ratio = p[L.P_KT] / p[L.P_KF]  # reaction torque per newton of thrust
    for i in range(n):
        f = (thrust / n - tx * p[L.P_MOTOR_Y + i] / syy + ty * p[L.P_MOTOR_X + i] / sxx
             + tz * p[L.P_MOTOR_YAW + i] / (n * ratio))
        if f < 0.0:
            f = 0.0
        omega = math.sqrt(f / kf)
        u = omega / p[L.P_WMAX]
        if u > 1.0:
            u = 1.0
        pwm_out[i] = p[L.P_PWM_MIN] + (p[L.P_PWM_MAX] - p[L.P_PWM_MIN]) * u


@kernel_jit(inline=False)
def fly_batch(x, pwm_us, n_ctrl, steps_per_ctrl, p, e, dt, delay, rows, heads, work, scratch, y,
              gains, setpoints):
    """``n_ctrl`` control periods of ``steps_per_ctrl`` plant steps for every vehicle."""
    for i in range(x.shape[0]):
        d = delay[i, :rows[i]]
        for _ in range(n_ctrl):
            hover_pwm(x[i], p[i], gains[i], setpoints[i], pwm_us[i])
            heads[i] = K.advance(x[i], pwm_us[i], steps_per_ctrl, p[i], e[i], dt[i], d,
                                 heads[i], work[i], scratch[i], y[i])


class PlantBatch:
    """``n`` plants as stacked kernel arrays (row ``i`` = vehicle ``i``).

    Parameters
    ----------
    vehicles : sequence of VehicleConfig
        One per vehicle (repeat a config for identical vehicles; vary mass,
        inertia or effects per row for a Monte Carlo).  Each starts as a fresh
        ``Plant`` does: resting on the ground, level, pulses at ``pwm_min``.
    threaded : bool
        Spread :meth:`advance` over numba's threads (``NUMBA_NUM_THREADS``);
        the result is the same, row by row.

    Attributes
    ----------
    x, p, e, y : ndarray (n, X_LEN / P_LEN / E_LEN / Y_LEN)
        State, parameters, environment and outputs, ``plant.layout`` slots.
    pwm_us : ndarray (n, MAX_MOTORS)
        ESC pulses per vehicle motor (vehicle numbering), µs.
    """

    def __init__(self, vehicles: Sequence[VehicleConfig], threaded: bool = False) -> None:
        plants = [Plant(cfg) for cfg in vehicles]
        if not plants:
            raise ValueError("PlantBatch: needs at least one vehicle")
        n = len(plants)
        self.n = n
        self.x = np.array([pl.x for pl in plants])
        self.p = np.array([pl.p for pl in plants])
        self.e = np.array([pl.e for pl in plants])
        self.y = np.array([pl.y for pl in plants])
        self.pwm_us = np.array([pl._pwm for pl in plants])
        self.dt_s = np.array([pl.dt_s for pl in plants])
        self.rows = np.array([pl._delay.shape[0] for pl in plants], dtype=np.int64)
        self.delay = np.zeros((n, int(self.rows.max()), L.MAX_MOTORS))
        self.heads = np.zeros(n, dtype=np.int64)
        self._work = np.zeros((n, 5 * L.X_LEN))
        self._scratch = np.zeros((n, 64))
        self.steps = 0
        self._advance = advance_batch_threaded if threaded else advance_batch
        self.gains = np.tile(np.array(DEFAULT_GAINS), (n, 1))
        self.setpoints = np.zeros((n, S_LEN))
        self.setpoints[:, S_PD] = self.x[:, L.X_PD]

    def advance(self, n_steps: int = 1) -> None:
        """``n_steps`` RK4 steps of every vehicle, holding ``pwm_us``."""
        self._advance(self.x, self.pwm_us, int(n_steps), self.p, self.e, self.dt_s, self.delay,
                      self.rows, self.heads, self._work, self._scratch, self.y)
        self.steps += int(n_steps)

    def fly(self, n_ctrl: int, steps_per_ctrl: int = 1) -> None:
        """Close the loop with :func:`hover_pwm` toward ``setpoints`` (rows: d_m, roll, pitch, yaw)."""
        fly_batch(self.x, self.pwm_us, int(n_ctrl), int(steps_per_ctrl), self.p, self.e, self.dt_s,
                  self.delay, self.rows, self.heads, self._work, self._scratch, self.y,
                  self.gains, self.setpoints)
        self.steps += int(n_ctrl) * int(steps_per_ctrl)

    @property
    def position_ned_m(self) -> np.ndarray:
        """(n, 3) positions, m."""
        return self.x[:, L.X_PN:L.X_PD + 1]

    @property
    def crashed(self) -> np.ndarray:
        """(n,) bool: touched down faster than the crash speed."""
        return self.y[:, L.Y_CRASHED] != 0.0
