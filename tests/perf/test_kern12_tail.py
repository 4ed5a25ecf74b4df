"""The straight frame's tail writes ``SimHal.update_slow`` out.

On a straight frame (``Simulation.step_frame``, the burst's stamp saying "straight") the runner
asks the slow devices' one comparison itself at the frame's end instant and calls the
receiver's and the GPS's update only when due, then the analog pins' sample -- what
``SimHal.update_slow`` does, without its call and its clock read.  These tests fly it against
the per-pass reference frame by frame at 100 and 400 Hz, with the slow devices' whole state in
the comparison (receiver frame time, GPS fix and schedule, the analog pins' state and their
generators), and check that an ``update_slow`` shadowed on the HAL instance (a test's spy) is
called on every frame while it stands and the straight frame resumes when it is removed, and
that a HAL subclass with its own ``update_slow`` is never flown straight.
"""
from __future__ import annotations

import pytest

from fcsim.burst.frame import FrameBurst, compiled
from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.hal_sim import SimHal
from fcsim.runner import Simulation
from fcsim.scenario import load_scenario
from tests.perf.test_frame_burst import HOVER_STEPS
from tests.perf.test_pass_batch import _state

pytestmark = pytest.mark.skipif(not compiled(), reason="the burst runs only with compiled kernels")


def _plain(obj) -> tuple:
    """An object's numbers, flags, lists and generators' states (its references to other parts
    left out)."""
    out = []
    for k, v in sorted(vars(obj).items()):
        if isinstance(v, (int, float, bool, str, type(None), list, dict, tuple)) or hasattr(v, "__dataclass_fields__"):
            out.append((k, repr(v)))             # (a copy: lists and dicts change in place)
        elif hasattr(v, "bit_generator"):
            out.append((k, repr(v.bit_generator.state)))
    return tuple(out)


def _slow_state(sim) -> tuple:
    hal = sim.hal
    return (hal._slow_due_us, hal._gps_epoch, _plain(hal.rc), _plain(hal.gps), _plain(hal.analog))


def _sim(rate, reference):
    sim = Simulation(load_vehicle(), seed=9, scenario=load_scenario(HOVER_STEPS), loop_rate_hz=rate,
                     spins_per_frame=5, extra_params=SIM_PARAMS)
    if reference:
        sim.burst = None
    return sim


def _straight_frames(monkeypatch):
    """Counts FrameBurst.run's calls (the straight frames do not call it)."""
    calls = [0]
    run = FrameBurst.run

    def counted(self, sim, start):
        calls[0] += 1
        return run(self, sim, start)
    monkeypatch.setattr(FrameBurst, "run", counted)
    return calls


def _fly(rate, frames, reference, actions=None):
    sim = _sim(rate, reference)
    rows = []
    for k in range(frames):
        if actions and k in actions:
            actions[k](sim)
        rows.append((sim.step_frame(), sim.frames) + _state(sim) + _slow_state(sim))
    return sim, rows


def _same(got, ref):
    assert len(got) == len(ref)
    for k, (a, b) in enumerate(zip(got, ref)):
        assert a == b, f"differs from the reference at frame {k}"


@pytest.mark.parametrize("rate,frames", [(100, 500), (400, 1600)])
def test_the_straight_tail_equals_the_reference_with_the_slow_devices(rate, frames, monkeypatch):
    calls = _straight_frames(monkeypatch)
    sim, got = _fly(rate, frames, False)
    straight = sim.frames - calls[0] - sim.burst.frames_per_pass
    assert straight > frames // 2                      # most frames flew straight
    assert sim.hal.gps._fix is not None and sim.hal.rc._last_frame_us > 0   # both updated on them
    _same(got, _fly(rate, frames, True)[1])


def test_an_update_slow_shadowed_on_the_hal_is_called_and_the_straight_frame_resumes(monkeypatch):
    calls = _straight_frames(monkeypatch)
    seen = []

    def spy(sim):
        hal = sim.hal
        hal.update_slow = lambda: (seen.append(sim.frames), SimHal.update_slow(hal))[1]

    def unspy(sim):
        del sim.hal.update_slow
    sim, got = _fly(100, 400, False, {250: spy, 300: unspy})
    assert seen == list(range(250, 300))               # every frame while it stood
    before = calls[0]
    for _ in range(50):
        sim.step_frame()
    assert calls[0] - before < 5                       # straight again after its removal
    _same(got, _fly(100, 400, True, {250: spy, 300: unspy})[1])


class _OwnHal(SimHal):
    def update_slow(self) -> None:
        self.own_calls = getattr(self, "own_calls", 0) + 1
        super().update_slow()


def test_a_hal_subclass_with_its_own_update_slow_is_not_flown_straight(monkeypatch):
    calls = _straight_frames(monkeypatch)
    sim = _sim(100, False)
    sim.hal.__class__ = _OwnHal                        # (the class keeps the instance's layout)
    for _ in range(300):
        sim.step_frame()
    assert sim.hal.own_calls == 300
    assert calls[0] + sim.burst.frames_per_pass == 300  # no frame flew straight
