"""The height filter's law (firmware_model/lib/altitude_law.py) flies the readable filter's bits.

HeightKalman keeps no arithmetic of its own: its predict/update/step run ``height_step``
over its buffer, as written on a list (``compile`` None, the reference) or compiled on a
float64 array.  These tests pin that law to the plain-float equations the filter had
(written out below, as the filter's docstring states them), the one-call ``step`` to
predict-then-update, the compiled law to the written one, and a flight's altitude
estimates (range finder, then GPS above the sonar's range) compiled vs reference.
"""
from __future__ import annotations

import numpy as np
import pytest

import fcsim.runner as runner
from fcsim.config import load_vehicle
from fcsim.plant import jit
from fcsim.scenario import load_scenario
from firmware_model.modules.altitude import ACCEL_NOISE_M_S2, HeightKalman
from tests.firmware.law_variants import VARIANTS, bits, hook


class PlainHeight:
    """The filter's equations on plain floats, operation for operation (the test's reference)."""

    def __init__(self, dt, sa):
        q = sa ** 2
        self.dt, self.b0, self.b1 = dt, 0.5 * dt * dt, dt
        self.q = (q * (dt ** 4 / 4), q * (dt ** 3 / 2), q * (dt ** 3 / 2), q * (dt * dt))
        self.x0 = self.x1 = 0.0
        self.p = [1.0, 0.0, 0.0, 1.0]

    def predict(self, u):
        dt, x1 = self.dt, self.x1
        self.x0 = self.x0 + dt * x1 + self.b0 * u
        self.x1 = x1 + self.b1 * u
        p00, p01, p10, p11 = self.p
        f00, f01 = p00 + dt * p10, p01 + dt * p11
        self.p = [f00 + dt * f01 + self.q[0], f01 + self.q[1], p10 + dt * p11 + self.q[2], p11 + self.q[3]]

    def update(self, z, r):
        p00, p01, p10, p11 = self.p
        y = z - self.x0
        si = 1.0 / (p00 + r)
        k0, k1 = p00 * si, p10 * si
        self.x0 += k0 * y
        self.x1 += k1 * y
        a00, a01 = (1.0 - k0) * p00, (1.0 - k0) * p01
        a10, a11 = p10 - k1 * p00, p11 - k1 * p01
        self.p = [a00 * (1.0 - k0) + k0 * r * k0, a01 - a00 * k1 + k0 * r * k1,
                  a10 * (1.0 - k0) + k1 * r * k0, a11 - a10 * k1 + k1 * r * k1]


def _state(kf):
    return bits([kf.x0, kf.x1, kf.p00, kf.p01, kf.p10, kf.p11])


def _inputs(seed, n=2000):
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        u = float(rng.normal(0.0, 3.0))
        z = None if k % 4 == 0 else float(rng.normal(2.0, 1.5))
        r = 0.01 ** 2 if k % 3 else 0.7 ** 2
        out.append((u, z, r))
    return out


@pytest.mark.parametrize("compile_", [None, *VARIANTS])
def test_height_kalman_is_the_plain_float_filter_bit_for_bit(compile_):
    kf = HeightKalman(0.02, ACCEL_NOISE_M_S2, None if compile_ is None else hook(compile_))
    ref = PlainHeight(0.02, ACCEL_NOISE_M_S2)
    for k, (u, z, r) in enumerate(_inputs(5)):
        if k % 2:                            # predict and update as two calls ...
            kf.predict(u)
            if z is not None:
                kf.update(z, r)
            out = (kf.x0, kf.x1)
        else:                                # ... or one step
            out = kf.step(u, z, r)
        ref.predict(u)
        if z is not None:
            ref.update(z, r)
        assert bits(out) == bits([ref.x0, ref.x1]), k
        assert _state(kf) == bits([ref.x0, ref.x1, *ref.p]), k
    assert abs(ref.x0) > 0.1                 # it moved


def test_update_alone_leaves_the_state_unpredicted():
    kf = HeightKalman(0.02, ACCEL_NOISE_M_S2)
    ref = PlainHeight(0.02, ACCEL_NOISE_M_S2)
    kf.update(1.5, 0.01)
    ref.update(1.5, 0.01)
    assert _state(kf) == bits([ref.x0, ref.x1, *ref.p])
    kf.step(0.0, None, 0.0)                  # a predict with no input still moves P
    ref.predict(0.0)
    assert _state(kf) == bits([ref.x0, ref.x1, *ref.p])


def test_the_reference_filter_is_a_list_and_the_compiled_one_the_law_signature():
    kf = HeightKalman(0.02, ACCEL_NOISE_M_S2)
    assert type(kf._b) is list and type(kf.x0) is float
    if not jit._enabled():
        pytest.skip("FCSIM_JIT=0: no compiled laws")
    fast = HeightKalman(0.02, ACCEL_NOISE_M_S2, hook("numba"))
    assert fast._b.dtype == np.float64 and fast._b.flags.c_contiguous
    assert type(fast._law).__name__ == "builtin_function_or_method"
    assert all(type(v) is float for v in fast.step(0.3, 0.1, 0.01))


SCENARIO = """
schema = "fcsim.scenario/1"
name = "slow9-altitude"
duration_s = 16.0
[[steps]]
t_s = 2.5
command = "arm"
[[steps]]
t_s = 2.6
command = "takeoff"
value = 6.0
"""


def _fly(tmp_path, compile_hook, monkeypatch):
    path = tmp_path / "alt.toml"
    path.write_text(SCENARIO)
    monkeypatch.setattr(runner, "firmware_compiler", lambda: compile_hook)
    sim = runner.Simulation(load_vehicle(), seed=11, scenario=load_scenario(path))
    fw = sim.firmware
    rows, sources = [], set()
    while sim.time_s < 15.0:
        sim.step_frame()
        a = fw.altitude_topic.latest
        if a is not None:
            sources.add(a.source)
            rows.append([a.timestamp_us, a.height_m, a.climb_m_s, a.valid, *sim.plant.x])
    return np.array(rows, dtype=np.float64), sources, sim


def test_compiled_altitude_flies_the_reference_flight_bit_for_bit(tmp_path, monkeypatch):
    if not jit._enabled():
        pytest.skip("FCSIM_JIT=0: no compiled laws")
    from fcsim.firmware_jit import njit_law
    fast, src_fast, sim = _fly(tmp_path, njit_law, monkeypatch)
    ref, src_ref, sim_ref = _fly(tmp_path, None, monkeypatch)
    assert type(sim.firmware.altitude._kf._b) is np.ndarray
    assert type(sim_ref.firmware.altitude._kf._b) is list
    assert src_fast == src_ref == {"rangefinder", "gps"}     # both measurement branches flown
    assert fast[:, 1].max() > 5.0                            # above the sonar's 4.5 m
    assert fast.shape == ref.shape
    bad = np.argwhere(fast.view(np.int64) != ref.view(np.int64))
    assert bad.size == 0, f"first difference at row {bad[0][0]}, column {bad[0][1]}"
