"""The plant's dynamics on flat float64 arrays: one source, two execution modes.

Every function here is written in the subset of Python that numba compiles.
``fcsim.plant.jit_kernel.kernel_jit`` compiles them (without numba's runtime, helpers
inlined) unless ``FCSIM_JIT=0``; the uncompiled
functions (``fn.py_func``) are the readable reference path and a test checks
that both give the same trajectory.  Slot names are in ``plant.layout``.
The rotation helpers here are compiled copies of :mod:`fcsim.frames` (numba cannot
call the numpy versions); tests/identify/test_model.py checks the numpy twin against them.

Model (``newton_euler`` variant), body FRD, world NED::

    m·a = R·F_b + m·g·e_d
    I·ω̇ = τ_b − ω × (I·ω + h_r·e_z) − J_r·Σ s_i·ω̇_i·e_z
    q̇ = ½·q ⊗ (0, ω)

with per-rotor thrust f_i = kf·ω_i² (times the thrust effects), reaction torque
τ_z,i = σ_i·kt·ω_i² (σ_i = −1 for a counter-clockwise reaction seen from
above), rotor momentum h_r = J_r·Σ s_i·ω_i (s_i = −σ_i is the spin about +z),
and the effect terms of ``fcsim/effects.py``.  The ``thesis`` variant
integrates the thesis's eq. 2.8–2.17 literally: Euler angles in north-west-up
whose rates are taken as the angular velocity along the fixed axes, with the
body inertia used in world axes (``docs/thesis-variant.md``).
"""
from __future__ import annotations

import math

import numpy as np

from fcsim.plant.jit_kernel import kernel_jit
from fcsim.plant.layout import (
    E_FX, E_FY, E_FZ, E_MX, E_MY, E_MZ, E_MOTOR_MULT, E_WIND_D, E_WIND_E, E_WIND_N, P_CAP_AS, P_CD_XY, P_CD_Z, P_CELL_EMPTY,
    P_CELL_FULL, P_CELLS, P_CG_HEIGHT, P_COM_X, P_COM_Y, P_CRASH_SPEED, P_ETA, P_G, P_GE_R,
    P_FLAP_PER_ROTOR, P_KFLAP_LAT, P_RD_PER_ROTOR, P_TLIFT, P_VREF, P_W_HOVER,
    P_I_AVIONICS, P_IXX, P_IYY, P_IZZ, P_JR, P_KD_XY, P_KD_Z, P_KF, P_KFLAP, P_KT, P_MASS,
    P_MOTOR_EFF, P_MOTOR_X, P_MOTOR_Y, P_MOTOR_YAW, P_MU, P_NMOT, P_PWM_MAX, P_PWM_MIN,
    P_RINT, P_SAG_ON, P_TAU, P_THRUST_SCALE, P_VARIANT, P_WIND_D, P_WIND_E, P_WIND_N,
    P_WMAX, P_YAW_SCALE, X_CHARGE, X_LEN, X_PD, X_QW, X_QX, X_QY, X_QZ, X_ROTOR, X_VD, X_VE,
    X_VN, X_WX, X_WY, X_WZ, Y_AD, Y_AE, Y_AN, Y_CRASHED, Y_CURRENT, Y_IMPACT, Y_ON_GROUND,
    Y_SF_X, Y_SF_Y, Y_SF_Z, Y_THRUST, Y_VBAT,
)

#: LiPo open-circuit voltage per cell, normalised 0 (empty) .. 1 (full), vs state of charge
_OCV_SOC = (0.0, 0.05, 0.1, 0.2, 0.4, 0.6, 0.8, 1.0)
_OCV_FRAC = (0.0, 0.222, 0.333, 0.444, 0.556, 0.667, 0.833, 1.0)


