"""The vehicle plant: PWM µs in, truth state and sensed quantities out.

A thin, readable shell around the flat-array kernel (:mod:`fcsim.plant.kernel`): it
owns the state, the parameter and environment vectors, the integer-µs plant
clock and the actuator-delay buffer, and converts between the kernel's slots
and named quantities.  The plant's only input is the ESC pulse per motor (plus
the environment: wind, motor failures); it knows nothing of the firmware.

Frames: world NED, body FRD, ``q_ned_frd`` Hamilton w-first.  Ground is the
plane NED z = 0; the vehicle starts resting on it unless told otherwise.

Rotation algebra: the numpy paths use :mod:`fcsim.frames`; the compiled
``_imu_view_buf`` and the scalar ``euler_to_quat`` / ``quat_to_euler`` (called on
every pass in plain floats) keep their own copies of the same formulas, checked
against ``fcsim.frames`` by the tests.
"""
from __future__ import annotations

import math
from typing import Protocol, Sequence

import numpy as np

from fcsim.plant import kernel as K
from fcsim.plant import layout as L
from fcsim.config import VehicleConfig
from fcsim.frames import quat_to_rot
from fcsim.plant.jit import jit
from fcsim.plant.params import delay_steps, pack_params

Vec3 = tuple[float, float, float]


class PlantFaults(Protocol):
    """What the plant asks of a fault state (``fcsim.faults.SimFaults``) when its
    ``plant_epoch`` moved: motor failures, pack capacity, wind."""

    plant_epoch: int

    def motor_scale(self, motor_index: int) -> float:
        """Factor on the thrust and torque of motor ``motor_index`` (0-based)."""

    def battery_capacity_as(self) -> float | None:
        """Pack capacity, A·s; None: the vehicle file's."""

    def wind_ned_m_s(self) -> Vec3 | None:
        """The fault wind, NED m/s (a new object when it changed); None: none."""

# One flat buffer per plant holds every kernel array as a view: numba's dispatch costs
# ~0.15 µs per argument, and advance() + imu_view() run on every main-loop pass.
_B_X = 0
_B_PWM = _B_X + L.X_LEN
_B_P = _B_PWM + L.MAX_MOTORS
_B_E = _B_P + L.P_LEN
_B_Y = _B_E + L.E_LEN
_B_WORK = _B_Y + L.Y_LEN
_B_SCRATCH = _B_WORK + 5 * L.X_LEN
_B_DT = _B_SCRATCH + 64
_B_IMU = _B_DT + 1            # accel bias 3, gyro bias 3, field NED 3, body→IMU 9 (rows), misaligned 1
_B_VIEW = _B_IMU + 19         # out: specific force 3, rate 3, field 3 (IMU axes)
_B_LEN = _B_VIEW + 9
_Y_CRASHED = L.Y_CRASHED


@jit
def _advance_buf(b, n_steps, delay, head):
    """``kernel.advance`` on the views of one buffer; returns the new delay head."""
    return K.advance(b[_B_X:_B_PWM], b[_B_PWM:_B_P], n_steps, b[_B_P:_B_E], b[_B_E:_B_Y], b[_B_DT],
                     delay, head, b[_B_WORK:_B_SCRATCH], b[_B_SCRATCH:_B_DT], b[_B_Y:_B_WORK])


