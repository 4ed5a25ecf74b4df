"""The scheduler's run counters as plain per-entry counters (a fused run counts once in its own
counter; a row's ``runs`` sums its own count and its fused runs' counts when read): every row's
``stats(name).runs`` and ``table()`` equal the counts of the rows run one by one at every frame,
across fusing, ``add_tasks``, a stopwatch set and cleared, and a raising row."""
from __future__ import annotations

import random

import pytest

from fcsim.config import load_vehicle
from fcsim.plant import jit
from fcsim.sitl_app import SitlApp, SitlOptions
from firmware_model.firmware import Firmware
from firmware_model.scheduler import Scheduler, Task
from gcs_bridge.transport import LoopbackTransport


def _table(rng: random.Random, rate: int, log: list) -> list[Task]:
    rates = [r for r in (rate, rate // 2, rate // 4, rate // 8, 10, 1) if r and rate % r == 0]
    tasks = []
    for i, prio in enumerate(rng.sample(range(0, 200), 9)):
        r = rng.choice(rates)
        tasks.append(Task(f"t{i}", (lambda n=f"t{i}": log.append(n)), r, 10, prio,
                          rng.randrange(rate // r)))
    return tasks


def _due(tasks, rate: int, frame: int) -> list[str]:
    return [t.name for t in sorted(tasks, key=lambda t: t.priority)
            if frame % (rate // t.rate_hz) == t.phase]


@pytest.mark.parametrize("seed", range(6))
def test_counts_equal_the_rows_due_at_every_frame(seed):
    rng = random.Random(seed)
    rate = rng.choice((100, 400))
    log: list[str] = []
    tasks = _table(rng, rate, log)
    s = Scheduler(rate, tasks)
    by_prio = [t.name for t in sorted(tasks, key=lambda t: t.priority)]
    want = {t.name: 0 for t in tasks}
    extra: list[Task] = []
    t_sw = [0]

    def sw():
        t_sw[0] += 1
        return t_sw[0]
    for frame in range(1, 3 * rate + 1):
        if frame == 7:                        # three fusions of adjacent rows in the order
            i = rng.randrange(len(by_prio) - 5)
            s.fuse(tuple(by_prio[i:i + 3]), lambda: None)
            s.fuse(tuple(by_prio[i:i + 2]), lambda: None)
            s.fuse(tuple(by_prio[i + 4:i + 6]), lambda: None)
        if frame == rate // 2:
            extra.append(Task("late", lambda: None, rate, 0, 1000))
            s.add_tasks(extra)
            want["late"] = 0
        if frame == rate:
            s._stopwatch = sw
        if frame == rate + 13:
            s._stopwatch = None
        s.tick()
        for n in _due(tasks + extra, rate, frame):
            want[n] += 1
        assert {n: s.stats(n).runs for n in want} == want, frame
    assert s.table().count("\n") == len(want) + 1
    for line in s.table().splitlines()[2:]:
        name, *_, runs = line.split()
        assert int(runs) == want[name]


def test_a_raising_fused_run_counts_no_row_and_runs_can_be_set():
    def boom():
        raise RuntimeError("boom")
    s = Scheduler(100, [Task("a", lambda: None, 100, 0, 0), Task("b", lambda: None, 100, 0, 1),
                        Task("c", lambda: None, 100, 0, 2)])
    s.tick()
    s.fuse(("a", "b"), boom)
    with pytest.raises(RuntimeError):
        s.tick()
    assert [s.stats(n).runs for n in "abc"] == [1, 1, 1]
    s.fuse(("a", "b"), lambda: None)
    s.tick()
    s.stats("b").runs = 10                   # a reset through the counter (as before: one row)
    assert [s.stats(n).runs for n in "abc"] == [2, 10, 2]
    s.tick()
    assert [s.stats(n).runs for n in "abc"] == [3, 11, 3]
    assert "TaskStats(runs=11," in repr(s.stats("b"))


def _tables(monkeypatch, fuse: bool, rate: int, params: dict) -> list[str]:
    monkeypatch.setattr(Firmware, "fuse_fast_loop", fuse)
    vehicle_end, _ = LoopbackTransport.pair()
    app = SitlApp(SitlOptions(vehicle=load_vehicle(), transports=[vehicle_end], seed=3,
                              loop_rate_hz=rate, params=dict(params)))
    out = []
    try:
        sim = app.sim
        while sim.time_s < 2.2:
            sim.step_frame()
            out.append(sim.firmware.scheduler.table())
    finally:
        app.close()
        monkeypatch.undo()
    return out


@pytest.mark.skipif(not jit._enabled(), reason="FCSIM_JIT=0: no compiled laws to fuse")
@pytest.mark.parametrize("rate, params", [(400, {}), (100, {"SCHED_AQ_ORDER": 1})])
def test_a_flights_table_equals_the_rows_one_by_one_at_every_frame(monkeypatch, rate, params):
    fused = _tables(monkeypatch, True, rate, params)
    rows = _tables(monkeypatch, False, rate, params)
    assert len(fused) == len(rows) > 2 * rate
    for k, (a, b) in enumerate(zip(fused, rows)):
        assert a == b, k
