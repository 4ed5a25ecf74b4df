"""The fast loop's numeric chain in one call: the IMU law, the DCM law, then the control program.

ArduCopter's fast loop runs the IMU update, the attitude estimate and the rate controller back
to back; AeroQuad's 100 Hz task measureCriticalSensors, calculateKinematics and
processFlightControl.  :func:`chain_step` runs :func:`~firmware_model.lib.imu_law.imu_step`,
:func:`~firmware_model.lib.dcm_law.dcm_step` and (when asked) the control law's program
(:func:`~firmware_model.lib.control_law.control_step`) over ONE ``float64`` buffer whose three
parts ARE the three laws' buffers (the modules hold views of it, firmware_model/firmware.py),
handing the IMU's outputs to the DCM's inputs and the DCM's to the program's inside the call,
the values the modules hand over in Python (gyro and filtered accel; roll, pitch, the gyro and,
unless a heading is given, the yaw), so the three laws compute bit for bit what their
separate calls compute (tests/perf/test_chain11_*.py).

The caller packs what only it knows first: the IMU's mean kinds (G_INT, A_INT) and constants,
the DCM's dt and
magnetometer (DT..MAG, with HDG 0.0, STEP 1.0, as ``DcmLaw.step_field`` packs them) and, for
the program, its inputs but roll, pitch and the gyro (``PROG`` .. ``P_BASE``), then
:data:`CTL_RUN` 1.0 and :data:`CTL_HDG` (1.0: ``P_HDG`` holds the heading to fly; 0.0: the
DCM's yaw).  The call clears :data:`CTL_RUN`; the program runs only when the DCM's quaternion
norm is > 0 and finite (otherwise the estimator's step raises before the control task runs).

The callees are plain functions: a compiling hook must make them callable from the compiled
chain (``CALLEES``; fcsim/firmware_jit.py registers them with numba).
"""
from __future__ import annotations

from firmware_model.lib import control_law as CL
from firmware_model.lib import dcm_law as DL
from firmware_model.lib import imu_law as IL
from firmware_model.lib.control_law import control_step
from firmware_model.lib.dcm_law import dcm_step
from firmware_model.lib.imu_law import imu_step

IMU = 0                      # IL.LEN: the IMU law's buffer
DCM = IMU + IL.LEN           # DL.LEN: the DCM law's buffer
CTL = DCM + DL.LEN           # CL.LEN: the control law's buffer
CTL_RUN = CTL + CL.LEN       # 1: in: 1.0 run the control program after the DCM (cleared by the call)
CTL_HDG = CTL_RUN + 1        # 1: in: 1.0 P_HDG holds the heading; 0.0 the DCM's yaw is flown
LEN = CTL_HDG + 1

#: the laws chain_step calls (a compiler must compile them as its callees)
CALLEES = (imu_step, dcm_step, control_step)

_INF = float("inf")


def chain_step(b, gyro_acc, accel_acc):
    """The drivers' sums in, the IMU law, the DCM law, and with ``b[CTL_RUN]`` the control
    program; returns the IMU sample's five tuples, then the DCM's ``(q, euler, norm)`` (as the
    laws return them).

    ``gyro_acc``, ``accel_acc``: the drivers' int64 accumulators (three body-axis sums, then the
    count: the bus engine's FIFO slots), read into the IMU law's G_SUM..A_N and zeroed, as
    ``ImuModule.run_frame`` packs and resets them (G_INT, A_INT, the constants: the caller's)."""
    for i in range(3):
        b[IMU + IL.G_SUM + i] = gyro_acc[i]
        b[IMU + IL.A_SUM + i] = accel_acc[i]
    b[IMU + IL.G_N] = gyro_acc[3]
    b[IMU + IL.A_N] = accel_acc[3]
    for i in range(4):
        gyro_acc[i] = 0
        accel_acc[i] = 0
    gyro, accel, filtered, gyro_raw, accel_raw = imu_step(b[IMU:DCM])
    d = b[DCM:CTL]
    for i in range(3):
        d[DL.GYRO + i] = b[IMU + IL.GYRO + i]
        d[DL.ACCEL + i] = b[IMU + IL.FILTERED + i]
    q, euler, n = dcm_step(d)
    if b[CTL_RUN] != 0.0:
        b[CTL_RUN] = 0.0
        if 0.0 < n < _INF:
            c = b[CTL:CTL_RUN]
            c[CL.P_ROLL] = d[DL.EULER]
            c[CL.P_PITCH] = d[DL.EULER + 1]
            if b[CTL_HDG] == 0.0:
                c[CL.P_HDG] = d[DL.EULER + 2]
            for i in range(3):
                c[CL.P_GYRO + i] = d[DL.GYRO + i]
            control_step(c)
    return gyro, accel, filtered, gyro_raw, accel_raw, q, euler, n


#: the buffers chain_step takes (a compiler's signature): its own, the gyro's and the accel's
#: accumulators
chain_step.law_buffers = ("float64", "int64", "int64")
