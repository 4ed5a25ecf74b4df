"""The flight control's per-frame numeric core: altitude hold, heading hold, the PID cascade, the mixer.

PX4's pattern, "a pure control law wrapped by a thin module": :func:`control_step`
is :meth:`firmware_model.modules.flight_control.FlightControl.run` for an armed
vehicle -- the altitude hold's throttle (``alt`` and ``zdamp`` PIDs), the heading hold
(fcsim's: captured at release of the yaw stick), AeroQuad's rate PIDs (rate mode) or
angle PIDs feeding the attitude-gyro PIDs, the yaw-rate clamp and PID, ``inFlight``,
the Quad mixer and ``processMinMaxCommand``, then (``LEARN``) one frame of the hover
throttle's learning (:meth:`firmware_model.modules.hover.HoverThrottle.learn`) -- written
over one ``float64`` array so
that a compiler (numba, chosen by whoever builds the firmware) runs a frame in one
call.  AeroQuad's timed heading capture (``HDG_CAPTURE_MS`` > 0) stays in Python: the
module then passes the throttle and the heading correction in (``THR_MODE`` and
``HDG_MODE`` 0).  Each PID is :func:`firmware_model.lib.pid.update_pid` (double-precision
timestamps) on seven slots; the mixer is :func:`firmware_model.lib.mixer.motor_outputs`.
The same operations in the same order as the readable code, so the two are equal bit
for bit (tests/firmware/test_control_law.py, tests/perf/test_fw_laws.py); the readable
code stays the reference.

Semantics checked against Python's: ``int()`` of a finite float truncates toward
zero in both (a non-finite axis command raises ``ValueError`` here, as ``int()``
does); ``min``/``max`` are written as the comparisons CPython's builtins make; float
``%``, ``math.degrees`` and ``math.radians`` are CPython's in numba (tested).  Motor
sums are exact while the truncated axis commands stay below 2**53 µs.
"""
from __future__ import annotations

import math

import numpy as np

from firmware_model.lib.rc import ANGLE_RAD_PER_US as ANGLE_PER_US
from firmware_model.lib.rc import MIDCOMMAND_US
from firmware_model.lib.rc import RATE_RAD_S_PER_US as RATE_PER_US

MID_US = float(MIDCOMMAND_US)
#: the cascade's PIDs in slot order (FlightControl.pid names)
PID_NAMES = ("rate_roll", "rate_pitch", "att_roll", "att_pitch", "att_gyro_roll", "att_gyro_pitch",
             "yaw", "alt", "zdamp", "heading")
#: per PID: integrated_error, last_measurement, previous_time_us, P, I, D, windup guard
PID_SLOTS = 7
INTEG, LAST, PREV, KP, KI, KD, GUARD = range(PID_SLOTS)
RATE_ROLL, RATE_PITCH, ATT_ROLL, ATT_PITCH, ATT_GYRO_ROLL, ATT_GYRO_PITCH, YAW, ALT, ZDAMP, HEADING = (
    k * PID_SLOTS for k in range(len(PID_NAMES)))
