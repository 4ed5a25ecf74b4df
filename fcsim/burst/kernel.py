"""The compiled half of :class:`fcsim.burst.frame.FrameBurst`: one call per frame.

Between two PWM updates a frame's main-loop passes depend only on the plant state, the pulses
and the pass schedule, so one call can do what the per-pass loop of ``Simulation.step_frame``
does for the simulated side of every pass: advance the plant to the pass's instant
(``fcsim.plant.vehicle._advance_buf``), take its IMU view (``_imu_view_buf``), rotate it into
each chip's axes and run the ADXL345's and the ITG-3200's ``sample`` logic -- the first-order
low-pass, the output-data-rate timing, a draw from the chip's pre-drawn noise block, the
quantisation and saturation -- writing, per pass, a "new sample" flag and the six data-register
bytes of each chip.  The magnetometer's inputs are handed back per pass (a conversion lands at
most once per 100 ms; the chip object measures it itself).

The arithmetic is that of ``Adxl345Chip.sample`` / ``Itg3200Chip.sample`` written out on the
same IEEE doubles in the same order (numba compiles without fastmath, and ``math.exp`` is the
same libm), so the bytes are identical (tests/perf/test_frame_burst.py).  Times are integer µs
(int64) as in the chips; ``floor`` is taken on doubles and saturated before the conversion to an
integer (Python's ``math.floor`` gives an unbounded int, numba's would overflow).  A NaN or
infinite value to be quantised stops the burst at that pass (Python's ``floor`` raises there).

Layouts (written by ``FrameBurst``):

* ``ist`` row 2 (:data:`CTL_ROW`) int64: plant time µs (in/out), plant step µs, frame start µs,
  frame µs, passes, delay-ring head (in/out), passes completed (out), stop reason (out: 0 none,
  1 NaN, 2 infinite), the chip that stopped (out: 0 accel, 1 gyro), lay (in: 1 = on a frame
  that completes, leave the chips' registers as the frame's last pass leaves them and hand back
  every pass's data-register bytes, see :func:`_lay_registers`), noise ok (out: 1 when both
  chips' noise blocks last another frame from where this one left their cursors), then (out
  with ``lay``) from :data:`C_SUM_A` the accel's and from :data:`C_SUM_G` the gyro's three
  sums over the passes of the signed 16-bit words those bytes hold, in register order (the
  ADXL345's little-endian, the ITG-3200's big-endian), as a FIFO's accumulator would total them.
* ``ist`` rows 0, 1 int64 (:data:`I_LEN`), ``fst`` rows 0, 1 float64 (:data:`F_LEN`): the accel's
  and the gyro's low-pass, timing, scale and noise-cursor state (slots below).
* ``fst`` row 2 (:data:`MOUNT_ROW`): for accel, gyro, mag, the chip axes' (body axis, sign) pairs;
  rows 3 … 3 + passes − 1 (out, from :data:`MAG_ROW`): the magnetometer's input per pass (chip axes).
* ``noise`` float64: the accel's noise block, then the gyro's (each chip's block starts at its
  ``I_NOISE_BASE``; its cursor ``I_NOISE_I`` counts from there as ``GaussianBlock._i`` does).
* ``out`` uint8 (passes × 14): accel flag + 6 bytes (DATAX0..DATAZ1, little-endian), gyro flag
  + 6 bytes (GYRO_XOUT_H..GYRO_ZOUT_L, big-endian) of the pass's new sample.
* ``held`` uint8 (2 × 6·passes, out with ``lay``): per chip (accel, gyro), its six data-register
  bytes as they stand at each pass, end to end (the last new sample's up to the pass, or the
  registers' bytes before the frame).
* ``aregs``, ``gregs`` uint8 (256): the accel's and the gyro's register files (views of the
  chips' bytearrays), written only with ``lay``.
* ``fifo`` int64: the bus's FIFO block (``SimI2cBus.fifo_block``).  With ``lay`` and a chip's
  FIFO offset set in the control row (from :data:`C_FIFO_A` / :data:`C_FIFO_G`, -1: none) its
  word totals are added into that accumulator in its axis order and its count moved on (what
  the driver's ``add_passes`` of those totals would do), and with its clear mask set (from
  :data:`C_CLEAR_A` / :data:`C_CLEAR_G`, -1: none) its status register is ANDed with it (the
  data-ready clear of the frame's last read): the stamped frames' serve without Python.
"""
from __future__ import annotations

