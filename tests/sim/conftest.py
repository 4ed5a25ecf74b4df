"""Shared helpers for closed-loop tests: a vehicle flown to a hover, in sim time."""
from __future__ import annotations

import math

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.recorder import Recorder
from fcsim.runner import Simulation

CALIBRATION_TIMEOUT_S = 5.0


def ready(sim: Simulation) -> bool:
    return sim.api.status().prearm_ok


def hovering(seed: int = 3, altitude_m: float = 1.0, vehicle=None, **kw) -> Simulation:
    """Boot, arm over the API, take off to ``altitude_m`` and settle in AUTO_LOITER."""
    sim = Simulation(vehicle or load_vehicle(), seed=seed, recorder=Recorder(), **kw)
    assert sim.run_until(ready, CALIBRATION_TIMEOUT_S), sim.api.status().prearm_failures
    assert sim.api.arm().accepted
    assert sim.api.takeoff(altitude_m).accepted
    sim.run(altitude_m / 0.5 + 5.0)
    return sim


def window(sim: Simulation, t0: float, t1: float = math.inf) -> dict[str, np.ndarray]:
    cols = sim.recorder.columns()
    m = (cols["t"] >= t0) & (cols["t"] < t1)
    return {k: v[m] for k, v in cols.items()}


@pytest.fixture
def vehicle():
    return load_vehicle()
