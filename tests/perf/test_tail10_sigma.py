"""The IMU chips' noise sigmas move the sensor epoch, so the frame burst's stamped check does not
compare them per frame: a sigma set between stamped frames (the accelerometer's or the gyro's)
makes the next frame ask again, and the flight stays equal to the per-pass reference."""
from __future__ import annotations

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.runner import Simulation
from fcsim.sensors.sim_epoch import SENSOR_EPOCH


@pytest.mark.parametrize("chip, name", [("accel", "noise_m_s2"), ("gyro", "noise_rad_s")])
def test_a_new_sigma_moves_the_epoch_and_the_flight_stays_equal(chip, name):
    rows = []
    for burst in (True, False):
        sim = Simulation(load_vehicle(), seed=5)
        if not burst:
            sim.burst = None
        for _ in range(200):
            sim.step_frame()
        c = getattr(sim.hal.board, chip)
        if burst:
            assert sim.burst._fast is not None          # stamped before the change
        e0 = SENSOR_EPOCH.value
        setattr(c, name, getattr(c, name) * 3.0 + 0.02)
        assert SENSOR_EPOCH.value > e0
        if burst:
            fast = sim.burst._fast
        states = []
        for k in range(60):
            sim.step_frame()
            if burst and k == 0:
                assert sim.burst._fast is not fast      # the first frame asked again (a new stamp)
            states.append((sim.plant._buf.tobytes(), bytes(sim.hal.board.accel.register_file),
                           bytes(sim.hal.board.gyro.register_file), tuple(sim.hal.pwm.pulses_us)))
        rows.append(states)
    assert rows[0] == rows[1]
    # the new sigma reached the samples: the gyro/accel registers vary more than with the old one
    assert len({r[1 if chip == "accel" else 2] for r in rows[0]}) > 10