import math

import numpy as np

from fcsim.plant import jit_kernel
from fcsim.plant import vehicle as _vehicle
from fcsim.plant.jit_kernel import kernel_jit
from fcsim.plant import layout as _L
from fcsim.plant.vehicle import _B_VIEW, _B_X


def _inlined(fn):
    """The plant's compiled helper ``fn`` (a view of the plant buffer: ``_advance_buf``,
    ``_imu_view_buf``) compiled again as the burst's own inlined, runtime-free helper (see
    :mod:`fcsim.plant.jit_kernel`): the same source, so the same arithmetic, without the
    reference counting of its buffer slices at every pass.  Not cached on its own (numba would
    file it under the plant's function): the burst kernel's cache holds it inlined."""
    py = getattr(fn, "py_func", None)
    if py is None or not jit_kernel._supported():
        return fn
    import numba
    return numba.njit(error_model="numpy", _nrt=False, forceinline=True)(py)


_advance_buf = _inlined(_vehicle._advance_buf)
_imu_view_buf = _inlined(_vehicle._imu_view_buf)

# control slots
(C_PLANT_US, C_DT_US, C_START_US, C_FRAME_US, C_PASSES, C_HEAD, C_DONE, C_STOP, C_STOP_CHIP, C_LAY,
 C_NOISE_OK, C_SUM_A, C_SUM_G, C_FIFO_A, C_FIFO_G, C_CLEAR_A, C_CLEAR_G) = (
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 14, 17, 18, 19, 20)
C_LEN = 21
STOP_NONE, STOP_NAN, STOP_INF = 0, 1, 2
# per-chip int64 slots
(I_LPF_T_SET, I_LPF_T_US, I_LPF_DT_US, I_NEXT_SET, I_NEXT_US, I_PERIOD_US, I_NOISE_I, I_NOISE_BASE,
 I_ENABLED, I_FS_OK, I_CUTOFF_SET, I_SHIFT, I_LO, I_HI, I_KIND, I_REG_DATA, I_REG_STATUS,
 I_READY_BIT) = range(18)
I_LEN = 18
#: the width of ``ist``'s rows (the chips' slots and the control row's)
IST_WIDTH = max(I_LEN, C_LEN)
CTL_ROW = MOUNT_ROW = 2
MAG_ROW = 3
# per-chip float64 slots
F_CUTOFF_HZ, F_Y0, F_Y1, F_Y2, F_ALPHA, F_SIGMA, F_K, F_OFF0, F_OFF1, F_OFF2 = range(10)
F_LEN = 18                    # 10 used by a chip, 18 by the mount row
KIND_ADXL345, KIND_ITG3200 = 0, 1
OUT_COLS = 14
TWO_PI = 2.0 * math.pi
#: a state element at or above this magnitude (or a NaN) makes :func:`frame_burst` answer 0
#: ("possibly not finite"): below it, the sum of the state's elements (``Plant.state_finite``'s
#: dot with ones) cannot overflow for any state length below 1e8
STATE_SURE_BELOW = 1e300


