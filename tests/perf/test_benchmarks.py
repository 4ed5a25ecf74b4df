"""The benchmark harness itself: figures are well-formed, consistent with their definitions and
compare like with like; one generous floor on the CPU-time real-time factor (wall figures are
not asserted: the machine is shared)."""
from __future__ import annotations

import numpy as np

import pytest

from benchmarks import run as bench_run
from benchmarks.figures_stack import fly_full_stack


#: full stack at 100 Hz, 5 IMU passes/frame, MAVLink on, in CPU time: 38–40× in
#: docs/performance.md, 33–37× for the second 1 s flight of a process on a loaded machine
#: (the first pays its warm-up: 16–25×); a third of it fails on a real slow-down: ~0.5 ms of
#: extra work per frame (a busy wait, a lost fast path) gave 5.6–7.6×
RTF_CPU_FLOOR = 12.0


def test_full_stack_figure_streams_to_the_sink_and_reference_path_flies_the_same():
    fast = fly_full_stack(100, 5, 1.0)
    ref = fly_full_stack(100, 5, 1.0, reference=True)
    assert fast["outcome"] == "complete" and fast["spins_per_frame"] == 5
    # the sink counts datagrams; the bridge sends the frames of one tick in one datagram
    # (docs/mavlink.md, Endpoints), so fewer datagrams than messages arrive, none empty
    assert fast["mavlink_tx"] > 10 and 0 < fast["sink_received"] <= fast["mavlink_tx"]
    assert fast["rtf"] == pytest.approx(fast["sim_s"] / fast["wall_s"])
    assert fast["rtf_cpu"] == pytest.approx(fast["sim_s"] / fast["cpu_s"])
    assert fast["us_per_frame"] == pytest.approx(fast["wall_s"] / 100 * 1e6)   # 1 s at 100 Hz
    assert fast["cpu_s"] <= 1.05 * fast["wall_s"] + 0.01          # one thread: CPU never beats the wall
    best = max(fast["rtf_cpu"], fly_full_stack(100, 5, 1.0)["rtf_cpu"])     # the second one is warm
    assert best >= RTF_CPU_FLOOR, (fast, best)
    np.testing.assert_allclose(fast["final_position_ned_m"], ref["final_position_ned_m"], atol=1e-12)


def test_verdicts_judge_each_target_on_wall_and_cpu_figures():
    results = {"full_stack_100": {"headline": {"rtf": 150.0, "rtf_cpu": 210.0}, "peak_rss_mb": 250.0},
               "plant_step": {"compiled_us_per_step_per_call": 2.5, "compiled_us_per_step_per_call_cpu": 1.5},
               "startup": {"first_heartbeat_s": 1.2, "fresh_cache_first_heartbeat_s": 1.5}}
    rows = {r["target"]: r for r in bench_run._verdicts(results)}
    rtf = rows["full_stack_100: real-time factor (spins_per_frame=5, MAVLink on)"]
    assert rtf["met"] is False and rtf["met_cpu"] is True and rtf["fraction_of_goal"] == 0.75
    step = rows["plant step compiled (per Plant.advance(1) call)"]
    assert step["met"] is False and step["met_cpu"] is True
    assert rows["full_stack_100: peak RSS"]["met"] is True
    assert rows["first heartbeat after start, warm numba cache"]["met"] is False       # goal 1 s
    assert rows["first heartbeat after start, fresh install (empty numba cache)"]["met"] is True   # goal 2 s
    assert rows["identify on a 90 s log"]["met"] is None          # not run: no verdict invented


def test_stack_profile_splits_the_frame_into_tasks_passes_and_bridge():
    import json
    import math

    from benchmarks.figures_profile import format_profile, stack_profile
    p = stack_profile(100, 5, 1.0)
    tasks = p["tasks"]
    assert {"imu", "estimator", "control", "gcs_rx", "gcs_telemetry"} <= set(tasks)
    assert tasks["gcs_telemetry"]["bridge"] and not tasks["control"]["bridge"]
    # 100 Hz: once a frame; its cost is a timing (the boot calibration's frames return early): the
    # test asks only that every part was measured, not how fast it is
    assert tasks["imu"]["runs"] == p["frames_kept"] and tasks["imu"]["us_per_run"] > 0.0
    g = p["groups_us_per_frame"]
    assert g["passes"] > 0.0 and g["firmware_tasks"] > 0.0 and g["bridge_tasks"] > 0.0
    assert sum(p["passes_us_per_frame"].values()) == pytest.approx(g["passes"])
    assert sum(p["share_of_frame"].values()) == pytest.approx(1.0)
    # the parts are positive CPU figures; how well they add up to the uninstrumented frame is a
    # timing and depends on the machine's load: the benchmark reports it, a unit test does not judge it
    assert p["cpu_us_per_frame"] > 0 and p["cpu_us_per_frame_instrumented_corrected"] > 0
    assert p["frames"] == 100 and p["frames_kept"] >= 30        # preempted frames are dropped, not most
    text = json.dumps(p, allow_nan=False)                      # no NaN in results.json
    assert all(math.isfinite(v) for v in g.values()) and "gcs_telemetry" in text
    assert "passes" in format_profile(p)[0]
