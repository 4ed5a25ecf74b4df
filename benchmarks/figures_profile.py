"""Figure (a) per part: where a full-stack frame's CPU time goes.

The full-stack flight of ``figures_stack`` (same scenario, rates, oversampling and MAVLink sink)
flown once more with a stopwatch on every scheduler task (the scheduler's own per-task
statistics), on the parts of each oversampling pass (fault update, plant advance, sensor
update, firmware spin), on the per-frame slow sensors, the scheduler tick and the whole frame.

Reading the process CPU clock is a system call (≈ 1.5 µs here, and it slows the code after it),
so the parts are timed with the cheap monotonic clock (``perf_counter_ns``, ≈ 0.2 µs) and the
CPU clock is read once per frame: a frame whose wall time exceeds its CPU time (the process was
preempted inside it: the machine is shared) is dropped from every part's total, so the parts
are CPU time.  Each interval is corrected by the calibrated cost of the readings and timed calls
inside it.  ``unattributed_us_per_frame`` (the uninstrumented frame of a second flight less the
parts) is what the correction leaves (the corrected parts overshoot by ≈ 10 % on the project's
machine, most of it in ``runner_frame_glue``, the group around the most timed calls); read the
parts as shares (``share_of_frame``) of the uninstrumented ``cpu_us_per_frame``.  Bridge tasks are the scheduler rows whose function lives in
``gcs_bridge``.
"""
from __future__ import annotations

import time

from benchmarks.figures_stack import UdpSink, build_app

#: a frame whose wall time exceeds its CPU time by more than this (µs, plus 2 %) was preempted
PREEMPTED_SLACK_US = 3.0


class Watch:
    """Monotonic µs (float), counting its own readings and the timed calls."""

    def __init__(self) -> None:
        self.n = 0          # readings
        self.calls = 0      # calls through a timed wrapper
        self.reading_us = 0.0
        self.wrapper_us = 0.0

    def __call__(self) -> float:
        self.n += 1
        return time.perf_counter_ns() / 1000.0

    def wrap(self, fn, pending: dict, key: str):
        """``fn`` timed into ``pending[key]`` (µs), less the readings and timed calls inside."""
        def timed(*args, **kwargs):
            n0, k0, t0 = self.n, self.calls, self()
            out = fn(*args, **kwargs)
            t1 = self()
            self.calls += 1
            pending[key] += (t1 - t0) - self.reading_us * (self.n - n0 - 1) - self.wrapper_us * (self.calls - k0 - 1)
            return out
        return timed

    def calibrate(self, n: int = 5_000, repeat: int = 7) -> None:
        """The cost of one reading and the time a timed call adds outside its own interval
        (CPU time of batches of ``n``, the best of ``repeat``), then the counters from zero."""
        cpu = time.process_time_ns

        def best_of(fn) -> float:
            best = float("inf")
            for _ in range(repeat):
                t0 = cpu()
                fn()
                best = min(best, (cpu() - t0) / 1000.0 / n)
            return best

        def readings():
            for _ in range(n):
                self()

        def noop():
            return None
        timed = self.wrap(noop, {"x": 0.0}, "x")

        def bare_calls():
            for _ in range(n):
                noop()

        def timed_calls():
            for _ in range(n):
                timed()

        self.reading_us = best_of(readings)
        self.wrapper_us = max(best_of(timed_calls) - best_of(bare_calls) - 2 * self.reading_us, 0.0)
        self.n = self.calls = 0


def _bridge_task(task) -> bool:
    return (getattr(task.fn, "__module__", "") or "").startswith("gcs_bridge")


_PARTS = ("faults_update", "plant_advance", "update_sensors", "firmware_spin", "update_slow",
          "scheduler_tick", "step_frame", "frame")


def _fly(loop_rate_hz: int, spins_per_frame: int, duration_s: float, instrument: bool) -> dict:
    sink = UdpSink()
    app = build_app(loop_rate_hz, spins_per_frame, [f"udpout:127.0.0.1:{sink.port}"])
    sim = app.sim
    frames = [0]

    def drain(_sim) -> bool:
        frames[0] += 1
        if frames[0] % 50 == 0:
            sink.drain()
        return False

    try:
        if not instrument:
            c0 = time.process_time()
            sim.run(duration_s, until=drain)
            return {"frames": sim.frames, "cpu_us_per_frame": (time.process_time() - c0) / sim.frames * 1e6}
        return _fly_instrumented(sim, duration_s, drain)
    finally:
        app.close()
        sink.close()


