"""``Simulation.run`` flies straight frames back to back.

While the burst's stamp says "straight", ``run`` hands the frames to ``Simulation._straight``,
which flies them one after another and asks run's per-frame questions itself (``until``, the
pacer, the end of the run, a changed stamp), without run's call of ``step_frame``, the stamp's
unpacking and the clock's call at every frame.  These tests fly ``run`` against the per-pass
reference with an ``until`` recording the full state after every frame (tests/perf/
test_pass_batch.py's) and a pacer recording its instants, at 100 and 400 Hz; an ``until`` that
stops the run, a crash with and without ``stop_on_crash``, a reboot, and spies on
``step_frame`` (on the instance and on the class), which must see every frame.
"""
from __future__ import annotations

import pytest

from fcsim.burst.frame import compiled
from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.plant import layout as L
from fcsim.runner import Simulation, SimOutcome
from fcsim.scenario import Scenario, load_scenario
from tests.perf.test_frame_burst import HOVER_STEPS
from tests.perf.test_pass_batch import _state

pytestmark = pytest.mark.skipif(not compiled(), reason="the burst runs only with compiled kernels")


class _Pacer:
    def __init__(self) -> None:
        self.at: list[int] = []

    def wait_until(self, t_us: int) -> None:
        self.at.append(t_us)


def _sim(rate, reference, scenario=None):
    sim = Simulation(load_vehicle(), seed=13, scenario=scenario or load_scenario(HOVER_STEPS),
                     loop_rate_hz=rate, spins_per_frame=5, extra_params=SIM_PARAMS)
    if reference:
        sim.burst = None
    return sim


def _recording(rows, actions=None, stop_at=None):
    def until(sim):
        if actions and sim.frames in actions:
            actions.pop(sim.frames)(sim)               # (once: a reboot's frame is not counted)
        rows.append((sim.frames, sim.outcome) + _state(sim))
        return stop_at is not None and sim.frames >= stop_at
    return until


def _counting_straight(monkeypatch):
    calls = [0]
    straight = Simulation._straight

    def counted(self, *a):
        calls[0] += 1
        return straight(self, *a)
    monkeypatch.setattr(Simulation, "_straight", counted)
    return calls


@pytest.mark.parametrize("rate,seconds", [(100, 5.0), (400, 4.0)])
def test_run_flies_straight_frames_back_to_back_as_the_reference(rate, seconds, monkeypatch):
    calls = _counting_straight(monkeypatch)
    got = {}
    for path in ("straight", "reference"):
        rows, pacer = [], _Pacer()
        sim = _sim(rate, path == "reference")
        out = sim.run(seconds, until=_recording(rows), pacer=pacer)
        got[path] = (out, rows, pacer.at, sim.frames)
    frames = got["reference"][3]
    assert frames == round(seconds * rate) and got["straight"][3] == frames
    assert calls[0] < frames // 20                     # runs of straight frames, not one at a time
    assert got["straight"][0] is got["reference"][0] is SimOutcome.COMPLETE
    assert got["straight"][2] == got["reference"][2]   # the pacer asked at the same instants
    for k, (a, b) in enumerate(zip(got["straight"][1], got["reference"][1])):
        assert a == b, f"differs from the reference after frame {k}"
    assert len(got["straight"][1]) == len(got["reference"][1]) == frames


def _crash(sim):
    sim.plant.y[L.Y_CRASHED] = 1.0


def _reboot(sim):
    assert sim.api.reboot().accepted


@pytest.mark.parametrize("case", ["stop", "crash", "crash_go_on", "reboot"])
def test_run_stops_crashes_and_reboots_as_the_reference(case):
    got = {}
    for path in ("straight", "reference"):
        rows = []
        sim = _sim(100, path == "reference", Scenario.empty(10.0))
        actions = {"crash": {300: _crash}, "crash_go_on": {300: _crash}, "reboot": {300: _reboot}}.get(case)
        actions = dict(actions) if actions else None
        out = sim.run(4.0, until=_recording(rows, actions, 320 if case == "stop" else None),
                      stop_on_crash=case != "crash_go_on")
        got[path] = (out, sim.frames, sim.reboots, rows)
    assert got["straight"] == got["reference"]
    expect = {"stop": SimOutcome.STOPPED, "crash": SimOutcome.CRASHED, "crash_go_on": SimOutcome.CRASHED,
              "reboot": SimOutcome.COMPLETE}[case]
    assert got["straight"][0] is expect
    assert got["straight"][1] == {"stop": 320, "crash": 301}.get(case, 399 if case == "reboot" else 400)
    assert got["straight"][2] == (case == "reboot")


def test_a_step_frame_spy_sees_every_frame_of_a_run(monkeypatch):
    sim = _sim(100, False)
    seen = []
    sim.step_frame = lambda: (seen.append(sim.frames), Simulation.step_frame(sim))[1]
    sim.run(2.0)
    assert seen == list(range(200))
    calls = [0]
    step = Simulation.step_frame

    def counted(self):
        calls[0] += 1
        return step(self)
    monkeypatch.setattr(Simulation, "step_frame", counted)
    sim = _sim(100, False)
    sim.run(2.0)
    assert calls[0] == sim.frames == 200