@jit
def _imu_view_buf(b):
    """``_ImuView.view_numpy`` compiled on the buffer's views (newton_euler variant only)."""
    w, x, y, z = b[_B_X + L.X_QW], b[_B_X + L.X_QX], b[_B_X + L.X_QY], b[_B_X + L.X_QZ]
    c = _B_IMU
    fn, fe, fd = b[c + 6], b[c + 7], b[c + 8]
    m0 = (1 - 2 * (y * y + z * z)) * fn + 2 * (x * y + w * z) * fe + 2 * (x * z - w * y) * fd
    m1 = 2 * (x * y - w * z) * fn + (1 - 2 * (x * x + z * z)) * fe + 2 * (y * z + w * x) * fd
    m2 = 2 * (x * z + w * y) * fn + 2 * (y * z - w * x) * fe + (1 - 2 * (x * x + y * y)) * fd
    s0, s1, s2 = b[_B_Y + L.Y_SF_X], b[_B_Y + L.Y_SF_Y], b[_B_Y + L.Y_SF_Z]
    r0, r1, r2 = b[_B_X + L.X_WX], b[_B_X + L.X_WY], b[_B_X + L.X_WZ]
    if b[c + 18] != 0.0:
        a00, a01, a02 = b[c + 9], b[c + 10], b[c + 11]
        a10, a11, a12 = b[c + 12], b[c + 13], b[c + 14]
        a20, a21, a22 = b[c + 15], b[c + 16], b[c + 17]
        s0, s1, s2 = (a00 * s0 + a01 * s1 + a02 * s2, a10 * s0 + a11 * s1 + a12 * s2,
                      a20 * s0 + a21 * s1 + a22 * s2)
        r0, r1, r2 = (a00 * r0 + a01 * r1 + a02 * r2, a10 * r0 + a11 * r1 + a12 * r2,
                      a20 * r0 + a21 * r1 + a22 * r2)
        m0, m1, m2 = (a00 * m0 + a01 * m1 + a02 * m2, a10 * m0 + a11 * m1 + a12 * m2,
                      a20 * m0 + a21 * m1 + a22 * m2)
    v = _B_VIEW
    b[v], b[v + 1], b[v + 2] = s0 + b[c], s1 + b[c + 1], s2 + b[c + 2]
    b[v + 3], b[v + 4], b[v + 5] = r0 + b[c + 3], r1 + b[c + 4], r2 + b[c + 5]
    b[v + 6], b[v + 7], b[v + 8] = m0, m1, m2


def euler_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """ZYX Euler (rad) → q_ned_frd (w, x, y, z)."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


def quat_to_euler(q: Sequence[float]) -> Vec3:
    """q_ned_frd → ZYX Euler (roll, pitch, yaw) in rad (MAVLink ATTITUDE convention)."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


