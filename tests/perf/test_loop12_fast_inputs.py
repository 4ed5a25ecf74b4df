"""The fused runs' inputs: the drivers' integer_mean flags are packed into the chain buffer when
they change (not every frame), the magnetometer and height read from the topics' latest slots.
A flight whose drivers' flags flip mid-flight (gyro, then accel, then both back) flies the fused
runs as the rows one by one, bit for bit, at 100 and 400 Hz."""
from __future__ import annotations

import pytest

from fcsim.config import load_vehicle
from fcsim.plant import jit
from fcsim.scenario import load_scenario
from fcsim.sitl_app import SitlApp, SitlOptions
from firmware_model.firmware import Firmware
from gcs_bridge.transport import LoopbackTransport
from tests.perf.test_chain11_fast_loop import SCENARIO, _row, _same

pytestmark = pytest.mark.skipif(not jit._enabled(), reason="FCSIM_JIT=0: no compiled laws to fuse")

#: (sim s, driver, integer_mean)
FLIPS = ((3.0, "gyro", False), (3.8, "accel", False), (4.4, "gyro", True), (5.0, "accel", True))


def _fly(monkeypatch, tmp_path, fuse: bool, rate: int, flips=FLIPS, until_s: float = 5.6):
    path = tmp_path / "loop12_inputs.toml"
    path.write_text(SCENARIO)
    monkeypatch.setattr(Firmware, "fuse_fast_loop", fuse)
    vehicle_end, _ = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end], seed=5,
                              scenario=load_scenario(path), spins_per_frame=3, loop_rate_hz=rate))
    rows, flips = [], list(flips)
    try:
        sim = app.sim
        while sim.time_s < until_s:
            while flips and sim.time_s >= flips[0][0]:
                _, name, value = flips.pop(0)
                setattr(getattr(sim.firmware.imu, name), "integer_mean", value)
            sim.step_frame()
            rows.append((_row(sim), sim.firmware.imu._b.tobytes()))
    finally:
        app.close()
        monkeypatch.undo()
    assert not flips
    return rows


@pytest.mark.parametrize("rate", [100, 400])
def test_integer_mean_flipped_mid_flight_fused_equals_the_rows(monkeypatch, tmp_path, rate):
    fused = _fly(monkeypatch, tmp_path, True, rate)
    rows = _fly(monkeypatch, tmp_path, False, rate)
    # the flags matter: the flight with them flipped is not the one without
    assert [r[0][2] for r in fused] != [r[0][2] for r in _fly(monkeypatch, tmp_path, True, rate, ())]
    _same([(a, "") for a, _ in fused], [(a, "") for a, _ in rows])

