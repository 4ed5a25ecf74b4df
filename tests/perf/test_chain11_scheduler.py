"""``Scheduler.fuse``: rows due consecutively run as one call, counted as a run of each row."""
from __future__ import annotations

import pytest

from firmware_model.scheduler import Scheduler, Task


def _table(log):
    def row(name):
        return lambda: log.append(name)
    #  400 Hz frame: a, b every frame, x at 50 Hz (phase 0) between b and c, c every frame
    return [Task("a", row("a"), 400, 10, 0), Task("b", row("b"), 400, 10, 10),
            Task("x", row("x"), 50, 10, 20), Task("c", row("c"), 400, 10, 50),
            Task("slow", row("slow"), 10, 10, 60, 3)]


def _fused(sched, log):
    sched.fuse(("a", "b", "c"), lambda: log.append("abc"))
    sched.fuse(("a", "b"), lambda: log.append("ab"))


def test_longest_fusion_where_adjacent_else_the_shorter_one():
    log: list[str] = []
    s = Scheduler(400, _table(log))
    _fused(s, log)
    per_frame = []
    for _ in range(80):
        log.clear()
        s.tick()
        per_frame.append(tuple(log))
    # frame % 8 == 0: x sits between b and c, so a+b fused and c alone; else all three fused
    for k, calls in enumerate(per_frame, start=1):
        want = ("ab", "x", "c") if k % 8 == 0 else ("abc",)
        if k % 40 == 3:
            want += ("slow",)
        assert calls == want, k
    assert [s.stats(n).runs for n in ("a", "b", "x", "c", "slow")] == [80, 80, 10, 80, 2]
    assert "a" in s.table() and [t.name for t in s.tasks] == ["a", "b", "x", "c", "slow"]


def test_a_stopwatch_runs_and_times_every_row():
    log: list[str] = []
    t = [0]

    def sw():
        t[0] += 3
        return t[0]
    s = Scheduler(400, _table(log), stopwatch=sw)
    _fused(s, log)
    s.tick()
    assert log == ["a", "b", "c"]
    assert s.stats("a").runs == 1 and s.stats("a").total_us == 3


def test_add_tasks_keeps_the_fusions_and_a_row_between_breaks_them():
    log: list[str] = []
    s = Scheduler(400, _table(log))
    _fused(s, log)
    s.add_tasks([Task("tail", lambda: log.append("tail"), 400, 10, 1000)])
    s.tick()
    assert log == ["abc", "tail"]
    s.add_tasks([Task("mid", lambda: log.append("mid"), 400, 10, 5)])   # between a and b
    log.clear()
    s.tick()
    assert log == ["a", "mid", "b", "c", "tail"]
    assert s.stats("a").runs == 2 and s.stats("c").runs == 2 and s.stats("mid").runs == 1


@pytest.mark.parametrize("names, fn, msg", [
    (("a",), print, "two or more"),
    (("a", "a"), print, "two or more"),
    (("a", "nope"), print, "no task named 'nope'"),
    (("a", "b"), 3, "not callable"),
])
def test_fuse_refuses_bad_fusions(names, fn, msg):
    s = Scheduler(400, _table([]))
    with pytest.raises(ValueError, match=msg):
        s.fuse(names, fn)


def test_a_stopwatch_set_later_unfuses_and_clearing_it_fuses_again():
    log: list[str] = []
    s = Scheduler(400, _table(log))
    _fused(s, log)
    s._stopwatch = lambda: 0                 # as benchmarks/figures_profile.py does
    s.tick()
    assert log == ["a", "b", "c"]
    s._stopwatch = None
    log.clear()
    s.tick()
    assert log == ["abc"]
