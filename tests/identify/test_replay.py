"""Closed-loop replay (fcsim/identify/replay.py) on our own SITL flights: the vehicle that
flew a log replays it almost exactly, a missing effect shows as drift or correction
effort, logs that cannot drive a replay say why, and the report carries the section."""
from dataclasses import replace

import numpy as np
import pytest

from fcsim.config import load_vehicle
from fcsim.effects import EFFECTS
from fcsim.identify.pipeline import identify
from fcsim.identify.replay import ReplayGains, closed_loop_replay, mixer_us
from fcsim.identify.replay_report import report_section
from fcsim.io.flight_log import CMD, QUAT
from fcsim.io.read_any import read_any
from tests.identify.conftest import fly_log

DRAG = {"rotor_drag": {"k_xy_n_s_m": 0.08, "k_z_n_s_m": 0.0}}
WEAK = {"weak_motor": {"motor": 2, "efficiency": 0.88}}
DELAY = {"actuator_delay": {"delay_s": 0.02}}


def _vehicle(effects):
    return load_vehicle().with_effects({k: EFFECTS[k](**v) for k, v in effects.items()})


def _att(m):
    return max(m["attitude_rms_deg"].values())


@pytest.fixture(scope="module")
def delay_log(sitl_dir):
    return fly_log(sitl_dir / "replay_delay.csv", DELAY, duration_s=30.0, seed=5)


def test_mixer_us_undoes_the_allocation_at_hover():
    cfg = load_vehicle()
    mix = mixer_us(cfg)
    e = cfg.esc
    slope = cfg.rotor.max_speed_rad_s / (e.pwm_max_us - e.pwm_min_us)
    sens = cfg.allocation_matrix() * (2.0 * cfg.hover_speed_rad_s() * slope)
    np.testing.assert_allclose(sens @ mix, np.eye(4), atol=1e-9)
    # a positive roll torque speeds up the left motors (FRD: y < 0), per the vehicle file
    left = [i for i, m in enumerate(cfg.frame.motors) if m.y_m < 0]
    assert all(mix[i, 1] > 0 for i in left) and all(mix[i, 1] < 0 for i in range(4) if i not in left)


def test_replay_same_vehicle_tracks_the_log(drag_log):
    # the drag log through the very vehicle that flew it (drag on): measured ~0.08 deg,
    # 1e-3 m/s, 4e-5 m; the residue is the smoothed attitude rates the windows start from
    r = closed_loop_replay([read_any(drag_log)], _vehicle(DRAG), {})
    assert r.available and len(r.windows) >= 3
    for m in r.metrics.values():
        assert _att(m) < 0.3
        assert max(m["velocity_rms_m_s"].values()) < 0.01
        assert m["height_rms_m"] < 0.002
        assert max(m["effort_rms_us"].values()) < 4.0


def test_replay_open_loop_diverges_without_the_correction(clean_log):
    # why the replay is stabilised: even through the exact vehicle, the same commands with
    # zero gains drift off the log from the small start-state error (measured 1.1 deg and
    # 0.45 m/s after 5 s, against 0.08 deg and 0.001 m/s held)
    zero = ReplayGains((0.0,) * 3, (0.0,) * 3, (0.0,) * 3, (0.0,) * 3)
    r = closed_loop_replay([read_any(clean_log)], load_vehicle(), {}, gains=zero)
    held = closed_loop_replay([read_any(clean_log)], load_vehicle(), {})
    o, h = r.metrics["baseline"], held.metrics["baseline"]
    assert _att(o) > 5.0 * _att(h) and _att(h) < 0.3
    key = "horizontal_velocity_error_at_window_end_mean_m_s"
    assert o[key] > 0.2 and h[key] < 0.01


