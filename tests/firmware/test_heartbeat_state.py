"""Firmware.heartbeat_state is status()'s (armed, mode, system_state) at every frame (the bridge
looks at it instead of the full status, issue 16): through calibration, standby, arming, climb,
altitude hold and a crash's emergency."""
from __future__ import annotations

from fcsim.config import load_vehicle
from fcsim.runner import Simulation
from fcsim.scenario import load_scenario
from firmware_model.messages import SystemState


def test_heartbeat_state_equals_the_full_status_every_frame():
    sim = Simulation(load_vehicle(), seed=3, scenario=load_scenario("configs/scenarios/takeoff-hover.toml"))
    fw = sim.firmware
    seen = set()

    def check(_sim) -> bool:
        st = fw.status()
        hb = fw.api.heartbeat_state()
        assert hb == (st.armed, st.mode, st.system_state), (sim.time_s, hb, st)
        seen.add((st.armed, st.system_state))
        return False

    sim.run(7.0, until=check)
    fw.commander.crashed = True             # what the crash detector sets
    check(sim)
    assert {(False, SystemState.CALIBRATING), (False, SystemState.STANDBY),
            (True, SystemState.ACTIVE), (True, SystemState.EMERGENCY)} <= seen
