"""The frame's first fault note, left out when a later pass of the same frame notes or updates
its own instant first (more than one pass, no physics hook).

Flown against the earlier form (the note at every quiet frame's start, here done by the test
before the frame) frame by frame: the fault state's last update instant, its wind and gust,
and the plant's state, bit for bit, at 100 and 400 Hz with 1, 3 and 5 passes, through
turbulence switched on by a scenario step and off again, a link outage, and a physics hook
that switches turbulence on at a frame's first pass (the case that keeps the note).
"""
from __future__ import annotations

import pytest

from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.runner import Simulation
from fcsim.scenario import Scenario, Step


def _scenario() -> Scenario:
    return Scenario("glue9-note", 3.0, (
        Step(200_000, command="force_arm"),
        Step(300_000, command="takeoff", value=2.0),
        Step(1_000_000, fault=(("SIM_WIND_TURB", 1.2),)),
        Step(1_400_000, fault=(("SIM_WIND_TURB", 0.0),)),
        Step(1_700_000, fault=(("SIM_GCS_FAIL_S", 0.05),)),
    ))


class _TurbulenceMidFrame:
    """A physics hook that switches turbulence on at its ``at``-th call (inside a frame) and off
    200 calls later."""

    def __init__(self, at: int) -> None:
        self.at, self.calls = at, 0

    def __call__(self, sim) -> None:
        self.calls += 1
        if self.calls == self.at:
            sim.params.set("SIM_WIND_TURB", 2.0)
        elif self.calls == self.at + 200:
            sim.params.set("SIM_WIND_TURB", 0.0)


def _faults_state(sim) -> tuple:
    f = sim.faults
    return f._last_update_us, f._wind_out, f._gust.gust_ned_m_s, f.plant_epoch, f.link_open()


@pytest.mark.parametrize("rate,passes,hook", [(100, 5, False), (400, 5, False), (100, 3, False),
                                              (100, 1, False), (100, 5, True), (400, 3, True)])
def test_left_out_first_note_equals_noting_every_quiet_frame(rate, passes, hook):
    sims = [Simulation(load_vehicle(), seed=2, loop_rate_hz=rate, spins_per_frame=passes,
                       extra_params=SIM_PARAMS, scenario=_scenario()) for _ in range(2)]
    fast, ref = sims
    if hook:
        # the first pass of the quiet frame at 0.6 s: the next pass's update steps turbulence
        # from the instant the first note left
        at = passes * (600_000 * rate // 1_000_000) + 1
        fast.physics_hooks.append(_TurbulenceMidFrame(at))
        ref.physics_hooks.append(_TurbulenceMidFrame(at))
    noted = left_out = 0
    while fast.clock.now_us() < 3_000_000:
        start = ref.clock.now_us()
        quiet = start < ref._scenario_due_us and ref.params.version == ref._faults_quiet_version
        if quiet:                       # the earlier form: every quiet frame noted at its start
            ref.faults.note_update(start)
            noted += 1
            left_out += passes > 1 and not fast.physics_hooks
        assert fast.step_frame() is ref.step_frame()
        assert _faults_state(fast) == _faults_state(ref), start
        assert fast.plant.x.tobytes() == ref.plant.x.tobytes(), start
    assert noted > 100
    assert (left_out > 100) == (passes > 1 and not hook)
    if hook:                            # turbulence ran, from the middle of a frame
        assert fast.faults.plant_epoch > 150
