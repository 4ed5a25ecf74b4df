"""The flight control's per-frame numeric core: the roll/pitch/yaw PID cascade and the mixer.

PX4's pattern, "a pure control law wrapped by a thin module": :func:`control_step`
is what :meth:`firmware_model.modules.flight_control.FlightControl.run` does after
the throttle and the heading hold -- AeroQuad's rate PIDs (rate mode) or angle PIDs
feeding the attitude-gyro PIDs, the yaw-rate clamp and PID, ``inFlight``, the Quad
mixer and ``processMinMaxCommand`` -- written over one ``float64`` array so that a
compiler (numba, chosen by whoever builds the firmware) runs it in one call.  Each PID
is :func:`firmware_model.lib.pid.update_pid` (double-precision timestamps) on seven
slots; the mixer is :func:`firmware_model.lib.mixer.motor_outputs` for an armed
vehicle.  The same operations in the same order as the readable code, so the two are
equal bit for bit (tests/perf/test_fw_laws.py); the readable code stays the reference.

Semantics checked against Python's: ``int()`` of a finite float truncates toward
zero in both (a non-finite axis command raises ``ValueError`` here, as ``int()``
does); ``min``/``max`` are written as the comparisons CPython's builtins make.
"""
from __future__ import annotations

import math

#: the cascade's PIDs in slot order (FlightControl.pid names)
PID_NAMES = ("rate_roll", "rate_pitch", "att_roll", "att_pitch", "att_gyro_roll", "att_gyro_pitch",
             "yaw")
#: per PID: integrated_error, last_measurement, previous_time_us, P, I, D, windup guard
PID_SLOTS = 7
INTEG, LAST, PREV, KP, KI, KD, GUARD = range(PID_SLOTS)
RATE_ROLL, RATE_PITCH, ATT_ROLL, ATT_PITCH, ATT_GYRO_ROLL, ATT_GYRO_PITCH, YAW = (
    k * PID_SLOTS for k in range(len(PID_NAMES)))
MIX = len(PID_NAMES) * PID_SLOTS     # 16: per motor (throttle, pitch, roll, yaw) signs
MOTORS = 4
MIN_ARMED = MIX + 4 * MOTORS          # limits: minArmedThrottle, max, low-stick threshold
MAX_US = MIN_ARMED + 1
LOW_STICK = MIN_ARMED + 2
YAW_DIR = MIN_ARMED + 3               # MOT_YAW_DIR
NOW = YAW_DIR + 1                     # in: micros() of the frame
IN_FLIGHT = NOW + 1                   # in/out: AeroQuad inFlight (1.0 / 0.0)
RATES = IN_FLIGHT + 1                 # in: 1.0 rate mode (SP_A, SP_B body rates), 0.0 angles
SP_A = RATES + 1                      # in: roll rate or roll angle setpoint
SP_B = SP_A + 1                       # in: pitch rate or pitch angle setpoint (FRD, nose up +)
ROLL = SP_B + 1                       # in: estimated roll, pitch (rad)
PITCH = ROLL + 1
GYRO = PITCH + 1                      # in: 3 body rates (rad/s)
YAW_RATE = GYRO + 3                   # in: yaw-rate setpoint incl. the heading hold (unclamped)
THROTTLE = YAW_RATE + 1               # in: throttle flown (µs, whole)
STICK = THROTTLE + 1                  # in: the throttle stick for the low-stick rule (µs)
RATE_MODE = STICK + 1                 # in: flightMode == RATE (1.0 / 0.0)
CMD = RATE_MODE + 1                   # out: roll, pitch, yaw axis commands (µs, not truncated)
OUT = CMD + 3                         # out: 4 motor pulses (µs, whole)
LEN = OUT + MOTORS