MIX = len(PID_NAMES) * PID_SLOTS     # 16: per motor (throttle, pitch, roll, yaw) signs
MOTORS = 4
MIN_ARMED = MIX + 4 * MOTORS          # limits: minArmedThrottle, max, low-stick threshold
MAX_US = MIN_ARMED + 1
LOW_STICK = MIN_ARMED + 2
YAW_DIR = MIN_ARMED + 3               # MOT_YAW_DIR
ALT_LIMIT = YAW_DIR + 1               # ALT_LIMIT_US
THR_MAX = ALT_LIMIT + 1               # THR_MAX
# the per-frame inputs, contiguous from NOW to HOLD (FlightControl writes them in one
# struct.pack_into), then the outputs, contiguous from IN_FLIGHT (read in one unpack_from)
NOW = THR_MAX + 1                     # in: micros() of the frame
RATES = NOW + 1                       # in: 1.0 rate mode (SP_A, SP_B body rates), 0.0 angles
SP_A = RATES + 1                      # in: roll rate or roll angle setpoint
SP_B = SP_A + 1                       # in: pitch rate or pitch angle setpoint (FRD, nose up +)
ROLL = SP_B + 1                       # in: estimated roll, pitch (rad)
PITCH = ROLL + 1
GYRO = PITCH + 1                      # in: 3 body rates (rad/s)
YAW_RATE = GYRO + 3                   # in: yaw-rate setpoint (+ the heading hold with HDG_MODE 0), unclamped
STICK_SET = YAW_RATE + 1              # in: 0.0 when no stick is given: the low-stick rule sees THROTTLE
STICK = STICK_SET + 1                 # in: the throttle stick for the low-stick rule (µs)
RATE_MODE = STICK + 1                 # in: flightMode == RATE (1.0 / 0.0)
THR_MODE = RATE_MODE + 1              # in: 1.0 the altitude hold computes THROTTLE (out), 0.0 given
ALT_SP = THR_MODE + 1                 # in: altitude target (m), climb target (m/s)
CLIMB_SP = ALT_SP + 1
HEIGHT = CLIMB_SP + 1                 # in: estimated height (m), climb (m/s)
CLIMB = HEIGHT + 1
BASE = CLIMB + 1                      # in: the learnt hover throttle or ALT_HOVER_US (µs)
HDG_MODE = BASE + 1                   # in: 1.0 fcsim's heading hold here, 0.0 off or already in YAW_RATE
HDG = HDG_MODE + 1                    # in: heading measured (rad)
YAW_SP_SET = HDG + 1                  # in: 1.0 when a heading target (YAW_SP) is given
YAW_SP = YAW_SP_SET + 1
YAW_STICK = YAW_SP + 1                # in: the yaw-rate setpoint the dead band looks at (rad/s)
LEARN = YAW_STICK + 1                 # in: 1.0 learn the hover throttle (HOVER) this frame when in flight
LEARN_DT = LEARN + 1                  # in: the frame's dt (s) for the learning's low-pass
IN_FLIGHT = LEARN_DT + 1              # in/out: AeroQuad inFlight (1.0 / 0.0)
THROTTLE = IN_FLIGHT + 1              # in (THR_MODE 0) or out: throttle flown (µs, whole)
HOLD_SET = THROTTLE + 1               # in/out: 1.0 when HOLD holds a captured heading
HOLD = HOLD_SET + 1                   # in/out: the held heading (rad)
HOVER = HOLD + 1                      # in/out: HoverThrottle.value_us (µs), learnt with LEARN
CMD = HOVER + 1                       # out: roll, pitch, yaw axis commands (µs, not truncated)
OUT = CMD + 3                         # out: 4 motor pulses (µs, whole)
# fcsim's ALT_HOLD program (FlightControl.fly_alt_hold): the setpoint from the sticks in the
# law's call.  Its outputs follow OUT (one unpack_from IN_FLIGHT..SPO_ALT), then its settings,
# written once per program, then its per-frame inputs (one pack_into PROG..P_HOVER); the law
# copies those into the slots above and clears PROG, so a call without them flies as before
SPO_ROLL = OUT + MOTORS               # out: the setpoint's roll, pitch angles (rad), yaw rate
SPO_PITCH = SPO_ROLL + 1              # (rad/s), climb (m/s) and altitude target (m)
SPO_YAW_RATE = SPO_PITCH + 1
SPO_CLIMB = SPO_YAW_RATE + 1
SPO_ALT = SPO_CLIMB + 1
THR_INT = SPO_ALT + 1                 # out: THROTTLE and the OUT pulses as int64 (the slots'
OUT_INT = THR_INT + 1                 # bytes; the program's unpack reads them as Python ints)
ALT_SET = OUT_INT + MOTORS            # in/out: 1.0 when ALT_TARGET holds the altitude target (m);
ALT_TARGET = ALT_SET + 1              # FlightControl.altitude_target_m, the program updates it
P_HDG_MODE = ALT_TARGET + 1             # settings: HDG_MODE (HDG_HOLD), LEARN, the frame's dt (s),
P_LEARN = P_HDG_MODE + 1              # the tilt limit (rad), ALT_RATE_M_S
P_DT = P_LEARN + 1
P_MAX_TILT = P_DT + 1
P_ALT_RATE = P_MAX_TILT + 1
PROG = P_ALT_RATE + 1                 # in: the program to run this call (the law clears it), 0.0 none
PROG_ALT_HOLD, PROG_ATTITUDE, PROG_RATE = 1.0, 2.0, 3.0
P_NOW = PROG + 1                      # in: NOW, ROLL, PITCH, GYRO (3), HDG, HEIGHT, CLIMB
P_ROLL = P_NOW + 1
P_PITCH = P_ROLL + 1
P_GYRO = P_PITCH + 1
P_HDG = P_GYRO + 3
P_HEIGHT = P_HDG + 1
P_CLIMB = P_HEIGHT + 1
P_STICKS = P_CLIMB + 1                # in: the roll, pitch, yaw, throttle commands (µs)
P_BASE = P_STICKS + 4                 # in: BASE and HOVER (IN_FLIGHT, HOLD_SET, HOLD, ALT_* in place)
LEN = P_BASE + 1
#: the per-frame inputs NOW..HOVER and the outputs IN_FLIGHT..OUT+3, as struct formats
INPUTS_FORMAT = f"@{HOVER + 1 - NOW}d"
OUTPUTS_FORMAT = f"@{SPO_ROLL - IN_FLIGHT}d"
#: the program's settings, per-frame inputs and outputs (with the setpoint's), as struct formats
PROGRAM_SETTINGS_FORMAT = f"@{PROG - P_HDG_MODE}d"
PROGRAM_INPUTS_FORMAT = f"@{LEN - PROG}d"
#: (the outputs from IN_FLIGHT: HOVER, SPO_*, then OUT_INT as int64; the rest skipped: FlightControl
#: reads in_flight, the held heading, CMD and THR_INT from their slots)
PROGRAM_OUTPUTS_FORMAT = (f"@{8 * (HOVER - IN_FLIGHT)}xd{8 * (SPO_ROLL - CMD)}x{THR_INT - SPO_ROLL}d"
                          f"8x{MOTORS}q")
