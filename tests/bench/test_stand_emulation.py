"""Emulated thesis stand: processing and fits recover the vehicle's rotor constants."""
import math

import numpy as np
import pytest

from fcsim.bench.fit import fit_quadratic_origin
from fcsim.bench.processing import StandPoints, butter_lowpass, process_recording
from fcsim.bench.stand_sim import (DEFAULT_TAU_S, StandConfig, emulate_bench, esc_speed_rad_s,
                                   rotor_tau_s, simulate_propeller, speed_commands)
from fcsim.config import load_vehicle
from fcsim.effects import MotorLag


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


@pytest.fixture(scope="module")
def emulated(vehicle):
    rng = np.random.default_rng(1)
    recs = list(emulate_bench(vehicle, rng))
    return recs, StandPoints.concat([process_recording(r) for r in recs])


def test_emulation_fit_recovers_vehicle_kf_kt_within_1pct(vehicle, emulated):
    _, pts = emulated
    assert len(pts) == 6 * 18
    kf = fit_quadratic_origin(pts.speed_rad_s, pts.force_n)
    kt = fit_quadratic_origin(pts.speed_rad_s, pts.torque_nm)
    assert kf["k"] == pytest.approx(vehicle.rotor.kf_n_s2_rad2, rel=0.01)
    assert kt["k"] == pytest.approx(vehicle.rotor.kt_nm_s2_rad2, rel=0.01)
    lo, hi = kf.ci("k")
    assert lo < kf["k"] < hi and hi - lo < 0.01 * kf["k"]


def test_emulation_processing_matches_simulated_propellers_within_0p2pct(emulated):
    # the ±2 % propeller spread moves the mean; the processing itself must be near exact
    recs, pts = emulated
    kf = fit_quadratic_origin(pts.speed_rad_s, pts.force_n)["k"]
    kt = fit_quadratic_origin(pts.speed_rad_s, pts.torque_nm)["k"]
    assert kf == pytest.approx(np.mean([r.kf_true for r in recs]), rel=0.002)
    assert kt == pytest.approx(np.mean([r.kt_true for r in recs]), rel=0.002)


def test_emulation_same_seed_same_result(vehicle):
    a = process_recording(simulate_propeller(vehicle, [400, 600], np.random.default_rng(7)))
    b = process_recording(simulate_propeller(vehicle, [400, 600], np.random.default_rng(7)))
    np.testing.assert_array_equal(a.force_n, b.force_n)


def test_emulation_tach_reads_esc_speed(vehicle, emulated):
    recs, _ = emulated
    for w in recs[0].windows[1:]:
        expected = esc_speed_rad_s(w.pulse_us, vehicle)
        assert w.true_speed_rad_s == pytest.approx(expected, rel=1e-3, abs=0.1)
        assert w.tach_rad_s == pytest.approx(expected, rel=0.005, abs=0.5)


def test_speed_commands_stay_in_live_range(vehicle):
    cmds = speed_commands(vehicle, 18)
    assert len(cmds) == 18 and cmds[0] == 258 and cmds[-1] == 811


def test_rotor_tau_default_and_from_vehicle(vehicle):
    assert rotor_tau_s(vehicle) == DEFAULT_TAU_S
    assert rotor_tau_s(vehicle.with_effects({"motor_lag": MotorLag(tau_s=0.03)})) == 0.03


def test_butterworth_removes_rotor_vibration():
    fs, n = 2000, 8000
    t = np.arange(n) / fs
    level = 1.5
    x = level + 0.3 * np.sin(2 * math.pi * 140.0 * t) + 0.2 * np.sin(2 * math.pi * 279.0 * t)
    y = butter_lowpass(x, fs)
    core = slice(1000, 7000)
    assert np.std(x[core]) > 0.2
    assert np.max(np.abs(y[core] - level)) < 1e-4        # 140 Hz is ~10^-10 down, twice (filtfilt)
    assert np.mean(y[core]) == pytest.approx(level, abs=1e-6)


def test_butterworth_on_stand_record_flattens_window(vehicle):
    stand = StandConfig(vibration_force_n_s2=5e-7, force_noise_n=(0.0, 0.0, 0.0))
    rec = simulate_propeller(vehicle, [700], np.random.default_rng(3), stand=stand)
    w = rec.windows[1]
    raw = rec.force_n[w.start:w.stop, 0]
    filt = butter_lowpass(rec.force_n, rec.sample_rate_hz)[w.start:w.stop, 0]
    assert np.std(raw) > 1.0            # 5e-7·(2300 rad/s)² ≈ 2.6 N of imbalance
    assert np.std(filt) < 1e-3 * np.std(raw)


def test_lever_arm_inflates_torque_magnitude(vehicle):
    # a thrust line 3 cm off the sensor axis adds |r × F| to the thesis's |ΔT|
    stand = StandConfig(lever_arm_m=0.03)
    rec = simulate_propeller(vehicle, [500, 700], np.random.default_rng(2), stand=stand)
    pts = process_recording(rec)
    kt = fit_quadratic_origin(pts.speed_rad_s, pts.torque_nm)["k"]
    kf = vehicle.rotor.kf_n_s2_rad2
    assert kt == pytest.approx(math.hypot(vehicle.rotor.kt_nm_s2_rad2, 0.03 * kf), rel=0.01)