@kernel_jit
def _chip_sample(ist, fst, c, noise, u0, u1, u2, t_us, out, k, col):
    """One chip's ``sample`` at ``t_us``; returns the stop reason (0: sampled or held)."""
    out[k, col] = 0
    if ist[c, I_LPF_T_SET] == 0 or ist[c, I_CUTOFF_SET] == 0:
        y0, y1, y2 = u0, u1, u2
    else:
        dt_us = t_us - ist[c, I_LPF_T_US]
        if dt_us != ist[c, I_LPF_DT_US]:
            ist[c, I_LPF_DT_US] = dt_us
            fst[c, F_ALPHA] = 1.0 - math.exp(-max(dt_us, 0) * 1e-6 * TWO_PI * fst[c, F_CUTOFF_HZ])
        a = fst[c, F_ALPHA]
        y0 = fst[c, F_Y0] + a * (u0 - fst[c, F_Y0])
        y1 = fst[c, F_Y1] + a * (u1 - fst[c, F_Y1])
        y2 = fst[c, F_Y2] + a * (u2 - fst[c, F_Y2])
    ist[c, I_LPF_T_SET] = 1
    ist[c, I_LPF_T_US] = t_us
    fst[c, F_Y0], fst[c, F_Y1], fst[c, F_Y2] = y0, y1, y2
    if ist[c, I_ENABLED] == 0:
        ist[c, I_NEXT_SET] = 0
        return STOP_NONE
    per = ist[c, I_PERIOD_US]
    if ist[c, I_NEXT_SET] != 0:
        nxt = ist[c, I_NEXT_US]
        if t_us < nxt:
            return STOP_NONE                 # between output samples the registers hold
    else:
        nxt = t_us
    ist[c, I_NEXT_SET] = 1
    ist[c, I_NEXT_US] = nxt + per if nxt + per > t_us else t_us + per
    kind = ist[c, I_KIND]
    if kind == KIND_ITG3200 and ist[c, I_FS_OK] == 0:
        for j in range(6):
            out[k, col + 1 + j] = 0
        out[k, col] = 1
        return STOP_NONE
    sigma = fst[c, F_SIGMA]
    if sigma > 0.0:
        i = ist[c, I_NOISE_I]                # FrameBurst made sure the block lasts the frame
        ist[c, I_NOISE_I] = i + 3
        i += ist[c, I_NOISE_BASE]
        n0, n1, n2 = noise[i], noise[i + 1], noise[i + 2]
    else:
        n0 = n1 = n2 = 0.0
    kk = fst[c, F_K]
    if kind == KIND_ADXL345:
        v0 = (y0 + fst[c, F_OFF0] + sigma * n0) * kk + 0.5
        v1 = (y1 + fst[c, F_OFF1] + sigma * n1) * kk + 0.5
        v2 = (y2 + fst[c, F_OFF2] + sigma * n2) * kk + 0.5
    else:
        v0 = (y0 + sigma * n0) * kk + 0.5
        v1 = (y1 + sigma * n1) * kk + 0.5
        v2 = (y2 + sigma * n2) * kk + 0.5
    lo, hi = ist[c, I_LO], ist[c, I_HI]
    for j in range(3):
        v = v0 if j == 0 else v1 if j == 1 else v2
        if v != v:
            return STOP_NAN
        if math.isinf(v):
            return STOP_INF
        f = math.floor(v)
        cnt = lo if f < lo else hi if f > hi else np.int64(f)
        if kind == KIND_ADXL345:
            w = (cnt << ist[c, I_SHIFT]) & 0xFFFF
            out[k, col + 1 + 2 * j] = w & 0xFF
            out[k, col + 2 + 2 * j] = w >> 8
        else:
            w = cnt & 0xFFFF
            out[k, col + 1 + 2 * j] = w >> 8
            out[k, col + 2 + 2 * j] = w & 0xFF
    out[k, col] = 1
    return STOP_NONE


@kernel_jit
def _lay_registers(ist, out, regs, c, passes, held):
    """Chip ``c``'s data registers pass by pass as the per-pass loop lays them (a pass's new
    sample's bytes, the data-ready bit set), handing back each pass's register bytes and the
    sums of their three signed words."""
    base, col = ist[c, I_REG_DATA], 7 * c
    little = ist[c, I_KIND] == KIND_ADXL345
    s0 = s1 = s2 = 0
    new = False
    for k in range(passes):
        if out[k, col] != 0:
            new = True
            for j in range(6):
                regs[base + j] = out[k, col + 1 + j]
        for j in range(6):
            held[c, 6 * k + j] = regs[base + j]
        for j in range(3):
            a, b = np.int64(regs[base + 2 * j]), np.int64(regs[base + 2 * j + 1])
            w = (b << 8) | a if little else (a << 8) | b
            if w >= 32768:
                w -= 65536
            if j == 0:
                s0 += w
            elif j == 1:
                s1 += w
            else:
                s2 += w
    if new:
        st = ist[c, I_REG_STATUS]
        regs[st] = regs[st] | ist[c, I_READY_BIT]
    at = C_SUM_A if c == 0 else C_SUM_G
    ctl = ist[CTL_ROW]
    ctl[at], ctl[at + 1], ctl[at + 2] = s0, s1, s2


