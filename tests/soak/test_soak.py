"""Soak: an hour of sim time with three ground stations (``-m soak``), and a one-minute CI cut."""
from __future__ import annotations

import pytest

from tests.soak.soak_run import soak

BLOCK_GROWTH_BOUND = 5_000


def _check(r, minutes: float) -> None:
    assert r.handler_errors == 0 and not r.crashed
    assert r.tlog_records == r.bridge_in_out == r.tlog_read_back        # nothing dropped from the tlog
    assert r.max_heartbeat_gap_s <= 1.0 + 1e-6                          # never late (sim time)
    assert r.client_gaps_outside_outages_s == 0.0
    assert min(r.gcs_rx) > 150 * minutes * 60 / 60
    assert r.param_values_rx >= r.param_sets
    assert r.blocks[-1] - r.blocks[min(2, len(r.blocks) - 1)] < BLOCK_GROWTH_BOUND


def test_soak_one_minute_cut_of_the_soak_run(tmp_path):
    r = soak(60.0, tmp_path / "soak.tlog")
    _check(r, 1.0)
    assert r.toggles >= 1 and r.flights == 1


@pytest.mark.soak
def test_soak_one_hour_three_gcs_parameter_traffic_and_fault_toggles(tmp_path):
    r = soak(3600.0, tmp_path / "soak.tlog")
    print(r)
    _check(r, 60.0)
    assert r.flights == 12 and r.outages == 10      # every other toggle of SIM_GCS_FAIL_S
