"""``chain_law.chain_step`` computes what the three laws' separate calls compute, bit for bit.

From a flight's chain buffer (ALT_HOLD at 400 Hz: real gains, filter taps, DCM matrix,
PID states), random frames (sums and counts, dt, with and without a magnetometer field,
sticks, heights, a heading given or the DCM's yaw, the program asked for or not) run two
ways on copies: the chain's one call, and the laws one after the other with the hand-overs
the modules make in Python (the drivers' sums packed and zeroed; imu_step; gyro and filtered accel into the DCM; dcm_step; roll,
pitch, gyro and yaw into the program; control_step).  The buffers and the returns must be
equal to the last bit; a DCM norm that is not finite leaves the program unrun.
"""
from __future__ import annotations

import numpy as np
import pytest

from firmware_model.lib import chain_law as CH
from firmware_model.lib import control_law as CL
from firmware_model.lib import dcm_law as DL
from firmware_model.lib import imu_law as IL
from tests.firmware.law_variants import VARIANTS, bits, hook


@pytest.fixture(scope="module")
def flown():
    from fcsim.config import load_vehicle
    from fcsim.plant import jit
    from fcsim.scenario import load_scenario
    from fcsim.sitl_app import SitlApp, SitlOptions
    from benchmarks.figures_stack import SCENARIO
    if not jit._enabled():
        pytest.skip("FCSIM_JIT=0: no chain buffer")
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), loop_rate_hz=400, scenario=load_scenario(SCENARIO)))
    try:
        app.sim.run(6.5)
        fw = app.sim.firmware
        assert fw.commander.mode.name == "ALT_HOLD"
        return fw._chain_b.copy()
    finally:
        app.close()


def _sequential(b, gacc, aacc, laws):
    imu, dcm, ctl = laws
    b[CH.IMU + IL.G_SUM:CH.IMU + IL.G_SUM + 3] = gacc[:3]      # run_frame's pack, then its reset
    b[CH.IMU + IL.G_N] = gacc[3]
    b[CH.IMU + IL.A_SUM:CH.IMU + IL.A_SUM + 3] = aacc[:3]
    b[CH.IMU + IL.A_N] = aacc[3]
    gacc[:] = 0
    aacc[:] = 0
    out = imu(b[CH.IMU:CH.DCM])
    d, c = b[CH.DCM:CH.CTL], b[CH.CTL:CH.CTL_RUN]
    d[DL.GYRO:DL.GYRO + 3] = b[CH.IMU + IL.GYRO:CH.IMU + IL.GYRO + 3]
    d[DL.ACCEL:DL.ACCEL + 3] = b[CH.IMU + IL.FILTERED:CH.IMU + IL.FILTERED + 3]
    q, euler, n = dcm(d)
    if b[CH.CTL_RUN] != 0.0:
        b[CH.CTL_RUN] = 0.0
        if 0.0 < n < float("inf"):
            c[CL.P_ROLL], c[CL.P_PITCH] = euler[0], euler[1]
            if b[CH.CTL_HDG] == 0.0:
                c[CL.P_HDG] = euler[2]
            c[CL.P_GYRO:CL.P_GYRO + 3] = out[0]
            ctl(c)
    return (*out, q, euler, n)


@pytest.mark.parametrize("variant", VARIANTS)
def test_the_chain_equals_the_laws_called_one_after_the_other(flown, variant):
    h = hook(variant)
    chain = h(CH.chain_step)
    laws = (h(IL.imu_step), h(DL.dcm_step), h(CL.control_step))
    rng = np.random.default_rng(5)
    a, b = flown.copy(), flown.copy()
    ran = 0
    for k in range(600):
        sums = rng.integers(-4000, 4000, 3)
        n = 5 if k % 9 else 0
        accs = [np.array([*sums, n], dtype=np.int64), np.array([*(sums[::-1] + 1000 * (k % 3)), n], dtype=np.int64)]
        accs_b = [x.copy() for x in accs]
        for buf in (a, b):
            buf[CH.IMU + IL.G_INT] = buf[CH.IMU + IL.A_INT] = 1.0 if k % 7 else 0.0
        dt = float(rng.uniform(0.0002, 0.05))
        mag = (k % 4 == 0)
        field = rng.normal(0, 0.5, 3)
        run = k % 3 != 0
        given = k % 5 == 0
        prog = (CL.PROG_ALT_HOLD, k * 2500.0, float(rng.uniform(-3, 3)), float(rng.uniform(0, 3)),
                float(rng.normal(0, 0.2)), *(float(v) for v in rng.integers(1000, 2001, 4)), 1300.0)
        for buf in (a, b):
            buf[CH.DCM + DL.DT:CH.DCM + DL.MAG + 3] = (dt, 0.0, 0.0, DL.HDG_FROM_MAG if mag else DL.NO_HDG,
                                                      1.0, *(field if mag else (0.0, 0.0, 0.0)))
            if run:
                c = CH.CTL
                buf[c + CL.PROG], buf[c + CL.P_NOW] = prog[0], prog[1]
                buf[c + CL.P_HDG:c + CL.P_BASE + 1] = (prog[2] if given else 0.0, *prog[3:])
                buf[CH.CTL_RUN], buf[CH.CTL_HDG] = 1.0, 1.0 if given else 0.0
        got, want = chain(a, *accs), _sequential(b, *accs_b, laws)
        assert repr(got) == repr(want), k
        assert bits(a) == bits(b), k
        assert [x.tolist() for x in accs] == [x.tolist() for x in accs_b] == [[0] * 4] * 2
        ran += run
    assert ran > 300 and a[CH.CTL_RUN] == 0.0


@pytest.mark.parametrize("variant", VARIANTS)
def test_no_program_after_a_dcm_norm_that_is_not_finite(flown, variant):
    chain = hook(variant)(CH.chain_step)
    a = flown.copy()
    a[CH.DCM + DL.R:CH.DCM + DL.R + 9] = np.nan
    a[CH.DCM + DL.STEP] = 1.0
    a[CH.CTL + CL.PROG], a[CH.CTL_RUN] = CL.PROG_ALT_HOLD, 1.0
    before = a[CH.CTL:CH.CTL_RUN].copy()
    acc = np.array([10, -20, 30, 5], dtype=np.int64)
    n = chain(a, acc, acc.copy())[-1]
    assert not (0.0 < n < float("inf"))
    assert bits(a[CH.CTL:CH.CTL_RUN]) == bits(before) and a[CH.CTL_RUN] == 0.0