@kernel_jit
def esc_speed_rad_s(pwm_us, p):
    """Commanded steady rotor speed from the ESC pulse (linear, clamped)."""
    u = (pwm_us - p[P_PWM_MIN]) / (p[P_PWM_MAX] - p[P_PWM_MIN])
    if u < 0.0:
        u = 0.0
    elif u > 1.0:
        u = 1.0
    return p[P_WMAX] * u


@kernel_jit
def open_circuit_v(x, p):
    """Battery open-circuit voltage from the charge drawn so far."""
    soc = 1.0 - x[X_CHARGE] / p[P_CAP_AS]
    if soc < 0.0:
        soc = 0.0
    frac = _OCV_FRAC[0]
    for k in range(1, len(_OCV_SOC)):
        if soc <= _OCV_SOC[k]:
            s0, s1 = _OCV_SOC[k - 1], _OCV_SOC[k]
            frac = _OCV_FRAC[k - 1] + (_OCV_FRAC[k] - _OCV_FRAC[k - 1]) * (soc - s0) / (s1 - s0)
            break
    cell = p[P_CELL_EMPTY] + (p[P_CELL_FULL] - p[P_CELL_EMPTY]) * frac
    return p[P_CELLS] * cell


@kernel_jit
def battery_state(x, p):
    """Loaded voltage (V) and current (A) for the rotor speeds in ``x``.

    Shaft power Σ kt·ω³ over the motor efficiency plus the avionics draw; the
    loaded voltage solves V = V_oc − R·P/V (R is the battery_sag resistance).
    """
    return _battery_at(x, p, x[X_ROTOR:X_ROTOR + int(p[P_NMOT])], 1.0)


@kernel_jit
def _battery_at(x, p, speeds, scale):
    """Loaded voltage and current with rotor speeds ``scale·speeds`` (rad/s)."""
    n = int(p[P_NMOT])
    shaft_w = 0.0
    for i in range(n):
        w = scale * speeds[i]
        shaft_w += p[P_KT] * abs(p[P_YAW_SCALE]) * w * w * abs(w)
    voc = open_circuit_v(x, p)
    power_w = shaft_w / p[P_ETA] + p[P_I_AVIONICS] * voc
    r = p[P_RINT]
    disc = voc * voc - 4.0 * r * power_w
    if disc < 0.0:
        v = 0.5 * voc
    else:
        v = 0.5 * (voc + math.sqrt(disc))
    return v, power_w / v


@kernel_jit
def rot_ned_frd(x, p, rm):
    """Rotation matrix body FRD → NED (row-major, 9 floats) for either variant."""
    if p[P_VARIANT] == 0.0:
        qw, qx, qy, qz = x[X_QW], x[X_QX], x[X_QY], x[X_QZ]
        rm[0] = 1.0 - 2.0 * (qy * qy + qz * qz)
        rm[1] = 2.0 * (qx * qy - qw * qz)
        rm[2] = 2.0 * (qx * qz + qw * qy)
        rm[3] = 2.0 * (qx * qy + qw * qz)
        rm[4] = 1.0 - 2.0 * (qx * qx + qz * qz)
        rm[5] = 2.0 * (qy * qz - qw * qx)
        rm[6] = 2.0 * (qx * qz - qw * qy)
        rm[7] = 2.0 * (qy * qz + qw * qx)
        rm[8] = 1.0 - 2.0 * (qx * qx + qy * qy)
    else:
        # thesis Euler angles (NWU/FLU); R_ned_frd = Rz(−ψ)·Ry(−θ)·Rx(φ)
        euler_to_rot(x[X_QW], -x[X_QX], -x[X_QY], rm)


