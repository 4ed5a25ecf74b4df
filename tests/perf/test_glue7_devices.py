"""The slow devices' and the frame tail's shortcuts give what their full forms give.

* the fault state's ``rangefinder_filtered`` (derived once per parameter version) answers
  as the range finder's fault settings do, through every SIM_RNGF_* combination;
* the analog sample skips the unread frames' deviates and draws its own in one step: the
  same deviate as passing them over one by one, at every position around a block's end;
* ``Plant.crashed_or_not_finite`` decides as ``crashed or not state_finite()``;
* ``rangefinder_epoch`` moves exactly when the range finder's answers (filtered, dead) change;
* ``quiet_version`` and ``turbulent``, derived at the end of ``update``, equal the live
  state's answer through turbulence, a gust left to clear and a link outage;
* the analog sample's clamps written as comparisons give what ``max``/``min`` give
  (-0.0, NaN, infinities, below-ground and out-of-range heights).
"""
from __future__ import annotations

import itertools
import math

import numpy as np

from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.faults import SimFaults
from fcsim.hal_sim import NOISE_BLOCK, SimAnalog
from fcsim.plant import layout as L
from fcsim.runner import Simulation
from firmware_model.hal import PIN_RANGEFINDER
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamRegistry


def test_rangefinder_filtered_follows_every_setting():
    params = ParamRegistry(tuple(FIRMWARE_PARAMS) + SIM_PARAMS)
    f = SimFaults(params, np.random.default_rng(1))
    f.update(0)
    assert f.rangefinder_filtered() is False
    prev, changes = False, 0
    answers, epoch = (False, False), f.rangefinder_epoch
    for t, (fail, rnd, bias) in enumerate(itertools.product((0, 1, 2), (0.0, 0.05), (0.0, -0.1, 0.2))):
        for name, value in (("SIM_RNGF_FAIL", fail), ("SIM_RNGF_RND", rnd), ("SIM_RNGF_BIAS", bias)):
            assert params.set(name, value).name == "OK"
        assert f.rangefinder_filtered() is prev        # re-derived at the next update only
        f.update(1000 * (t + 1))
        want = rnd > 0.0 or bias != 0.0 or fail == 1
        assert f.rangefinder_filtered() is want is f._rngf.active, (fail, rnd, bias)
        assert f.rangefinder_dead() is (fail == 2)
        # the epoch the analog pins watch moves exactly when one of the two answers changed
        now = (f.rangefinder_filtered(), f.rangefinder_dead())
        assert (f.rangefinder_epoch != epoch) == (now != answers), (fail, rnd, bias)
        answers, epoch = now, f.rangefinder_epoch
        changes += want != prev
        prev = want
        # the filter passes the voltage through exactly when it is not active
        v = f.filter_rangefinder_v(1.25, 0.25)
        if not want:
            assert v == 1.25
    assert changes == 3                  # off -> on, on -> off (SIM_RNGF_FAIL 2, no bias), on


class _EveryFrame:
    """A fault state that claims its range-finder filter is always on (the pins then sample
    every frame, drawing one deviate each)."""

    def __init__(self, inner: SimFaults) -> None:
        self._inner = inner

    def rangefinder_filtered(self) -> bool:
        return True

    def __getattr__(self, name):
        return getattr(self._inner, name)


def _pins(seed: int, every_frame: bool = False):
    sim = Simulation(load_vehicle(), seed=seed)
    for _ in range(20):
        sim.step_frame()
    rf = sim.vehicle.sensors.rangefinder
    params = ParamRegistry(tuple(FIRMWARE_PARAMS) + SIM_PARAMS)
    f = SimFaults(params, np.random.default_rng(3))
    f.update(sim.clock.now_us())
    return sim, SimAnalog(sim.plant, np.random.default_rng(seed), rf.noise_m, rf.max_range_m,
                          _EveryFrame(f) if every_frame else f)


def test_skip_and_draw_at_once_around_the_block_end():
    for offset in (-3, -2, -1, 0, 1, 2, NOISE_BLOCK - 1, NOISE_BLOCK, NOISE_BLOCK + 1):
        _, lazy = _pins(5)
        _, every = _pins(5, every_frame=True)
        lazy.update()
        every.update()
        assert lazy.read_volts(PIN_RANGEFINDER) == every.read_volts(PIN_RANGEFINDER) > 0.0
        for _ in range(NOISE_BLOCK - 2 + offset):   # unread frames up to around the block's end
            lazy.update()
            every.update()
        lazy.update()
        every.update()
        assert lazy._skipped == NOISE_BLOCK - 2 + offset, offset
        assert lazy.read_volts(PIN_RANGEFINDER) == every.read_volts(PIN_RANGEFINDER), offset
        assert (lazy._next_deviate, lazy._skipped) == (every._next_deviate, 0), offset
        assert lazy._deviates == every._deviates, offset


