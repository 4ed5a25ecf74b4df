"""Data-quality checks: gaps, rotor dropouts, saturation, NaN-only and stuck channels."""

import json

import numpy as np
import pytest

from fcsim.io.quality import finish


def _hover(n=400, dt=0.01, **over):
    """4 s hover, 100 Hz, all four rotors at ~1500 rad/s with a deterministic wobble."""
    t = np.arange(n) * dt
    wob = np.sin(7.0 * t)
    cols = {f"w{i}": 1500.0 + 10.0 * i + wob for i in range(1, 5)}
    cols.update({f"cmd{i}": 1500.0 + 5 * wob + i for i in range(1, 5)})
    cols.update(gx=0.01 * wob, gy=0.02 * wob, gz=0.03 * wob, ax=0.1 * wob, ay=0.1 * wob,
                az=-9.81 + 0.1 * wob)
    cols.update(over)
    return t, cols


def test_quality_reports_rotor_speed_dropout_and_excludes_it():
    t, cols = _hover()
    w3 = cols["w3"].copy()
    w3[100:150] = 0.0  # motor 3 speed reads 0 from 1.00 s to 1.49 s
    log = finish("f.csv", "csv", t, {**cols, "w3": w3}, {})
    spans = [s for s in log.quality.excluded if "motor 3" in s.reason]
    assert len(spans) == 1 and spans[0].reason == "motor 3 speed reads 0"
    assert (spans[0].t0, spans[0].t1) == pytest.approx((1.0, 1.49))
    good = log.good_mask()
    assert not good[100:150].any() and good[:100].all() and good[150:].all()


def test_quality_ignores_short_command_clip_but_excludes_long_idle():
    t, cols = _hover()
    c2 = cols["cmd2"].copy()
    c2[50:52] = 1000.0   # 2 samples: mixer clipping, not a dropout
    c2[200:260] = 1000.0  # 0.6 s at idle while the others spin: dropout
    log = finish("f.csv", "csv", t, {**cols, "cmd2": c2}, {})
    reasons = [(s.t0, s.reason) for s in log.quality.excluded]
    assert reasons == [(pytest.approx(2.0), "motor 2 command reads idle")]
    assert log.quality.saturated_fraction["cmd2"] == pytest.approx(62 / 400)


def test_quality_reports_time_gap():
    t, cols = _hover()
    t = t.copy()
    t[200:] += 0.5
    log = finish("f.csv", "csv", t, cols, {})
    assert len(log.quality.gaps) == 1
    g = log.quality.gaps[0]
    assert (g.t0, g.t1) == pytest.approx((1.99, 2.50)) and "time gap" in g.reason
    assert g in log.quality.excluded


def test_quality_reports_stuck_gyro_axis_while_others_move():
    t, cols = _hover()
    gy = cols["gy"].copy()
    gy[100:200] = gy[100]
    log = finish("f.csv", "csv", t, {**cols, "gy": gy}, {})
    stuck = [s for s in log.quality.excluded if s.reason.startswith("gy stuck")]
    assert len(stuck) == 1 and stuck[0].t0 == pytest.approx(1.0)
    assert stuck[0].t1 == pytest.approx(1.99)


def test_quality_notes_nan_only_column_and_rates():
    t, cols = _hover(mx=np.full(400, np.nan))
    log = finish("f.csv", "csv", t, cols, {})
    assert "column mx has no samples" in log.quality.notes
    assert log.quality.sample_rate_hz["gx"] == pytest.approx(100.0)


def test_quality_to_json_has_contract_excluded_entries():
    t, cols = _hover()
    cols["w3"] = cols["w3"].copy()
    cols["w3"][10:20] = 0.0
    log = finish("flight.csv", "csv", t, cols, {})
    js = json.loads(json.dumps(log.quality.to_json()))
    assert js["excluded"] == [{"log": "flight.csv", "t0": 0.1, "t1": 0.19,
                               "reason": "motor 3 speed reads 0"}]
    assert set(js) >= {"excluded", "gaps", "notes", "sample_rate_hz", "saturated_fraction"}


def test_quality_clean_hover_has_nothing_excluded():
    t, cols = _hover()
    log = finish("f.csv", "csv", t, cols, {})
    assert log.quality.excluded == () and log.quality.saturated_fraction["cmd1"] == 0.0