@kernel_jit
def euler_to_rot(roll, pitch, yaw, rm):
    """Row-major Rz(yaw)·Ry(pitch)·Rx(roll) (ZYX / 3-2-1 Euler)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    rm[0] = cy * cp
    rm[1] = cy * sp * sr - sy * cr
    rm[2] = cy * sp * cr + sy * sr
    rm[3] = sy * cp
    rm[4] = sy * sp * sr + cy * cr
    rm[5] = sy * sp * cr - cy * sr
    rm[6] = -sp
    rm[7] = cp * sr
    rm[8] = cp * cr


@kernel_jit
def body_wrench(x, p, e, rm, w_dot, out):
    """Force (N) and moment (N·m) on the body in FRD, thrust and rotor momentum.

    Rotor speeds come from ``x``; ``w_dot`` are the rotor accelerations (for
    the reaction torque).  ``out`` receives (Fx, Fy, Fz, Mx, My, Mz,
    thrust_n, h_r) where h_r is the rotors' angular momentum about body z.
    """
    n = int(p[P_NMOT])
    # air velocity in body axes: R^T (v − wind)
    avn = x[X_VN] - p[P_WIND_N] - e[E_WIND_N]
    ave = x[X_VE] - p[P_WIND_E] - e[E_WIND_E]
    avd = x[X_VD] - p[P_WIND_D] - e[E_WIND_D]
    ax = rm[0] * avn + rm[3] * ave + rm[6] * avd
    ay = rm[1] * avn + rm[4] * ave + rm[7] * avd
    az = rm[2] * avn + rm[5] * ave + rm[8] * avd
    ge = 1.0
    if p[P_GE_R] > 0.0:
        h = -x[X_PD]
        if h < 0.5 * p[P_GE_R]:
            h = 0.5 * p[P_GE_R]  # Cheeseman–Bennett is not valid below z/R ≈ 0.5
        k = p[P_GE_R] / (4.0 * h)
        ge = 1.0 / (1.0 - k * k)
    thrust = 0.0
    mx = 0.0
    my = 0.0
    mz = 0.0
    spin_w = 0.0
    spin_wdot = 0.0
    # per-rotor aerodynamics (effects.RotorDrag/FlappingMoment per_rotor, TranslationalLift):
    # hub airspeed v_hub,i = v_air + Ω × r_i; coefficients per rotor and per rad/s are the
    # lumped (hover-equivalent) keys over n·ω_hover
    rd_pr = p[P_RD_PER_ROTOR] > 0.0
    fl_pr = p[P_FLAP_PER_ROTOR] > 0.0
    tl = p[P_TLIFT]
    per_rotor = rd_pr or fl_pr or tl != 0.0
    wx = 0.0
    wy = 0.0
    wz = 0.0
    if per_rotor and p[P_VARIANT] == 0.0:
        wx, wy, wz = x[X_WX], x[X_WY], x[X_WZ]
    per_w = 1.0 / (n * p[P_W_HOVER]) if per_rotor else 0.0
    hfx = 0.0
    hfy = 0.0
    hfz = 0.0
    hmx = 0.0
    hmy = 0.0
    hmz = 0.0
    for i in range(n):
        w = x[X_ROTOR + i]
        gain = p[P_MOTOR_EFF + i] * e[E_MOTOR_MULT + i]
        f = p[P_KF] * w * w * gain * p[P_THRUST_SCALE] * ge
        rx = p[P_MOTOR_X + i] - p[P_COM_X]
        ry = p[P_MOTOR_Y + i] - p[P_COM_Y]
        if per_rotor:
            ux = ax - wz * ry
            uy = ay + wz * rx
            uz = az + wx * ry - wy * rx
            if tl != 0.0:
                f *= 1.0 + tl * (ux * ux + uy * uy)
            if rd_pr:
                hx = -p[P_KD_XY] * per_w * w * ux
                hy = -p[P_KD_XY] * per_w * w * uy
                hz = -p[P_KD_Z] * per_w * w * uz
                hfx += hx
                hfy += hy
                hfz += hz
                hmx += ry * hz                 # r_i × H_i, r_i in the rotor plane
                hmy -= rx * hz
                hmz += rx * hy - ry * hx
            if fl_pr:
                hmx -= p[P_KFLAP_LAT] * per_w * w * uy
                hmy += p[P_KFLAP] * per_w * w * ux
        thrust += f
        mx -= ry * f
        my += rx * f
        sigma = p[P_MOTOR_YAW + i]
        mz += sigma * p[P_KT] * p[P_YAW_SCALE] * w * w * gain
        spin_w -= sigma * w
        spin_wdot -= sigma * w_dot[i]
    speed = math.sqrt(ax * ax + ay * ay + az * az)
    if rd_pr:
        fx = hfx - p[P_CD_XY] * speed * ax
        fy = hfy - p[P_CD_XY] * speed * ay
        fz = -thrust + hfz - p[P_CD_Z] * speed * az
    else:
        fx = -p[P_KD_XY] * ax - p[P_CD_XY] * speed * ax
        fy = -p[P_KD_XY] * ay - p[P_CD_XY] * speed * ay
        fz = -thrust - p[P_KD_Z] * az - p[P_CD_Z] * speed * az
    if per_rotor:
        mx += hmx
        my += hmy
        mz += hmz
    if not fl_pr:
        mx += -p[P_KFLAP_LAT] * ay
        my += p[P_KFLAP] * ax
    out[0] = fx + e[E_FX]
    out[1] = fy + e[E_FY]
    out[2] = fz + e[E_FZ]
    out[3] = mx + e[E_MX]
    out[4] = my + e[E_MY]
    out[5] = mz - p[P_JR] * spin_wdot + e[E_MZ]
    out[6] = thrust
    out[7] = p[P_JR] * spin_w  # rotor angular momentum about body z, kg·m²/s


@kernel_jit
def rotor_rates(x, wc, p, w_dot):
    """Rotor accelerations: first-order lag toward ``wc`` (motor_lag) or none."""
    n = int(p[P_NMOT])
    tau = p[P_TAU]
    for i in range(n):
        w_dot[i] = (wc[i] - x[X_ROTOR + i]) / tau if tau > 0.0 else 0.0


@kernel_jit
def derivative(x, wc, p, e, dx, scratch):
    """State derivative ``dx`` for either plant variant.

    ``scratch`` is a work array of at least 32 floats (no allocation here).
    Returns nothing; dx[X_ROTOR..] holds the rotor accelerations.
    """
    rm = scratch[0:9]
    w_dot = scratch[9:17]
    wr = scratch[17:25]
    rot_ned_frd(x, p, rm)
    rotor_rates(x, wc, p, w_dot)
    body_wrench(x, p, e, rm, w_dot, wr)
    m = p[P_MASS]
    fx, fy, fz = wr[0], wr[1], wr[2]
    dx[0] = x[X_VN]
    dx[1] = x[X_VE]
    dx[2] = x[X_VD]
    dx[X_VN] = (rm[0] * fx + rm[1] * fy + rm[2] * fz) / m
    dx[X_VE] = (rm[3] * fx + rm[4] * fy + rm[5] * fz) / m
    dx[X_VD] = (rm[6] * fx + rm[7] * fy + rm[8] * fz) / m + p[P_G]
    ixx, iyy, izz = p[P_IXX], p[P_IYY], p[P_IZZ]
    hr = wr[7]
    if p[P_VARIANT] == 0.0:
        wx, wy, wz = x[X_WX], x[X_WY], x[X_WZ]
        # I·ω̇ = τ − ω × (I·ω + h_r·e_z)
        lx, ly, lz = ixx * wx, iyy * wy, izz * wz + hr
        dx[X_WX] = (wr[3] - (wy * lz - wz * ly)) / ixx
        dx[X_WY] = (wr[4] - (wz * lx - wx * lz)) / iyy
        dx[X_WZ] = (wr[5] - (wx * ly - wy * lx)) / izz
        qw, qx, qy, qz = x[X_QW], x[X_QX], x[X_QY], x[X_QZ]
        dx[X_QW] = 0.5 * (-qx * wx - qy * wy - qz * wz)
        dx[X_QX] = 0.5 * (qw * wx + qy * wz - qz * wy)
        dx[X_QY] = 0.5 * (qw * wy + qz * wx - qx * wz)
        dx[X_QZ] = 0.5 * (qw * wz + qx * wy - qy * wx)
    else:
        _thesis_rotation(x, p, wr, dx, scratch[25:34])
    for i in range(int(p[P_NMOT])):
        dx[X_ROTOR + i] = w_dot[i]
    dx[X_CHARGE] = battery_state(x, p)[1]


@kernel_jit
def _thesis_rotation(x, p, wr, dx, rt):
    """Thesis eq. 2.14–2.17 as its Matlab integrates them (docs/thesis-variant.md).

    World north-west-up, body forward-left-up.  The angular velocity is taken
    as (φ̇, θ̇, ψ̇) along the fixed world axes (eq. 2.8) and the body inertia
    diagonal is used in world axes, exactly as ``I\\(Ta − Td)`` in code 2.1.
    """
    phi, theta, psi = x[X_QW], x[X_QX], x[X_QY]
    euler_to_rot(phi, theta, psi, rt)            # R_nwu_flu
    # moment in body FLU from FRD: (Mx, −My, −Mz); rotate into world NWU
    bx, by, bz = wr[3], -wr[4], -wr[5]
    tx = rt[0] * bx + rt[1] * by + rt[2] * bz
    ty = rt[3] * bx + rt[4] * by + rt[5] * bz
    tz = rt[6] * bx + rt[7] * by + rt[8] * bz
    wx, wy, wz = x[X_WX], x[X_WY], x[X_WZ]       # φ̇, θ̇, ψ̇ taken as ω in world axes
    ixx, iyy, izz = p[P_IXX], p[P_IYY], p[P_IZZ]
    # gyroscopic term ω × e3·h_r with h_r about body up (= −h_r about FRD z), e3 in world
    hu = -wr[7]
    ex, ey, ez = rt[2], rt[5], rt[8]
    gx = (wy * ez - wz * ey) * hu
    gy = (wz * ex - wx * ez) * hu
    gz = (wx * ey - wy * ex) * hu
    lx, ly, lz = ixx * wx, iyy * wy, izz * wz
    dx[X_WX] = (tx - (wy * lz - wz * ly) - gx) / ixx
    dx[X_WY] = (ty - (wz * lx - wx * lz) - gy) / iyy
    dx[X_WZ] = (tz - (wx * ly - wy * lx) - gz) / izz
    dx[X_QW] = wx
    dx[X_QX] = wy
    dx[X_QY] = wz
    dx[X_QZ] = 0.0


@kernel_jit
def rk4_step(x, wc, p, e, dt, work, scratch):
    """One classical Runge–Kutta step of ``x`` in place (``work``: 5·X_LEN floats).

    The four stages share one call of ``derivative`` (k_s at x + h_s·k_(s−1), h = 0, dt/2,
    dt/2, dt), so the compiled step holds one inlined copy of it.
    """
    xt = work[4 * X_LEN:5 * X_LEN]
    for j in range(X_LEN):
        xt[j] = x[j]
    for s in range(4):
        k = work[s * X_LEN:(s + 1) * X_LEN]
        derivative(xt, wc, p, e, k, scratch)
        if s < 3:
            h = dt if s == 2 else 0.5 * dt
            for j in range(X_LEN):
                xt[j] = x[j] + h * k[j]
    k1 = work[0:X_LEN]
    k2 = work[X_LEN:2 * X_LEN]
    k3 = work[2 * X_LEN:3 * X_LEN]
    k4 = work[3 * X_LEN:4 * X_LEN]
    for j in range(X_LEN):
        x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])


@kernel_jit
def _level_attitude(x, p):
    """Set roll and pitch to zero keeping the heading (resting on the gear)."""
    if p[P_VARIANT] == 0.0:
        qw, qx, qy, qz = x[X_QW], x[X_QX], x[X_QY], x[X_QZ]
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        x[X_QW] = math.cos(0.5 * yaw)
        x[X_QX] = 0.0
        x[X_QY] = 0.0
        x[X_QZ] = math.sin(0.5 * yaw)
    else:
        x[X_QW] = 0.0
        x[X_QX] = 0.0


@kernel_jit
def tilt_cos(x, p):
    """Cosine of the angle between body z and world down."""
    if p[P_VARIANT] == 0.0:
        qx, qy = x[X_QX], x[X_QY]
        return 1.0 - 2.0 * (qx * qx + qy * qy)
    return math.cos(x[X_QW]) * math.cos(x[X_QX])


@kernel_jit
def ground_contact(x, p, dt, y):
    """Ground at NED z = 0; the centre of mass rests ``cg_height`` above it.

    A penetrating step is projected back (no sinking): vertical speed into the
    ground is removed, roll and pitch are levelled, horizontal motion decays
    under Coulomb friction and a yaw spin is stopped at once.  A touchdown faster than the crash speed, or
    with more than 60° of tilt, sets the crashed flag for good.
    """
    floor = -p[P_CG_HEIGHT]
    was_on_ground = y[Y_ON_GROUND]
    y[Y_ON_GROUND] = 0.0
    if x[X_PD] < floor:
        return
    vd = x[X_VD]
    if vd > 0.0:
        if was_on_ground == 0.0 and vd > 0.05:
            y[Y_IMPACT] = vd
        if vd > p[P_CRASH_SPEED] or tilt_cos(x, p) < 0.5:
            y[Y_CRASHED] = 1.0
        x[X_VD] = 0.0
    x[X_PD] = floor
    _level_attitude(x, p)
    x[X_WX] = 0.0
    x[X_WY] = 0.0
    normal_n = p[P_MASS] * p[P_G] - y[Y_THRUST]
    if normal_n > 0.0:
        y[Y_ON_GROUND] = 1.0
        dv = p[P_MU] * normal_n / p[P_MASS] * dt
        sp = math.hypot(x[X_VN], x[X_VE])
        if sp <= dv:
            x[X_VN] = 0.0
            x[X_VE] = 0.0
        else:
            x[X_VN] -= dv * x[X_VN] / sp
            x[X_VE] -= dv * x[X_VE] / sp
        x[X_WZ] = 0.0


@kernel_jit
def effective_command(wc_in, x, p, wc_out):
    """Apply battery_sag / esc_voltage to the ESC's commanded speeds (ω ∝ V_loaded / V_ref).

    V_ref is V_full for battery_sag alone and the esc_voltage reference when that is on.

    With a motor lag the voltage follows the rotor state.  With ideal motors
    the rotor speed and the voltage it draws are one algebraic loop, so the
    scale s solves s = V(s·ω_c)/V_full (bisection: the right side falls with
    s); taking V from the previous step instead oscillates step to step once
    3·R·P/V² > 1 (e.g. R = 0.3 Ω at hover).
    """
    n = int(p[P_NMOT])
    scale = 1.0
    if p[P_SAG_ON] > 0.0:
        v_full = p[P_VREF]
        if p[P_TAU] > 0.0:
            v, _ = battery_state(x, p)
            scale = v / v_full
        else:
            # V never exceeds the full pack's open-circuit voltage: s ≤ V_oc,max / V_ref
            lo, hi = 0.0, max(1.0, p[P_CELLS] * p[P_CELL_FULL] / v_full)
            for _ in range(48):
                mid = 0.5 * (lo + hi)
                v, _ = _battery_at(x, p, wc_in, mid)
                if mid * v_full < v:
                    lo = mid
                else:
                    hi = mid
            scale = 0.5 * (lo + hi)
    for i in range(n):
        wc_out[i] = wc_in[i] * scale


@kernel_jit
def step(x, wc_in, p, e, dt, work, scratch, y):
    """Advance the plant by ``dt`` seconds with commanded rotor speeds ``wc_in``.

    Fills the outputs ``y`` (specific force FRD, acceleration NED, thrust,
    battery, ground flags) for the new state.
    """
    n = int(p[P_NMOT])
    wc = scratch[40:48]
    effective_command(wc_in, x, p, wc)
    if p[P_TAU] <= 0.0:
        for i in range(n):
            x[X_ROTOR + i] = wc[i]
    v_before_n, v_before_e, v_before_d = x[X_VN], x[X_VE], x[X_VD]
    rk4_step(x, wc, p, e, dt, work, scratch)
    if p[P_VARIANT] == 0.0:
        qn = math.sqrt(x[X_QW] ** 2 + x[X_QX] ** 2 + x[X_QY] ** 2 + x[X_QZ] ** 2)
        x[X_QW] /= qn
        x[X_QX] /= qn
        x[X_QY] /= qn
        x[X_QZ] /= qn
    for i in range(n):
        if x[X_ROTOR + i] < 0.0:
            x[X_ROTOR + i] = 0.0
    # thrust at the new state, for the contact normal force and the outputs
    rm = scratch[0:9]
    wr = scratch[17:25]
    rot_ned_frd(x, p, rm)
    zero = scratch[9:17]
    for i in range(8):
        zero[i] = 0.0
    body_wrench(x, p, e, rm, zero, wr)
    y[Y_THRUST] = wr[6]
    ground_contact(x, p, dt, y)
    # acceleration over the step (contact included), then specific force in FRD
    an = (x[X_VN] - v_before_n) / dt
    ae = (x[X_VE] - v_before_e) / dt
    ad = (x[X_VD] - v_before_d) / dt
    if y[Y_ON_GROUND] == 0.0:
        # instantaneous acceleration at the end of the step (smoother than the difference)
        m = p[P_MASS]
        an = (rm[0] * wr[0] + rm[1] * wr[1] + rm[2] * wr[2]) / m
        ae = (rm[3] * wr[0] + rm[4] * wr[1] + rm[5] * wr[2]) / m
        ad = (rm[6] * wr[0] + rm[7] * wr[1] + rm[8] * wr[2]) / m + p[P_G]
    y[Y_AN], y[Y_AE], y[Y_AD] = an, ae, ad
    rot_ned_frd(x, p, rm)
    gd = ad - p[P_G]
    y[Y_SF_X] = rm[0] * an + rm[3] * ae + rm[6] * gd
    y[Y_SF_Y] = rm[1] * an + rm[4] * ae + rm[7] * gd
    y[Y_SF_Z] = rm[2] * an + rm[5] * ae + rm[8] * gd
    v, cur = battery_state(x, p)
    y[Y_VBAT] = v
    y[Y_CURRENT] = cur


@kernel_jit(inline=False)
def advance(x, pwm_us, n_steps, p, e, dt, delay_buf, delay_head, work, scratch, y):
    """Run ``n_steps`` plant steps holding the ESC pulses ``pwm_us``.

    ``delay_buf`` (rows × MAX_MOTORS) is the actuator_delay ring buffer of
    commanded speeds; its row count − 1 is the delay in steps (1 row = none).
    Returns the new ring-buffer head.
    """
    n = int(p[P_NMOT])
    rows = delay_buf.shape[0]
    wc = scratch[48:56]
    for _ in range(n_steps):
        for i in range(n):
            delay_buf[delay_head, i] = esc_speed_rad_s(pwm_us[i], p)
        delay_head = (delay_head + 1) % rows
        # the oldest entry is the command from (rows − 1) steps ago
        for i in range(n):
            wc[i] = delay_buf[delay_head if rows > 1 else 0, i]
        step(x, wc, p, e, dt, work, scratch, y)
    return delay_head
