"""The streams scheduler's phase groups (gcs_bridge/streams.py ``due_rows``: one compare per group
of rows sharing a due time and an interval) give the rows, the next due time and every row's due
time of the walk over every streaming row (``grouped = False``), tick by tick, through seeded
runs at 100 and 400 Hz ticks with long ticks that fall behind, clock jumps, SET_MESSAGE_INTERVAL
(set, default, disable, unknown and fixed ids) and REQUEST_DATA_STREAM (every group, start and
stop) mid-run, and the walk switched on and off mid-run."""
from __future__ import annotations

import random

import pytest

from gcs_bridge.streams import STREAMS, StreamScheduler


def _ops(seed: int, tick_us: int, steps: int):
    rng = random.Random(seed)
    ids = [sd.msg_id for sd in STREAMS] + [9999]
    ops = []
    for _ in range(steps):
        r = rng.random()
        if r < 0.03:
            ops.append(("interval", rng.choice(ids),
                        rng.choice((-1, 0, 2_500, 5_000, 20_000, 100_000, 333_333, 1_000_000))))
        elif r < 0.05:
            ops.append(("group", rng.choice((0, 1, 2, 3, 6, 10, 11, 12)),
                        rng.choice((0, 1, 3, 4, 10, 50)), rng.random() < 0.7))
        elif r < 0.06:
            ops.append(("toggle",))
        ops.append(("tick", rng.choice((tick_us,) * 20 + (1, 777, 3 * tick_us, 250_000, 1_500_000))))
    return ops


def _run(ops, grouped: bool, toggles: bool):
    s = StreamScheduler(STREAMS, 0)
    s.grouped = grouped
    now, trace = 0, []
    for op in ops:
        if op[0] == "interval":
            trace.append(s.set_interval(op[1], op[2], now))
        elif op[0] == "group":
            trace.append(s.set_group_rate(op[1], op[2], op[3], now))
        elif op[0] == "toggle":
            if toggles:
                s.grouped = not s.grouped
        else:
            now += op[1]
            trace.append((now, tuple(s.due_rows(now)), s.next_due_us, tuple(s._next)))
    return trace


@pytest.mark.parametrize("tick_us", [10_000, 2_500])
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_phase_groups_give_the_row_walk_tick_by_tick(seed, tick_us):
    ops = _ops(seed, tick_us, 4000)
    walk = _run(ops, grouped=False, toggles=False)
    assert _run(ops, grouped=True, toggles=False) == walk
    assert _run(ops, grouped=True, toggles=True) == walk
    busy = [t for t in walk if isinstance(t, tuple) and t[1]]
    assert len(busy) > 300 and any(len(t[1]) > 5 for t in busy)


def test_the_default_table_falls_due_in_one_group_per_rate_merged_in_table_order():
    s = StreamScheduler(STREAMS, 0)
    rates = {s._interval[i] for i in s._active}
    assert len(s._groups) == len(rates) == 6          # 10, 5, 4, 2, 1 and 0.5 Hz
    first = s.due_rows(0)
    assert list(first) == sorted(first) == list(s._active)
    rows = s.due_rows(1_000_000)                     # every rate but 0.5 Hz at once
    assert list(rows) == [i for i in s._active if s._defs[i].name != "HOME_POSITION"]
    assert not s.due_rows(1_000_000)                 # nothing twice
    only = s.due_rows(1_100_000)                     # the 10 Hz group alone: its own rows
    assert [s._defs[i].name for i in only] == ["ATTITUDE", "ATTITUDE_QUATERNION",
                                               "HIGHRES_IMU", "ATTITUDE_TARGET"]
