"""The frame tail's NaN question after a stamped burst frame.

The burst kernel answers whether the plant's state after the frame's last pass is surely finite
(``fcsim.burst.kernel.state_sure``: every element below ``STATE_SURE_BELOW`` in magnitude), and
the runner then asks only the crash flag (``fcsim.burst.frame.SURE_FINITE``).  The answer never
says "sure" where ``Plant.state_finite`` would say False (NaN, infinities, elements whose sum
overflows), flights that put such values into the state end with the outcome the per-pass path
gives, the shortcut is taken on ordinary stamped frames, and a tick shadowed on the firmware (code
between the kernel and the question) keeps the full question.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fcsim.burst import kernel as BK
from fcsim.burst.frame import SURE_FINITE
from fcsim.config import load_vehicle
from fcsim.plant import layout as L
from fcsim.runner import SimOutcome, Simulation

_SURE = (BK.state_sure, getattr(BK.state_sure, "py_func", BK.state_sure))


def test_the_kernels_sure_answer_implies_the_state_is_finite():
    pl = Simulation(load_vehicle(), seed=1).plant
    rng = np.random.default_rng(10)
    sure_count = 0
    with np.errstate(invalid="ignore", over="ignore"):
        for k in range(600):
            x = rng.standard_normal(len(pl.x)) * 10.0 ** rng.integers(-3, 309)
            if k % 4 == 0:
                x[int(rng.integers(0, len(x)))] = (math.nan, math.inf, -math.inf, -math.nan)[k % 16 // 4]
            elif k % 4 == 1:                # huge elements whose sum overflows
                x[:] = 0.0
                x[: int(rng.integers(2, len(x)))] = 1.7e308 * (1 - 2 * (k % 8 == 1))
            pl.x[:] = x
            finite = pl.state_finite()
            for f in _SURE:
                s = f(pl._buf)
                assert s in (0, 1)
                if s:
                    assert finite, (k, x)
                    assert np.all(np.abs(x) < BK.STATE_SURE_BELOW)
            sure_count += _SURE[0](pl._buf)
            if np.all(np.abs(x) < 1e299):
                assert _SURE[0](pl._buf) == 1, k    # the ordinary states are vouched for
    assert sure_count > 100
    pl.x[:] = 0.0
    pl.x[L.X_PN] = BK.STATE_SURE_BELOW              # the bound itself is not sure
    assert [f(pl._buf) for f in _SURE] == [0, 0]


def _counting(sim: Simulation) -> list:
    """Count the burst's answers (a test's wrapper on the burst instance)."""
    seen = []
    run = sim.burst.run

    def counted(s, start):
        r = run(s, start)
        seen.append(r)
        return r
    sim.burst.run = counted
    return seen


def test_ordinary_stamped_frames_take_the_shortcut_and_stay_running():
    sim = Simulation(load_vehicle(), seed=2)
    seen = _counting(sim)
    for _ in range(300):
        assert sim.step_frame() is SimOutcome.RUNNING
    assert seen.count(SURE_FINITE) > 120 and seen[-100:] == [SURE_FINITE] * 100


@pytest.mark.parametrize("values", [
    (math.nan,), (math.inf,), (-math.inf,), (1.5e308, 1.5e308), (-1e308, -1e308, -1e308),
    (8e306,) * 3, (1e300,), (3e307, 3e307)])
def test_a_non_finite_or_huge_position_ends_as_on_the_per_pass_path(values):
    """Values in the north and east position (which the IMU does not see, so the frame completes):
    the outcome, the frame count and the state after each frame equal the reference path's."""
    rows = []
    for burst in (True, False):
        sim = Simulation(load_vehicle(), seed=3)
        if not burst:
            sim.burst = None
        for _ in range(150):
            sim.step_frame()
        seen = _counting(sim) if burst else None
        for i, v in enumerate(values):
            sim.plant.x[(L.X_PN, L.X_PE, L.X_ROTOR)[i]] = v
        out = []
        with np.errstate(invalid="ignore", over="ignore"):
            for _ in range(5):
                out.append((sim.step_frame(), sim.plant.x.tobytes(), sim.frames))
        if burst:
            assert seen and all(r for r in seen)          # the frames ran on the burst
            assert sim.burst._fast is not None            # ... stamped
        rows.append(out)
    assert rows[0] == rows[1]
    ended = rows[0][-1][0]
    pl_finite = all(abs(v) < 1e308 for v in values) and sum(values) < 1.7e308
    assert ended is (SimOutcome.RUNNING if pl_finite and abs(sum(values)) < 1e308 else SimOutcome.NAN)


def test_a_crash_on_a_stamped_frame_is_seen():
    sim = Simulation(load_vehicle(), seed=1)
    for _ in range(150):
        sim.step_frame()
    seen = _counting(sim)
    sim.plant.y[L.Y_CRASHED] = 1.0
    assert sim.step_frame() is SimOutcome.CRASHED and sim.crash is not None
    assert seen == [SURE_FINITE]                     # the state was vouched for, the crash flag asked


def test_a_shadowed_tick_keeps_the_full_question():
    sim = Simulation(load_vehicle(), seed=1)
    for _ in range(150):
        sim.step_frame()
    tick = sim.firmware.tick

    def tick_then_nan():
        tick()
        sim.plant.x[L.X_VN] = math.nan
    sim.firmware.tick = tick_then_nan
    seen = _counting(sim)
    assert sim.step_frame() is SimOutcome.NAN
    assert seen == [True]                            # stamped, but not vouched for


def test_a_pwm_filter_keeps_the_full_question():
    """A PWM filter runs between the kernel and the question: the frame's state is asked."""
    sim = Simulation(load_vehicle(), seed=1)
    for _ in range(150):
        sim.step_frame()

    def nan_filter(pulses):
        sim.plant.x[L.X_PN] = math.nan
        return pulses
    sim.pwm_filters.append(nan_filter)
    seen = _counting(sim)
    assert sim.step_frame() is SimOutcome.NAN
    assert seen == [SURE_FINITE]                     # vouched for before the filter ran