class Plant:
    """Rigid-body quadcopter with rotors, ESCs, battery and ground contact.

    Parameters
    ----------
    cfg : VehicleConfig
        The vehicle (its ``effects`` are part of the model).
    faults : PlantFaults, optional
        Asked before an advance whenever its ``plant_epoch`` moved: each motor's
        multiplier is the one set here times ``motor_scale``; the pack capacity and
        a new fault wind replace the vehicle's and the last set wind.
    """

    def __init__(self, cfg: VehicleConfig, faults: PlantFaults | None = None):
        self.cfg = cfg
        self._faults = faults
        self._fault_epoch = 0
        self._fault_wind: Vec3 | None = None
        self._motor_mult = [1.0] * L.MAX_MOTORS
        self._motor_scale = [1.0] * L.MAX_MOTORS
        self._buf = b = np.zeros(_B_LEN)
        self.x = b[_B_X:_B_PWM]
        self._pwm = b[_B_PWM:_B_P]
        self.p = b[_B_P:_B_E]
        self.e = b[_B_E:_B_Y]
        self.y = b[_B_Y:_B_WORK]
        self._view = b[_B_VIEW:_B_LEN]
        self.p[:] = pack_params(cfg)
        self._cap_as = float(self.p[L.P_CAP_AS])
        self.e[L.E_MOTOR_MULT:L.E_MOTOR_MULT + L.MAX_MOTORS] = 1.0
        self.dt_us = 1_000_000 // cfg.plant.rate_hz
        self.dt_s = self.dt_us * 1e-6
        b[_B_DT] = self.dt_s
        self.n_motors = len(cfg.frame.motors)
        self._channel_of_motor = [m.pwm_channel for m in cfg.frame.motors]
        #: (motor index, channel) pairs and the highest channel, for set_pwm_channels
        self._motor_channels = tuple(enumerate(self._channel_of_motor))
        self._top_channel = max(self._channel_of_motor, default=-1)
        #: the pulses and the outputs as memoryviews of the plant's buffer (fixed for its life):
        #: an element stored or read through one costs a third of a numpy scalar's
        self._pwm_mv = memoryview(self._pwm)
        self._y_mv = memoryview(self.y)
        #: the state through the buffer protocol (the slow devices read single slots as Python
        #: floats: the same value ``x.item(i)`` gives, at half its cost)
        self.x_mv = memoryview(self.x)
        #: the outputs the same way (``y.item(i)``)
        self.y_mv = self._y_mv
        self._ones_x = np.ones(len(self.x))
        self._delay = np.zeros((delay_steps(cfg) + 1, L.MAX_MOTORS))
        self._delay_head = 0
        self._pwm[:] = float(cfg.esc.pwm_min_us)
        self._imu = _ImuView(cfg)
        self._imu.pack_into(b[_B_IMU:_B_VIEW])
        self.time_us = 0
        self.reset()

    # -- set-up ---------------------------------------------------------------------
    def reset(self, position_ned: Vec3 | None = None, velocity_ned: Vec3 = (0.0, 0.0, 0.0),
              euler_rad: Vec3 = (0.0, 0.0, 0.0), rates_frd_rad_s: Vec3 = (0.0, 0.0, 0.0),
              rotor_rad_s: Sequence[float] | None = None) -> None:
        """Put the vehicle at a state; default: resting on the ground, level, north.

        In the ``thesis`` variant ``euler_rad`` and ``rates_frd_rad_s`` are the
        thesis's own φ, θ, ψ and φ̇, θ̇, ψ̇ (north-west-up), as in its figures.
        """
        x = self.x
        x[:] = 0.0
        pos = position_ned if position_ned is not None else (0.0, 0.0, -self.cfg.ground.cg_height_m)
        x[L.X_PN:L.X_PD + 1] = pos
        x[L.X_VN:L.X_VD + 1] = velocity_ned
        if self.thesis:
            x[L.X_QW], x[L.X_QX], x[L.X_QY] = euler_rad
        else:
            x[L.X_QW:L.X_QZ + 1] = euler_to_quat(*euler_rad)
        x[L.X_WX:L.X_WZ + 1] = rates_frd_rad_s
        if rotor_rad_s is not None:
            x[L.X_ROTOR:L.X_ROTOR + self.n_motors] = rotor_rad_s
        self.y[:] = 0.0
        self.y[L.Y_ON_GROUND] = 1.0 if pos[2] >= -self.cfg.ground.cg_height_m - 1e-9 else 0.0
        self._delay[:] = 0.0
        self._delay_head = 0
        self.time_us = 0

    @property
    def thesis(self) -> bool:
        """True when the plant integrates the thesis's Euler-angle model (``plant.variant``)."""
        return self.p[L.P_VARIANT] == 1.0

    # -- input ------------------------------------------------------------------------
    def set_pwm_motors(self, pwm_us: Sequence[float]) -> None:
        """ESC pulse per vehicle motor (vehicle numbering order), µs."""
        self._pwm[:self.n_motors] = pwm_us

    def set_pwm_channels(self, channel_pulses_us: Sequence[int]) -> None:
        """Flight-controller output pulses by channel, routed per ``frame.motors.pwm_channel``
        (a motor whose channel the outputs lack gets ``esc.pwm_min_us``)."""
        if len(channel_pulses_us) > self._top_channel:      # every motor's channel is there
            # (through a memoryview of the buffer: the same float64 a numpy store makes of an
            # int, a float, a bool or a numpy scalar, at a third of the cost)
            mv = self._pwm_mv
            for i, ch in self._motor_channels:
                mv[i] = channel_pulses_us[ch]
            return
        pwm = self._pwm
        for i, ch in enumerate(self._channel_of_motor):
            pwm[i] = channel_pulses_us[ch] if ch < len(channel_pulses_us) else self.cfg.esc.pwm_min_us

    def state_finite(self) -> bool:
        """False when the state holds a NaN or an infinity (the integration blew up).

        The sum of the state times one, as ``math.isfinite(x.sum())`` asks: a non-finite
        element makes the product sum NaN or infinite, finite elements below 1e306 in
        magnitude cannot overflow it (one BLAS dot on a preallocated vector of ones,
        0.5 µs, where ``x.sum()``'s reduction costs 1.2 µs)."""
        return math.isfinite(self.x.dot(self._ones_x))

    def crashed_or_not_finite(self) -> bool:
        """``crashed or not state_finite()`` in one call (the runner asks it every frame; the
        crash flag read as a Python float through a memoryview rather than through ``bool`` of a
        numpy scalar)."""
        return self._y_mv[_Y_CRASHED] != 0.0 or not math.isfinite(self.x.dot(self._ones_x))

    def set_wind_ned(self, wind_ned_m_s: Vec3) -> None:
        """Wind added to any constant ``wind`` effect (turbulence, fault injection)."""
        self.e[L.E_WIND_N:L.E_WIND_D + 1] = wind_ned_m_s

    def set_external_wrench(self, force_frd_n: Vec3, moment_frd_nm: Vec3) -> None:
        """An extra force and moment on the body (FRD), held until changed.

        For test truth models that are deliberately not in the effect library,
        and for fault injection (a shove).
        """
        self.e[L.E_FX:L.E_FZ + 1] = force_frd_n
        self.e[L.E_MX:L.E_MZ + 1] = moment_frd_nm

    def set_motor_multiplier(self, motor_index: int, multiplier: float) -> None:
        """Thrust and torque multiplier of one motor (0-based), e.g. a weak motor
        (a fault state's ``motor_scale`` multiplies it)."""
        self._motor_mult[motor_index] = multiplier
        self.e[L.E_MOTOR_MULT + motor_index] = multiplier * self._motor_scale[motor_index]

    def _apply_faults(self, f: PlantFaults) -> None:
        self._fault_epoch = f.plant_epoch
        e = self.e
        for i in range(self.n_motors):
            s = self._motor_scale[i] = f.motor_scale(i)
            e[L.E_MOTOR_MULT + i] = self._motor_mult[i] * s
        cap = f.battery_capacity_as()
        self.p[L.P_CAP_AS] = self._cap_as if cap is None else cap
        w = f.wind_ned_m_s()
        if w is not self._fault_wind:
            self._fault_wind = w
            if w is not None:
                e[L.E_WIND_N:L.E_WIND_D + 1] = w

    # -- stepping ---------------------------------------------------------------------
    def advance(self, n_steps: int = 1) -> None:
        """Integrate ``n_steps`` fixed RK4 steps holding the current pulses (after the
        fault state's changes, if it has any)."""
        f = self._faults
        if f is not None and f.plant_epoch != self._fault_epoch:
            self._apply_faults(f)
        self._delay_head = _advance_buf(self._buf, n_steps, self._delay, self._delay_head)
        self.time_us += n_steps * self.dt_us

    # -- truth ------------------------------------------------------------------------
    @property
    def position_ned_m(self) -> Vec3:
        """Position of the centre of mass in NED (m) from the home origin."""
        return tuple(self.x[L.X_PN:L.X_PD + 1])

    @property
    def velocity_ned_m_s(self) -> Vec3:
        """Velocity of the centre of mass in NED (m/s)."""
        return tuple(self.x[L.X_VN:L.X_VD + 1])

    @property
    def q_ned_frd(self) -> tuple[float, float, float, float]:
        """Attitude quaternion (w, x, y, z) rotating body FRD into NED (built from the Euler
        state in the thesis variant)."""
        if self.thesis:
            phi, theta, psi = self.x[L.X_QW:L.X_QY + 1]
            return euler_to_quat(phi, -theta, -psi)
        return tuple(self.x[L.X_QW:L.X_QZ + 1])

    @property
    def euler_rad(self) -> Vec3:
        """Roll, pitch, yaw (ZYX) of body FRD in NED."""
        return quat_to_euler(self.q_ned_frd)

    @property
    def rates_frd_rad_s(self) -> Vec3:
        """Body angular velocity in FRD (thesis variant: converted from its Euler rates)."""
        if not self.thesis:
            return tuple(self.x[L.X_WX:L.X_WZ + 1])
        rt = np.zeros(9)
        phi, theta, psi = self.x[L.X_QW:L.X_QY + 1]
        K.euler_to_rot(phi, theta, psi, rt)
        w_flu = rt.reshape(3, 3).T @ self.x[L.X_WX:L.X_WZ + 1]
        return (w_flu[0], -w_flu[1], -w_flu[2])

    @property
    def rotor_speeds_rad_s(self) -> tuple[float, ...]:
        """Rotor speeds (rad/s), one per motor in vehicle numbering."""
        return tuple(self.x[L.X_ROTOR:L.X_ROTOR + self.n_motors])

    @property
    def specific_force_frd_m_s2(self) -> Vec3:
        """What an ideal, aligned accelerometer at the centre of mass reads."""
        return tuple(self.y[L.Y_SF_X:L.Y_SF_Z + 1])

    @property
    def accel_ned_m_s2(self) -> Vec3:
        """Acceleration of the centre of mass in NED (m/s²), from the last step."""
        return tuple(self.y[L.Y_AN:L.Y_AD + 1])

    @property
    def thrust_n(self) -> float:
        """Total rotor thrust along body −z (N), from the last step."""
        return float(self.y[L.Y_THRUST])

    @property
    def battery_v(self) -> float:
        """Battery terminal voltage (V) under the last step's load (the open-circuit voltage
        before the first step)."""
        return float(self.y[L.Y_VBAT]) if self.y[L.Y_VBAT] > 0 else float(K.battery_state(self.x, self.p)[0])

    @property
    def battery_a(self) -> float:
        """Battery current (A) in the last step: motors plus avionics."""
        return float(self.y[L.Y_CURRENT])

    @property
    def charge_used_mah(self) -> float:
        """Charge drawn from the battery so far (mAh)."""
        return float(self.x[L.X_CHARGE]) / 3.6

    @property
    def on_ground(self) -> bool:
        """True while the vehicle rests on the ground (contact model active)."""
        return bool(self.y[L.Y_ON_GROUND])

    @property
    def crashed(self) -> bool:
        """True once a touchdown was faster than ``ground.crash_speed_m_s`` or too tilted; stays
        set."""
        return bool(self.y[L.Y_CRASHED])

    @property
    def last_impact_m_s(self) -> float:
        """Downward speed (m/s) at the last touchdown (the last contact faster than 5 cm/s)."""
        return float(self.y[L.Y_IMPACT])

    def height_m(self) -> float:
        """Height of the centre of mass above the ground."""
        return -float(self.x[L.X_PD])

    # -- what the sensors see ---------------------------------------------------------
    def imu_view(self) -> tuple[Vec3, Vec3, Vec3]:
        """(specific force m/s², rate rad/s, magnetic field gauss) in the IMU's axes.

        The IMU axes are the body FRD axes rotated by the ``imu_misalignment``
        effect; ``accel_bias`` and ``gyro_bias`` are added.  Chip noise,
        filtering and quantisation belong to the emulated chips.  Runs every
        loop pass, so it is one compiled call (``_ImuView.view_numpy`` is its
        reference; tests/perf checks they agree).
        """
        if self.thesis:
            return self._imu.view_numpy(self.specific_force_frd_m_s2, self.rates_frd_rad_s, self.q_ned_frd)
        _imu_view_buf(self._buf)
        v = self._view.tolist()
        return (v[0], v[1], v[2]), (v[3], v[4], v[5]), (v[6], v[7], v[8])

    def total_energy_j(self) -> float:
        """Kinetic + potential energy of the rigid body (for conservation checks)."""
        m, g = self.cfg.body.mass_kg, self.cfg.body.gravity_m_s2
        v = self.x[L.X_VN:L.X_VD + 1]
        w = np.array(self.rates_frd_rad_s)
        inertia = self.p[L.P_IXX:L.P_IZZ + 1]
        return 0.5 * m * float(v @ v) + 0.5 * float(inertia @ (w * w)) + m * g * self.height_m()