def _fly_instrumented(sim, duration_s: float, drain) -> dict:
    watch = Watch()
    watch.calibrate()
    sch = sim.firmware.scheduler
    # the scheduler times each task with its stopwatch (its budget statistics); SitlApp builds
    # the firmware without one, so the benchmark hands it this one
    sch._stopwatch = watch
    stats = [(t, sch.stats(t.name)) for t in sch.tasks]
    pending = dict.fromkeys(_PARTS, 0.0)
    kept = dict.fromkeys(_PARTS, 0.0)
    task_us = {t.name: 0.0 for t, _ in stats}
    task_runs = {t.name: 0 for t, _ in stats}
    for key, obj, name in (("faults_update", sim.faults, "update"), ("plant_advance", sim.plant, "advance"),
                           ("update_sensors", sim.hal, "update_sensors"), ("firmware_spin", sim.firmware, "spin"),
                           ("update_slow", sim.hal, "update_slow"), ("scheduler_tick", sim.firmware, "tick")):
        setattr(obj, name, watch.wrap(getattr(obj, name), pending, key))
    step = watch.wrap(sim.step_frame, pending, "step_frame")
    state = {"cpu": None, "wall": None, "snap": None, "n": 0, "kept": 0, "dropped": 0}

    def close_frame() -> None:
        """Keep the frame that just ended if it ran without preemption, else drop its parts."""
        wall = watch()
        cpu = time.process_time_ns() / 1000.0           # after the wall reading: in the bookkeeping
        if state["cpu"] is not None:
            d_wall = wall - state["wall"]
            d_cpu = cpu - state["cpu"]
            snap = state["snap"]
            if d_wall - d_cpu <= PREEMPTED_SLACK_US + 0.02 * d_cpu:
                state["kept"] += 1
                pending["frame"] = d_wall - watch.reading_us * (watch.n - state["n"]) \
                    - watch.wrapper_us * (watch.calls - state["calls"]) - state["book"]
                for k in _PARTS:
                    kept[k] += pending[k]
                for (t, st), (us0, runs0) in zip(stats, snap):
                    task_us[t.name] += st.total_us - us0 - watch.reading_us * (st.runs - runs0)
                    task_runs[t.name] += st.runs - runs0
            else:
                state["dropped"] += 1
        for k in _PARTS:
            pending[k] = 0.0
        state["snap"] = [(st.total_us, st.runs) for _, st in stats]
        state["book"] = watch() - wall            # this bookkeeping's own time, out of the frame
        state["n"], state["calls"] = watch.n, watch.calls
        state["cpu"], state["wall"] = cpu, wall

    def step_frame():
        close_frame()
        return step()

    sim.step_frame = step_frame
    sim.run(duration_s, until=drain)
    close_frame()
    n = max(state["kept"], 1)
    tasks = {t.name: {"rate_hz": t.rate_hz, "runs": task_runs[t.name], "bridge": _bridge_task(t),
                      "us_per_run": task_us[t.name] / max(task_runs[t.name], 1),
                      "us_per_frame": task_us[t.name] / n} for t, _ in stats}
    return {"frames": sim.frames, "frames_kept": state["kept"], "frames_dropped_preempted": state["dropped"],
            "reading_cost_us": watch.reading_us, "wrapper_cost_us": watch.wrapper_us,
            "tasks": tasks, "parts_us_per_frame": {k: v / n for k, v in kept.items()}}


def stack_profile(loop_rate_hz: int = 100, spins_per_frame: int = 5, duration_s: float = 10.0) -> dict:
    """CPU µs per frame of every scheduler task, of the passes and of the bridge, with the rest."""
    plain = _fly(loop_rate_hz, spins_per_frame, duration_s, instrument=False)
    prof = _fly(loop_rate_hz, spins_per_frame, duration_s, instrument=True)
    per, tasks = prof["parts_us_per_frame"], prof["tasks"]
    bridge = sum(t["us_per_frame"] for t in tasks.values() if t["bridge"])
    firmware_tasks = sum(t["us_per_frame"] for t in tasks.values() if not t["bridge"])
    passes = per["faults_update"] + per["plant_advance"] + per["update_sensors"] + per["firmware_spin"]
    total = plain["cpu_us_per_frame"]
    groups = {
        "passes": passes,
        "update_slow": per["update_slow"],
        "firmware_tasks": firmware_tasks,
        "bridge_tasks": bridge,
        "scheduler_own": per["scheduler_tick"] - firmware_tasks - bridge,
        "runner_frame_glue": per["step_frame"] - passes - per["update_slow"] - per["scheduler_tick"],
        "run_loop_and_sink": per["frame"] - per["step_frame"],
    }
    measured = sum(groups.values())          # = the instrumented frame less the corrections
    scale = total / measured if measured > 0 else None
    return {"loop_rate_hz": loop_rate_hz, "spins_per_frame": spins_per_frame, "sim_s": duration_s,
            "frames": prof["frames"], "frames_kept": prof["frames_kept"],
            "frames_dropped_preempted": prof["frames_dropped_preempted"], "cpu_us_per_frame": total,
            "cpu_us_per_frame_instrumented_corrected": measured,
            "reading_cost_us": prof["reading_cost_us"], "wrapper_cost_us": prof["wrapper_cost_us"],
            "unattributed_us_per_frame": total - measured,
            "groups_us_per_frame": groups,
            "share_of_frame": {k: v / measured for k, v in groups.items()} if measured > 0 else None,
            "scale_to_uninstrumented": scale,
            "passes_us_per_frame": {k: per[k] for k in ("faults_update", "plant_advance", "update_sensors",
                                                         "firmware_spin")},
            "tasks": tasks}


def format_profile(p: dict) -> list[str]:
    """Printable lines: the groups with their shares, the passes' parts, the tasks by cost."""
    g, s = p["groups_us_per_frame"], p["share_of_frame"] or {}
    return [f"per part, CPU µs/frame of {p['cpu_us_per_frame']:.1f} (instrumented, corrected: "
            f"{p['cpu_us_per_frame_instrumented_corrected']:.1f}): "
            + ", ".join(f"{k} {v:.1f} ({100 * s.get(k, 0.0):.0f} %)" for k, v in g.items()),
            "        passes: " + ", ".join(f"{k} {v:.1f}" for k, v in p["passes_us_per_frame"].items()),
            "        tasks: " + ", ".join(f"{k} {t['us_per_frame']:.1f}" for k, t in
                                          sorted(p["tasks"].items(), key=lambda kv: -kv[1]["us_per_frame"]))]
