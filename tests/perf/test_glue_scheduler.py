"""The scheduler's run counters, computed from the frame counter when read, equal a count
of the completed calls: random tables, rows added mid-run, a stopwatch switched on and
off, a task that raises (with and without a stopwatch, its callable in one row or two)."""
from __future__ import annotations

import numpy as np
import pytest

from firmware_model.scheduler import Scheduler, Task


class _Boom(Exception):
    pass


def test_runs_equal_the_completed_calls():
    rng = np.random.default_rng(21)
    for trial in range(20):
        rate = int(rng.choice([100, 400]))
        done: dict[str, int] = {}
        fail = {"name": None}

        def task(name):
            def fn():
                if fail["name"] == name:
                    fail["name"] = None
                    raise _Boom(name)
                done[name] = done.get(name, 0) + 1
            return fn

        rates = [r for r in (1, 2, 5, 10, 20, 25, 50, 100, 200, 400) if rate % r == 0]

        def rows(first, n):
            out = []
            for i in range(first, first + n):
                r = int(rng.choice(rates))
                out.append(Task(f"t{i}", task(f"t{i}"), r, priority=i,
                                phase=int(rng.integers(0, rate // r))))
            return out

        s = Scheduler(rate, rows(0, 5))
        names = [f"t{i}" for i in range(5)]
        for k in range(1500):
            if k == 400:
                s.add_tasks(rows(5, 3))
                names += ["t5", "t6", "t7"]
            if k == 700:
                s._stopwatch = lambda: 0
            if k == 1100:
                s._stopwatch = None
            if k % 97 == 13:
                fail["name"] = str(rng.choice(names))
            try:
                s.tick()
            except _Boom:
                pass
            fail["name"] = None
            if k % 50 == 0 or k == 1499:
                assert {n: s.stats(n).runs for n in names} == \
                    {n: done.get(n, 0) for n in names}, (trial, k)


@pytest.mark.parametrize("stopwatch", [None, lambda: 0])
def test_a_callable_in_two_rows_that_raises_is_counted_by_row(stopwatch):
    calls = [0]

    def shared():
        calls[0] += 1
        if calls[0] == 4:                      # frame 2's second row
            raise _Boom()

    s = Scheduler(100, [Task("a", shared, 100, priority=0), Task("b", shared, 100, priority=1),
                        Task("c", lambda: None, 100, priority=2)], stopwatch=stopwatch)
    s.tick()
    with pytest.raises(_Boom):
        s.tick()
    s.tick()
    assert [s.stats(n).runs for n in "abc"] == [3, 2, 2]