#: fcsim ALT_HOLD's stick dead band round centre (µs)
ALT_STICK_DEADBAND_US = 90

#: the hover throttle's learning (firmware_model.modules.hover.HoverThrottle.learn): the low-pass
#: time constant, the climb and tilt beyond which a frame is not hovering, the learnt range (µs)
LEARN_TC_S = 10.0
LEARN_MAX_CLIMB_M_S = 0.25
LEARN_MAX_TILT_RAD = 0.1
HOVER_MIN_US, HOVER_MAX_US = 1100.0, 1800.0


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

    kind = b[PROG]
    if kind != 0.0:
        # a mode's setpoint from the sticks (stick_setpoint): PROG_ALT_HOLD fcsim's ALT_HOLD
        # (AltHoldMode.run: attitude sticks, then hold_altitude), PROG_ATTITUDE / PROG_RATE
        # StickMode.run with the throttle stick flown as given (then FlightControl._throttle's min)
        b[PROG] = 0.0
        b[NOW], b[ROLL], b[PITCH], b[HDG], b[HEIGHT], b[CLIMB] = (
            b[P_NOW], b[P_ROLL], b[P_PITCH], b[P_HDG], b[P_HEIGHT], b[P_CLIMB])
        b[GYRO], b[GYRO + 1], b[GYRO + 2] = b[P_GYRO], b[P_GYRO + 1], b[P_GYRO + 2]
        b[BASE] = b[HOVER] = b[P_BASE]
        b[STICK_SET], b[YAW_SP_SET], b[YAW_SP] = 1.0, 0.0, 0.0
        b[HDG_MODE], b[LEARN], b[LEARN_DT] = b[P_HDG_MODE], b[P_LEARN], b[P_DT]
        stick = b[P_STICKS + 3]
        yaw_rate = (b[P_STICKS + 2] - MID_US) * RATE_PER_US
        if kind == PROG_RATE:
            b[RATES] = b[RATE_MODE] = 1.0
            sp_a = (b[P_STICKS] - MID_US) * RATE_PER_US
            sp_b = -((b[P_STICKS + 1] - MID_US) * RATE_PER_US)
        else:
            b[RATES] = b[RATE_MODE] = 0.0
            limit = b[P_MAX_TILT]
            a = (b[P_STICKS] - MID_US) * ANGLE_PER_US
            a = a if a < limit else limit
            sp_a = a if a > -limit else -limit
            a = -((b[P_STICKS + 1] - MID_US) * ANGLE_PER_US)
            a = a if a < limit else limit
            sp_b = a if a > -limit else -limit
        if kind == PROG_ALT_HOLD:
            b[THR_MODE] = 1.0
            if stick > MID_US + ALT_STICK_DEADBAND_US:
                climb_sp = b[P_ALT_RATE]
            elif stick < MID_US - ALT_STICK_DEADBAND_US:
                climb_sp = -b[P_ALT_RATE]
            else:
                climb_sp = 0.0
            if b[ALT_SET] == 0.0:
                b[ALT_SET], b[ALT_TARGET] = 1.0, b[HEIGHT]
            alt_sp = b[ALT_TARGET] + climb_sp * b[P_DT]
            b[ALT_TARGET] = alt_sp
        else:
            b[THR_MODE] = b[ALT_SET] = 0.0                  # altitude_target_m = None
            climb_sp = alt_sp = 0.0
            thr_max = b[THR_MAX]
            b[THROTTLE] = thr_max if thr_max < stick else stick   # min(stick, THR_MAX)
        b[SP_A], b[SP_B], b[YAW_RATE], b[YAW_STICK], b[STICK] = sp_a, sp_b, yaw_rate, yaw_rate, stick
        b[ALT_SP], b[CLIMB_SP] = alt_sp, climb_sp
        b[SPO_ROLL], b[SPO_PITCH], b[SPO_YAW_RATE], b[SPO_CLIMB], b[SPO_ALT] = (
            sp_a, sp_b, yaw_rate, climb_sp, alt_sp)
    now = b[NOW]
    in_flight = b[IN_FLIGHT] != 0.0
    if b[THR_MODE] != 0.0:
        # FlightControl._throttle, altitude hold
        lim = b[ALT_LIMIT]
        alt = pid(b, ALT, b[ALT_SP], b[HEIGHT], now, in_flight)
        damp = pid(b, ZDAMP, b[CLIMB_SP], b[CLIMB], now, in_flight)
        alt = alt if alt < lim else lim
        alt = alt if alt > -lim else -lim
        damp = damp if damp < lim else lim
        damp = damp if damp > -lim else -lim
        thr = b[BASE] + alt + damp
        thr_max = b[THR_MAX]
        thr = thr if thr < thr_max else thr_max
        thr = thr if thr > 1000.0 else 1000.0
        b[THROTTLE] = float(int(thr))
    throttle = b[THROTTLE]
    add = 0.0
    if b[HDG_MODE] != 0.0:
        # FlightControl._heading_hold without AeroQuad's timed capture
        yaw = b[HDG]
        hold = True
        target = 0.0
        if b[YAW_SP_SET] == 0.0:
            if throttle <= 1100.0 or abs(b[YAW_STICK]) > 25 * 0.005:
                b[HOLD], b[HOLD_SET] = yaw, 1.0             # re-capture, zero_integral(heading, now)
                b[HEADING + INTEG] = 0.0
                b[HEADING + PREV] = now
                hold = False
            else:
                if b[HOLD_SET] == 0.0:
                    b[HOLD], b[HOLD_SET] = yaw, 1.0
                target = b[HOLD]
        else:
            target = b[YAW_SP]
            b[HOLD], b[HOLD_SET] = target, 1.0
        if hold:
            err_deg = math.degrees((target - yaw + math.pi) % (2.0 * math.pi) - math.pi)
            if not abs(err_deg) < 0.25:
                add = math.radians(pid(b, HEADING, 0.0, -err_deg, now, in_flight))
    gx, gy, gz = b[GYRO], b[GYRO + 1], b[GYRO + 2]
    if b[RATES] != 0.0:
        roll_cmd = pid(b, RATE_ROLL, b[SP_A], gx, now, in_flight)
        pitch_cmd = pid(b, RATE_PITCH, -b[SP_B], -gy, now, in_flight)
    else:
        roll_rate = pid(b, ATT_ROLL, b[SP_A], b[ROLL], now, in_flight)
        pitch_rate = pid(b, ATT_PITCH, -b[SP_B], -b[PITCH], now, in_flight)
        roll_cmd = pid(b, ATT_GYRO_ROLL, roll_rate, gx, now, in_flight)
        pitch_cmd = pid(b, ATT_GYRO_PITCH, pitch_rate, -gy, now, in_flight)
    yaw_rate = b[YAW_RATE] + add
    yaw_rate = yaw_rate if yaw_rate < math.pi else math.pi          # min(math.pi, yaw_rate)
    yaw_rate = yaw_rate if yaw_rate > -math.pi else -math.pi        # max(-math.pi, ...)
    yaw_cmd = pid(b, YAW, yaw_rate, gz, now, in_flight)
    if throttle > b[MIN_ARMED]:
        in_flight = True                                            # stays true until disarm
    b[IN_FLIGHT] = 1.0 if in_flight else 0.0
    if b[LEARN] != 0.0 and in_flight:
        # HoverThrottle.learn (tilt: max(abs(roll), abs(pitch)) as the builtins compare)
        climb = b[CLIMB]
        tilt = abs(b[ROLL])
        tp = abs(b[PITCH])
        if tp > tilt:
            tilt = tp
        if not (abs(climb) > LEARN_MAX_CLIMB_M_S or tilt > LEARN_MAX_TILT_RAD):
            h = b[HOVER]
            v = h + (throttle - h) * (b[LEARN_DT] / LEARN_TC_S)
            v = v if v > HOVER_MIN_US else HOVER_MIN_US             # max(1100.0, v)
            b[HOVER] = v if v < HOVER_MAX_US else HOVER_MAX_US      # min(1800.0, ...)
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
    stick = b[STICK] if b[STICK_SET] != 0.0 else throttle
    if stick < b[LOW_STICK] and not (in_flight and b[RATE_MODE] != 0.0):
        hi = b[MIN_ARMED]
    whole = b.view(np.int64)
    whole[THR_INT] = int(throttle)
    for k in range(MOTORS):
        v = b[OUT + k] - excess
        b[OUT + k] = v = lo if v < lo else (hi if v > hi else v)
        whole[OUT_INT + k] = int(v)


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