class _ImuView:
    """Sensor-side effects: misalignment, accelerometer and gyro biases."""

    def __init__(self, cfg: VehicleConfig):
        mis = cfg.effects.get("imu_misalignment")
        rm = np.zeros(9)
        K.euler_to_rot(*(mis.roll_rad, mis.pitch_rad, mis.yaw_rad) if mis else (0.0, 0.0, 0.0), rm)
        self._r_body_imu = rm.reshape(3, 3)  # IMU axes → body axes
        ab = cfg.effects.get("accel_bias")
        gb = cfg.effects.get("gyro_bias")
        self._ab = np.array((ab.bx_m_s2, ab.by_m_s2, ab.bz_m_s2) if ab else (0.0, 0.0, 0.0))
        self._gb = np.array((gb.bx_rad_s, gb.by_rad_s, gb.bz_rad_s) if gb else (0.0, 0.0, 0.0))
        self._field_ned = np.array(cfg.home.mag_field_ned_gauss)
        self._identity = mis is None
        # plain-float copies packed into the compiled view's buffer
        self._ab_f = tuple(self._ab.tolist())
        self._gb_f = tuple(self._gb.tolist())
        self._field_f = tuple(self._field_ned.tolist())
        self._rt_f = tuple(tuple(row) for row in self._r_body_imu.T.tolist())  # body → IMU

    def pack_into(self, out: np.ndarray) -> None:
        """The 19 constants of ``_imu_view_buf``: biases, field, body→IMU rows, misaligned flag."""
        out[0:3], out[3:6], out[6:9] = self._ab_f, self._gb_f, self._field_f
        out[9:18] = np.array(self._rt_f).ravel()
        out[18] = 0.0 if self._identity else 1.0

    def view_numpy(self, sf: Vec3, rate: Vec3, q: Sequence[float]) -> tuple[Vec3, Vec3, Vec3]:
        """The numpy reference of the compiled ``_imu_view_buf`` (and the thesis variant's path)."""
        r = quat_to_rot(q)
        mag = r.T @ self._field_ned
        sf_v, rate_v = np.asarray(sf), np.asarray(rate)
        if not self._identity:
            rt = self._r_body_imu.T
            sf_v, rate_v, mag = rt @ sf_v, rt @ rate_v, rt @ mag
        return tuple(sf_v + self._ab), tuple(rate_v + self._gb), tuple(mag)
