"""Fits of the real stand files: Kf ranges, 3S vs 2S, voltage exponent, saturation, Bitcraze."""
import numpy as np
import pytest

from fcsim.bench.fit import fit_command_map, fit_linear, fit_quadratic_origin, select_speed_law
from fcsim.bench.report import fit_group, fit_log, fit_report
from fcsim.io.stand_bitcraze import read_bitcraze_stand
from fcsim.io.stand_rcbenchmark import read_rcbenchmark

GOOD_5INCH = ("a1_7.csv", "a1_11.csv", "b6_7.csv", "b6_11.csv", "e1_7.csv", "e1_11.csv")


def test_fit_linear_ci_covers_truth_and_selection_gates_terms():
    rng = np.random.default_rng(0)
    w = np.linspace(100, 2000, 40)
    y = 1.1e-6 * w ** 2 + rng.normal(0, 0.005, w.size)
    f = fit_quadratic_origin(w, y)
    assert f.ci("k")[0] < 1.1e-6 < f.ci("k")[1]
    assert select_speed_law(w, y).chosen.model == "kf*w^2"         # no spurious term
    y2 = 1.1e-6 * w ** 2 - 2e-4 * w + rng.normal(0, 0.005, w.size)
    sel = select_speed_law(w, y2)
    assert "b" in sel.chosen.names and sel.chosen["b"] == pytest.approx(-2e-4, rel=0.1)
    lin = fit_linear({"x": w}, 3.0 * w)
    assert lin["x"] == pytest.approx(3.0) and lin.residual_rms == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("name", GOOD_5INCH)
def test_rcbenchmark_5inch_kf_in_documented_range(rcb_dir, name):
    res = fit_log(read_rcbenchmark(rcb_dir / name))
    assert 1.0e-6 <= res["kf_n_s2_rad2"] <= 1.3e-6
    assert res["kf_origin"]["residual_rms"] < 0.02 * res["saturation"]["peak_thrust_n"] * 2


def test_rcbenchmark_flagged_low_efficiency_run_is_outside_range(rcb_dir):
    # b4 (Lumenier 1806-13 + Gemfan 5x4) is listed "Low Efficiency" in Haideijiezhece.docx
    res = fit_log(read_rcbenchmark(rcb_dir / "b4_7.csv"))
    assert res["kf_n_s2_rad2"] < 0.7e-6


@pytest.mark.parametrize("pair", ["a1", "b6", "e1"])
def test_3s_gives_about_twice_2s_thrust_and_gamma_says_so(rcb_dir, pair):
    logs = [read_rcbenchmark(rcb_dir / f"{pair}_{s}.csv") for s in (7, 11)]
    g = fit_group(logs)
    ratios = np.array(g["ratio_3s_over_2s"]["ratio"])
    assert np.all((ratios > 1.5) & (ratios < 3.0))
    gamma = g["gamma"]["value"]
    assert g["gamma"]["ci95"][0] > 1.3 and gamma < 2.6
    v_ratio = np.median(logs[1].voltage_v) / np.median(logs[0].voltage_v)
    assert v_ratio ** gamma == pytest.approx(np.mean(ratios), rel=0.15)
    assert g["gain"]["rmse_after_n"] < 0.2 * g["gain"]["rmse_before_n"]


def test_single_sweep_does_not_fit_gamma(rcb_dir):
    res = fit_log(read_rcbenchmark(rcb_dir / "a1_11.csv"))
    assert "gamma" not in res["command_map"]["chosen"]["params"]


def test_saturation_detected_and_excluded(rcb_dir):
    res = fit_log(read_rcbenchmark(rcb_dir / "a1_11.csv"))
    s = res["saturation"]
    assert s["saturated"] and s["first_rebound_command"] == 1905
    assert s["max_current_a"] == pytest.approx(11.0, abs=0.2)
    assert res["command_map"]["chosen"]["n"] == 9
    assert not fit_log(read_rcbenchmark(rcb_dir / "a1_7.csv"))["saturation"]["saturated"]


def test_command_map_beats_esc_line_on_each_file(rcb_dir):
    for name in GOOD_5INCH:
        g = fit_log(read_rcbenchmark(rcb_dir / name))["gain"]
        assert g["rmse_after_n"] < 0.5 * g["rmse_before_n"]


def test_bitcraze_rpm_to_thrust_kf_and_small_linear_term(bitcraze_dir):
    for name in ("cf2.1-stock-prop.csv", "cf21_stock2.csv"):
        log = read_bitcraze_stand(bitcraze_dir / name)
        res = fit_log(log)
        assert res["kf_n_s2_rad2"] == pytest.approx(2.0e-8, rel=0.08)
        chosen = res["speed_law"]["chosen"]["params"]
        assert chosen["kf"]["value"] == pytest.approx(2.2e-8, rel=0.05)
        b = chosen["b"]["value"]
        assert b < 0 and chosen["b"]["ci95"][1] < 0          # CI excludes 0
        w_hover = 2000.0                                      # rad/s, near CF hover
        assert abs(b * w_hover) < 0.15 * chosen["kf"]["value"] * w_hover ** 2


def test_bitcraze_pwm_to_thrust_is_nonlinear(bitcraze_dir):
    log = read_bitcraze_stand(bitcraze_dir / "cf2.1-stock-prop.csv")
    m = log.command_mask() & (log.command > 0)
    fit, _, _ = fit_command_map(log.normalised_command[m], log.thrust_n[m], log.voltage_v[m])
    assert fit.ci("expo")[0] > 0.5                          # strongly curved, MOT_THST_EXPO-like
    linear = fit_linear({"u": log.normalised_command[m], "c": np.ones(m.sum())}, log.thrust_n[m])
    # the up and down sweeps differ (rotor lag on a slow ramp, battery drain), so both
    # models keep a few mN of scatter; the curved one still wins clearly
    assert fit.residual_rms < 0.75 * linear.residual_rms
    assert fit.bic < linear.bic - 100


def test_fit_report_groups_by_pair(rcb_dir, bitcraze_dir):
    logs = [read_rcbenchmark(rcb_dir / n) for n in ("a1_7.csv", "a1_11.csv", "b4_7.csv")]
    rep = fit_report(logs)
    assert rep["schema"] == "fcsim.bench/1" and set(rep["groups"]) == {"a1"}
    assert len(rep["files"]) == 3