def control_step(b):
    """One armed frame of the cascade and mixer; see the module docstring for the slots."""

    def pid(b, o, target, measurement, now, in_flight):
        # update_pid, float64 timestamps
        dt_s = (now - b[o + PREV]) * 1.0e-6
        b[o + PREV] = now
        error = target - measurement
        if in_flight:
            if dt_s > 0.0:
                b[o + INTEG] += error * dt_s
        else:
            b[o + INTEG] = 0.0
        guard = b[o + GUARD]
        if b[o + INTEG] > guard:
            b[o + INTEG] = guard
        elif b[o + INTEG] < -guard:
            b[o + INTEG] = -guard
        if dt_s > 0.0:
            d_term = b[o + KD] * (measurement - b[o + LAST]) / (dt_s * 100.0)
        else:
            d_term = 0.0
        b[o + LAST] = measurement
        return b[o + KP] * error + b[o + KI] * b[o + INTEG] + d_term

    now = b[NOW]
    in_flight = b[IN_FLIGHT] != 0.0
    gx, gy, gz = b[GYRO], b[GYRO + 1], b[GYRO + 2]
    if b[RATES] != 0.0:
        roll_cmd = pid(b, RATE_ROLL, b[SP_A], gx, now, in_flight)
        pitch_cmd = pid(b, RATE_PITCH, -b[SP_B], -gy, now, in_flight)
    else:
        roll_rate = pid(b, ATT_ROLL, b[SP_A], b[ROLL], now, in_flight)
        pitch_rate = pid(b, ATT_PITCH, -b[SP_B], -b[PITCH], now, in_flight)
        roll_cmd = pid(b, ATT_GYRO_ROLL, roll_rate, gx, now, in_flight)
        pitch_cmd = pid(b, ATT_GYRO_PITCH, pitch_rate, -gy, now, in_flight)
    yaw_rate = b[YAW_RATE]
    yaw_rate = yaw_rate if yaw_rate < math.pi else math.pi          # min(math.pi, yaw_rate)
    yaw_rate = yaw_rate if yaw_rate > -math.pi else -math.pi        # max(-math.pi, ...)
    yaw_cmd = pid(b, YAW, yaw_rate, gz, now, in_flight)
    throttle = b[THROTTLE]
    if throttle > b[MIN_ARMED]:
        in_flight = True                                            # stays true until disarm
    b[IN_FLIGHT] = 1.0 if in_flight else 0.0
    b[CMD], b[CMD + 1], b[CMD + 2] = roll_cmd, pitch_cmd, yaw_cmd
    # mixer.mix: int motorAxisCommand* (truncation toward zero)
    if not (math.isfinite(roll_cmd) and math.isfinite(pitch_cmd) and math.isfinite(yaw_cmd)):
        raise ValueError("cannot convert a non-finite axis command to an integer")
    r = float(int(roll_cmd))
    p = float(int(pitch_cmd))
    y = float(int(yaw_cmd)) * b[YAW_DIR]
    top = 0.0
    for k in range(MOTORS):
        o = MIX + 4 * k
        v = b[o] * throttle + b[o + 1] * p + b[o + 2] * r + b[o + 3] * y
        b[OUT + k] = v
        if k == 0 or v > top:                                       # max(motors_us)
            top = v
    # mixer.apply_limits
    max_us = b[MAX_US]
    excess = top - max_us if top > max_us else 0.0
    lo = b[MIN_ARMED]
    hi = max_us
    if b[STICK] < b[LOW_STICK] and not (in_flight and b[RATE_MODE] != 0.0):
        hi = b[MIN_ARMED]
    for k in range(MOTORS):
        v = b[OUT + k] - excess
        b[OUT + k] = lo if v < lo else (hi if v > hi else v)


class PidSlot:
    """A :class:`~firmware_model.lib.pid.PidState` whose three fields live in the law's buffer.

    ``update_pid``, ``zero_integral`` and every reader work on it unchanged."""

    __slots__ = ("_m", "_o")

    def __init__(self, m: memoryview, offset: int) -> None:
        self._m = m
        self._o = offset

    @property
    def integrated_error(self) -> float:
        return self._m[self._o + INTEG]

    @integrated_error.setter
    def integrated_error(self, v: float) -> None:
        self._m[self._o + INTEG] = v

    @property
    def last_measurement(self) -> float:
        return self._m[self._o + LAST]

    @last_measurement.setter
    def last_measurement(self, v: float) -> None:
        self._m[self._o + LAST] = v

    @property
    def previous_time_us(self) -> float:
        return self._m[self._o + PREV]

    @previous_time_us.setter
    def previous_time_us(self, v: float) -> None:
        self._m[self._o + PREV] = v

    def __repr__(self) -> str:
        return (f"PidState(integrated_error={self.integrated_error!r}, "
                f"last_measurement={self.last_measurement!r}, "
                f"previous_time_us={self.previous_time_us!r})")
