"""The stamped FIFO frame flown straight in ``Simulation.step_frame``.

When the burst's stamp says "straight" (FIFO frames, more than one pass, no PWM filter, no
recorder) the runner checks the stamp and calls the kernel itself, then runs the frame's tail,
instead of the fault-version question, ``FrameBurst.run`` and the general tail.  These tests fly
it against the same frames through ``FrameBurst.run`` (a spy on the burst instance, which the
straight path must honour) and the per-pass reference, frame by frame
(tests/perf/test_pass_batch.py's full state), through a scenario (take-off, altitude hold, roll
steps), a reboot requested on a straight frame, a crash, a NaN reaching the chips (the kernel
stops and the frame ends on the passes' tail), and a spy set and removed mid-flight.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fcsim.burst.frame import FrameBurst, compiled
from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.plant import layout as L
from fcsim.runner import Simulation, SimOutcome
from fcsim.scenario import Scenario, load_scenario
from tests.perf.test_frame_burst import HOVER_STEPS
from tests.perf.test_pass_batch import _state

pytestmark = pytest.mark.skipif(not compiled(), reason="the burst runs only with compiled kernels")

PATHS = ("straight", "run", "reference")


def _sim(path, scenario, rate, seed=11):
    sim = Simulation(load_vehicle(), seed=seed, scenario=scenario, loop_rate_hz=rate,
                     spins_per_frame=5, extra_params=SIM_PARAMS)
    if path == "reference":
        sim.burst = None
    elif path == "run":
        _spy_run(sim)
    return sim


def _spy_run(sim):
    """A run on the burst instance delegating to the class's (the runner must then call it)."""
    burst = sim.burst
    burst.run = lambda s, start, _b=burst: FrameBurst.run(_b, s, start)


def _counting_kernel_frames(monkeypatch):
    """Frames on which FrameBurst.run was called (a class-level spy: the straight path stays)."""
    calls = [0]
    run = FrameBurst.run

    def counted(self, sim, start):
        calls[0] += 1
        return run(self, sim, start)
    monkeypatch.setattr(FrameBurst, "run", counted)
    return calls


def _fly(path, scenario, rate, frames, actions=None):
    sim = _sim(path, scenario, rate)
    rows = []
    for k in range(frames):
        if actions and k in actions:
            actions[k](sim)
        try:
            out = sim.step_frame()
        except (ValueError, OverflowError) as e:      # (a NaN quantised: as Python's floor)
            rows.append((repr(e), sim.frames, sim.reboots) + _state(sim))
            break                                     # (a frame left half done: flown no further)
        rows.append((out, sim.frames, sim.reboots) + _state(sim))
    return sim, rows


def _same(rows):
    ref = rows["reference"]
    for path, got in rows.items():
        assert len(got) == len(ref)
        for k, (a, b) in enumerate(zip(got, ref)):
            assert a == b, f"{path} vs reference differ at frame {k}"


@pytest.mark.parametrize("rate", [100, 400])
def test_a_scenario_flown_straight_equals_run_and_the_reference(rate, monkeypatch):
    calls = _counting_kernel_frames(monkeypatch)
    frames = 700 if rate == 100 else 2400
    scenario = load_scenario(HOVER_STEPS)
    rows = {}
    for path in PATHS:
        before = calls[0]
        sim, rows[path] = _fly(path, scenario, rate, frames)
        if path == "straight":
            straight = sim.frames - (calls[0] - before) - sim.burst.frames_per_pass
            assert straight > frames // 2              # most frames flew straight
        elif path == "run":
            assert calls[0] - before == frames          # the spy saw every frame
    _same(rows)


def _reboot(sim):
    assert sim.api.reboot().accepted


def _spy(sim):
    if sim.burst is not None:
        _spy_run(sim)


def _unspy(sim):
    if sim.burst is not None:
        del sim.burst.run


def test_a_reboot_requested_and_a_spy_set_and_removed_on_straight_frames(monkeypatch):
    calls = _counting_kernel_frames(monkeypatch)
    actions = {250: _reboot, 420: _spy, 430: _unspy}
    rows = {}
    for path in ("straight", "reference"):
        before = calls[0]
        sim, rows[path] = _fly(path, Scenario.empty(6.0), 100, 500, actions)
        assert sim.reboots == 1
        if path == "straight":
            assert calls[0] - before >= 10             # the spy's frames (and the reboot's) ran
    _same(rows)


def _crash(sim):
    sim.plant.y[L.Y_CRASHED] = 1.0


def _nan_attitude(sim):
    sim.plant.x[L.X_QW] = math.nan                     # (the chips are shown NaN: the kernel stops)


@pytest.mark.parametrize("action", [_crash, _nan_attitude])
def test_a_crash_or_a_nan_on_a_straight_frame_ends_as_on_the_reference(action, monkeypatch):
    rows = {}
    with np.errstate(invalid="ignore", over="ignore"):
        for path in PATHS:
            sim, rows[path] = _fly(path, Scenario.empty(4.0), 100, 260, {250: action})
    _same(rows)
    assert rows["straight"][250][0] != SimOutcome.RUNNING and len(rows["straight"]) in (251, 260)