def test_dead_rangefinder_still_passes_the_unread_deviates_over():
    sim, pins = _pins(6)
    seq = np.random.default_rng(6).standard_normal(NOISE_BLOCK).tolist()
    pins.update()
    pins.read_volts(PIN_RANGEFINDER)               # deviate 0
    for _ in range(7):
        pins.update()                              # deviates 1..7 unread
    f = pins._faults
    f.registry.set("SIM_RNGF_FAIL", 2)
    f.update(sim.clock.now_us())
    pins.update()                                  # dead: no deviate of its own
    assert pins.read_volts(PIN_RANGEFINDER) == 0.0
    assert pins._next_deviate == 8 and pins._skipped == 0
    f.registry.set("SIM_RNGF_FAIL", 0)
    f.update(sim.clock.now_us())
    pins.update()
    pins.read_volts(PIN_RANGEFINDER)
    assert pins._next_deviate == 9 and pins._deviates[8] == seq[8]


def test_crashed_or_not_finite_decides_as_its_two_checks():
    sim = Simulation(load_vehicle(), seed=1)
    pl = sim.plant
    x0, y0 = pl.x.copy(), pl.y.copy()
    rng = np.random.default_rng(4)
    try:
        with np.errstate(invalid="ignore", over="ignore"):
            for k in range(300):
                pl.x[:] = rng.standard_normal(len(x0)) * 10.0 ** rng.integers(-3, 300)
                if k % 2:
                    pl.x[int(rng.integers(0, len(x0)))] = (math.nan, math.inf, -math.inf)[k % 3]
                pl.y[L.Y_CRASHED] = (0.0, 1.0, 0.0, math.nan)[k % 4]
                assert pl.crashed_or_not_finite() == (pl.crashed or not pl.state_finite()), k
    finally:
        pl.x[:], pl.y[:] = x0, y0
    assert not pl.crashed_or_not_finite()


def test_thesis_variant_bound_once_matches_the_plant():
    for name in ("configs/vehicles/daza-quad.toml", "configs/vehicles/crazyflie21.toml"):
        sim = Simulation(load_vehicle(name), seed=1)
        assert sim.hal.analog._thesis == sim.plant.thesis


def _live_quiet_version(f: SimFaults):
    """quiet_version as the live state says it (the form before it was derived in update)."""
    if not f._h:
        return f._params.version
    if f._link_until_us is not None or f._turb[0] > 0.0 or f._gust.gust_ned_m_s != (0.0, 0.0, 0.0):
        return None
    return f._version


def test_quiet_version_and_turbulent_derived_in_update_equal_the_live_state():
    from tests.perf.test_glue_frame import _fault_scenario
    sim = Simulation(load_vehicle(), seed=8, scenario=_fault_scenario())
    f = sim.faults
    seen = set()
    while sim.clock.now_us() < 3_000_000:
        sim.step_frame()
        for _ in range(2):                 # after the frame's updates, and after one more
            assert f.quiet_version() == _live_quiet_version(f), sim.clock.now_us()
            assert f.turbulent == (f._turb[0] > 0.0 or f._gust.gust_ned_m_s != (0.0, 0.0, 0.0))
            seen.add((f.quiet_version() is None, f.turbulent, f.link_open()))
            f.update(sim.clock.now_us())
    # quiet, turbulent, a gust left to clear or an outage: each was there
    assert {(False, False, True), (True, True, True), (True, False, False)} <= seen


def _reference_rangefinder_v(pl, z: float, noise: float, top: float) -> float:
    """The range finder's voltage in the builtin max/min form the sample replaced."""
    from fcsim.hal_sim import SONAR_VOLTS_PER_M
    qx, qy = pl.x.item(L.X_QX), pl.x.item(L.X_QY)
    cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
    height = max(0.0, -pl.x.item(L.X_PD))
    dist = height / cos_tilt if cos_tilt > 0.2 else top
    dist = min(top, max(0.0, dist + noise * z))
    return max(1e-4, dist * SONAR_VOLTS_PER_M)


def test_sample_clamps_decide_as_max_and_min():
    sim, pins = _pins(7)
    pl = sim.plant
    x0 = pl.x.copy()
    rng = np.random.default_rng(11)
    pds = [0.0, -0.0, 1e-9, -1e-9, 0.3, -0.3, -4.4, -9.0, math.nan, -math.inf, math.inf]
    try:
        for k in range(400):
            pd = pds[k % len(pds)] if k < 2 * len(pds) else float(rng.uniform(-6.0, 0.5))
            pl.x[L.X_PD] = pd
            pl.x[L.X_QX], pl.x[L.X_QY] = rng.uniform(-0.7, 0.7, 2) * (k % 3 != 0)
            z = float(rng.standard_normal()) * (1.0, 0.0, 500.0, -500.0)[k % 4]
            pins._deviates, pins._next_deviate, pins._skipped = [z], 0, 0
            pins.update()
            got = pins.read_volts(PIN_RANGEFINDER)
            want = _reference_rangefinder_v(pl, z, pins._noise, pins._max)
            assert got == want or (math.isnan(got) and math.isnan(want)), (k, pd, z)
            assert math.copysign(1.0, got) == math.copysign(1.0, want)
    finally:
        pl.x[:] = x0