def test_replay_rotor_drag_extended_drifts_far_less(drag_log):
    # measured: horizontal velocity RMS 0.69 m/s (baseline) vs 0.001 m/s (true drag)
    r = closed_loop_replay([read_any(drag_log)], load_vehicle(), DRAG)
    b, e = r.metrics["baseline"], r.metrics["extended"]
    assert b["horizontal_velocity_rms_m_s"] > 0.2
    assert e["horizontal_velocity_rms_m_s"] < 0.1 * b["horizontal_velocity_rms_m_s"]
    assert e["horizontal_velocity_error_at_window_end_mean_m_s"] < \
        0.1 * b["horizontal_velocity_error_at_window_end_mean_m_s"]
    # drag is a force: the attitude hold is as good either way
    assert _att(e) == pytest.approx(_att(b), abs=0.05)
    js = r.to_json()
    assert js["available"] and js["effects_in_plant"] == ["rotor_drag"]
    assert js["extended"]["horizontal_velocity_rms_m_s"] == pytest.approx(
        e["horizontal_velocity_rms_m_s"])


def test_replay_weak_motor_needs_less_correction_when_modelled(weak_log):
    # a torque error shows as correction effort: measured ≈ 5.8 µs (baseline) vs 1.5 µs
    r = closed_loop_replay([read_any(weak_log)], load_vehicle(), WEAK)
    b, e = r.metrics["baseline"]["effort_rms_us"], r.metrics["extended"]["effort_rms_us"]
    for ax in ("roll", "pitch", "yaw", "collective"):
        assert e[ax] < 0.5 * b[ax]
    assert b["yaw"] > 3.0


def test_replay_actuator_delay_keeps_the_loop_stable(delay_log):
    # a 20 ms delay in the simulated vehicle delays the correction too; the bandwidth cap
    # keeps the loop damped (uncapped 2 Hz rang: 0.4 deg and 11 µs, more than the baseline)
    r = closed_loop_replay([read_any(delay_log)], load_vehicle(), DELAY)
    b, e = r.metrics["baseline"], r.metrics["extended"]
    assert _att(e) < 0.3
    assert e["effort_rms_us"]["roll"] < b["effort_rms_us"]["roll"]
    # windows start with the logged commands of the last 20 ms in the delay line (measured
    # 0.0025 m/s, 0.5 µs; an empty line drops the vehicle: 0.024 m/s, 4.2 µs)
    assert e["velocity_rms_m_s"]["D"] < 0.01 and e["effort_rms_us"]["collective"] < 1.5
    assert r.gains.roll[0] < ReplayGains.from_bandwidth().roll[0]


def test_replay_sensor_only_effect_changes_nothing(clean_log):
    fx = {"gyro_bias": {"bx_rad_s": 0.02, "by_rad_s": 0.0, "bz_rad_s": 0.0}}
    r = closed_loop_replay([read_any(clean_log)], load_vehicle(), fx)
    assert r.metrics["baseline"] == r.metrics["extended"]
    assert r.sensor_only == ["gyro_bias"]
    text = "\n".join(report_section(r))
    assert "gyro_bias change only what the sensors read" in text


def test_replay_not_available_says_why(drag_log):
    log = read_any(drag_log)
    no_cmd = replace(log, columns={k: v for k, v in log.columns.items() if k not in CMD})
    r = closed_loop_replay(no_cmd, load_vehicle(), DRAG)
    assert not r.available and "motor commands" in r.reason
    assert r.to_json() == {"available": False, "reason": r.reason}
    no_att = replace(log, columns={k: v for k, v in log.columns.items() if k not in QUAT})
    r = closed_loop_replay([no_att], load_vehicle(), DRAG)
    assert not r.available and "attitude" in r.reason
    bare = replace(log, columns={k: v for k, v in log.columns.items()
                                 if k not in CMD and not k.startswith("w")})
    r = closed_loop_replay([bare], load_vehicle(), {})
    assert not r.available and r.reason.startswith("not available:") and "motor" in r.reason
    assert "## Closed-loop replay" in report_section(r)[0]


def test_identify_report_has_replay_section_and_plot(drag_log, tmp_path):
    out = identify([drag_log], progress=False, report_dir=tmp_path)
    rp = out["replay"]
    assert rp["available"] and rp["windows"] >= 3
    assert rp["extended"]["horizontal_velocity_rms_m_s"] < \
        0.2 * rp["baseline"]["horizontal_velocity_rms_m_s"]
    assert (tmp_path / "replay.png").stat().st_size > 5000
    text = (tmp_path / "report.md").read_text()
    assert "## Closed-loop replay (measured vs simulated, before and after)" in text
    assert "![replay](replay.png)" in text and "| velocity error N (m/s) |" in text