@kernel_jit
def _fifo_add(ist, fifo, regs, c, passes):
    """With a FIFO offset set for chip ``c`` (:data:`C_FIFO_A` / :data:`C_FIFO_G` >= 0): its
    word totals (:data:`C_SUM_A` / :data:`C_SUM_G`) added into the FIFO accumulator in its axis
    order and its count moved on by ``passes``; with a clear mask (:data:`C_CLEAR_A` /
    :data:`C_CLEAR_G` >= 0) the status register ANDed with it (the last pass's read's clear)."""
    ctl = ist[CTL_ROW]
    o = ctl[C_FIFO_A] if c == 0 else ctl[C_FIFO_G]
    if o >= 0:
        at = C_SUM_A if c == 0 else C_SUM_G
        fifo[o] += ctl[at + fifo[o + 4]]
        fifo[o + 1] += ctl[at + fifo[o + 5]]
        fifo[o + 2] += ctl[at + fifo[o + 6]]
        fifo[o + 3] += passes
    m = ctl[C_CLEAR_A] if c == 0 else ctl[C_CLEAR_G]
    if m >= 0:
        st = ist[c, I_REG_STATUS]
        regs[st] = regs[st] & m


@kernel_jit
def state_sure(b):
    """1 when every element of the plant's state (``b``'s state slots) is below
    :data:`STATE_SURE_BELOW` in magnitude, else 0 (a NaN, an infinity or a huge value: ask
    ``Plant.state_finite``)."""
    for i in range(_B_X, _B_X + _L.X_LEN):
        if not abs(b[i]) < STATE_SURE_BELOW:       # (a NaN compares False)
            return 0
    return 1


@kernel_jit(inline=False)
def frame_burst(b, delay, ist, fst, noise, out, aregs, gregs, held, fifo):
    """Every pass of one frame on the simulated side (see the module's docstring).  Returns 1
    when every pass completed and every element of the plant's state after the last pass is
    below :data:`STATE_SURE_BELOW` in magnitude (so finite, and their sum too: what
    ``Plant.state_finite`` would answer), else 0 (stopped, or possibly not finite: ask)."""
    ctl, mounts = ist[CTL_ROW], fst[MOUNT_ROW]
    plant_us, dt_us, start, frame_us, passes = ctl[C_PLANT_US], ctl[C_DT_US], ctl[C_START_US], \
        ctl[C_FRAME_US], ctl[C_PASSES]
    head = ctl[C_HEAD]
    ctl[C_STOP] = STOP_NONE
    ctl[C_NOISE_OK] = 0
    v = _B_VIEW
    for k in range(passes):
        target = start + frame_us * (k + 1) // passes
        n = (target - plant_us + dt_us - 1) // dt_us
        if n > 0:
            head = _advance_buf(b, n, delay, head)
            plant_us += n * dt_us
        _imu_view_buf(b)
        for c in range(3):
            m = 6 * c
            for j in range(3):
                src = v + 3 * c + int(mounts[m + 2 * j])
                val = mounts[m + 2 * j + 1] * b[src]
                if j == 0:
                    u0 = val
                elif j == 1:
                    u1 = val
                else:
                    u2 = val
            if c == 0:
                stop = _chip_sample(ist, fst, 0, noise, u0, u1, u2, target, out, k, 0)
            elif c == 1:
                stop = _chip_sample(ist, fst, 1, noise, u0, u1, u2, target, out, k, 7)
            else:
                fst[MAG_ROW + k, 0], fst[MAG_ROW + k, 1], fst[MAG_ROW + k, 2] = u0, u1, u2
                stop = STOP_NONE
            if stop != STOP_NONE:
                ctl[C_STOP], ctl[C_STOP_CHIP] = stop, c
                ctl[C_PLANT_US], ctl[C_HEAD], ctl[C_DONE] = plant_us, head, k
                return 0
    ctl[C_PLANT_US], ctl[C_HEAD], ctl[C_DONE] = plant_us, head, passes
    if ctl[C_LAY] != 0:
        _lay_registers(ist, out, aregs, 0, passes, held)
        _lay_registers(ist, out, gregs, 1, passes, held)
        _fifo_add(ist, fifo, aregs, 0, passes)
        _fifo_add(ist, fifo, gregs, 1, passes)
    # whether the next frame's draws fit the blocks (the accel's ends where the gyro's begins)
    gyro_base = ist[1, I_NOISE_BASE]
    ok = 1
    if fst[0, F_SIGMA] > 0.0 and ist[0, I_NOISE_I] + 3 * passes > gyro_base:
        ok = 0
    if fst[1, F_SIGMA] > 0.0 and ist[1, I_NOISE_I] + 3 * passes > len(noise) - gyro_base:
        ok = 0
    ctl[C_NOISE_OK] = ok
    return state_sure(b)
