"""The GPS module's fix computed on Python floats equals the numpy-scalar form it replaced
(the plant's position tuple, the deviates times (0.3, 0.3, 0.5)), field by field, on a
flying plant; every field is a Python number."""
from __future__ import annotations

import copy
import math

import numpy as np

from fcsim.config import load_vehicle
from fcsim.hal_sim import EARTH_RADIUS_M
from fcsim.runner import Simulation
from fcsim.scenario import load_scenario


def _reference_fix(plant, rng, now):
    h = plant.cfg.home
    n, e, d = plant.position_ned_m
    noise = rng.standard_normal(3) * (0.3, 0.3, 0.5)
    lat = h.latitude_deg + math.degrees((n + noise[0]) / EARTH_RADIUS_M)
    lon = h.longitude_deg + math.degrees((e + noise[1]) / (EARTH_RADIUS_M * math.cos(math.radians(h.latitude_deg))))
    vel = tuple(float(v) for v in plant.velocity_ned_m_s)
    return (now, 3, lat, lon, h.altitude_m - d + noise[2], vel, 10, 0.8, 1.2)


def test_fix_on_floats_equals_the_numpy_form():
    sim = Simulation(load_vehicle(), seed=6, scenario=load_scenario("configs/scenarios/takeoff-hover.toml"))
    gps = sim.hal.gps
    fixes = 0
    while sim.clock.now_us() < 12_000_000:
        rng_before = copy.deepcopy(gps._rng)
        before = gps._fix
        sim.step_frame()
        if gps._fix is before:
            continue
        # step_frame's update_slow made this frame's fix from the plant as it is now
        want = _reference_fix(sim.plant, rng_before, sim.clock.now_us())
        f = gps._fix
        got = (f.timestamp_us, f.fix_type, f.latitude_deg, f.longitude_deg, f.altitude_msl_m,
               f.velocity_ned_m_s, f.satellites, f.eph_m, f.epv_m)
        assert got == want
        assert all(type(v) is float for v in (f.latitude_deg, f.longitude_deg, f.altitude_msl_m,
                                               *f.velocity_ned_m_s))
        fixes += 1
    assert fixes >= 55 and sim.plant.position_ned_m[2] < -0.5
