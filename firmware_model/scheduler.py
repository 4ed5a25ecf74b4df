"""Tick-based task scheduler with AeroQuad's frame semantics (AeroQuad v3.2
``AeroQuad/AeroQuad.ino`` ``loop()``), in the form of ArduPilot's scheduler table
(``libraries/AP_Scheduler``): one row per task with its rate, budget and priority.

Each ``tick()`` is one frame of the base loop (100 Hz for AeroQuad, 400 Hz
for later firmwares).  The frame counter is incremented *first*, then every
task whose ``frame % divisor == phase`` runs, in ascending ``priority``
(``divisor = loop_rate_hz // rate_hz``).  So, as on the board, the first
tick is frame 1: 100 Hz tasks run on it, 50 Hz tasks on even frames, a 1 Hz
task with phase 0 first on frame 100.  ``phase`` reproduces AeroQuad's
staggering of its three 10 Hz tasks into consecutive frames: phases 0, 1, 2
land on frames 10, 11, 12, ... (``%10 == 0``, then the next two frames); the
board's tasks 2 and 3 also fire on frames 1 and 2, as phases 1 and 2 do.

Fused runs (:meth:`Scheduler.fuse`): rows that are due consecutively in a frame may run as
one call of a function that does exactly what the rows do in that order (ArduCopter runs
``ins.update``, ``read_AHRS`` and the rate controller back to back in its fast loop), counted as
a run of each row; the table, the order and the counters are the rows'.

Budgets are statistics only: when a ``stopwatch`` (a callable returning µs,
e.g. from ``fcsim/pacing.py``) is injected, each run is timed into
``max_us``/``overruns``; without one nothing is measured.  Budgets never
change what runs, so a run stays deterministic.  A task that raises
propagates out of ``tick()`` (the frame is left half done, like a crash).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Iterable


@dataclass(frozen=True, slots=True)
class Task:
    """One row of the task table.

    Parameters
    ----------
    name : str
        Unique, for stats and the printed table.
    fn : callable
        Called with no arguments (modules close over their HAL and bus).
    rate_hz : int
        Must divide the scheduler's ``loop_rate_hz``.
    budget_us : int, optional
        Expected worst-case run time; only compared, never enforced.
    priority : int, optional
        Unique; lower runs earlier within a frame.
    phase : int, optional
        Frame offset in ``0 .. divisor-1``.
    """

    name: str
    fn: Callable[[], object]
    rate_hz: int
    budget_us: int = 0
    priority: int = 0
    phase: int = 0


class _Count:
    """One due-list entry's run counter: the tick's ``runs += 1`` is a plain slot increment."""

    __slots__ = ("runs",)

    def __init__(self, runs: int = 0) -> None:
        self.runs = runs


class TaskStats:
    """Per-task counters (mutable, owned by the scheduler; read them only).

    ``runs`` always counts; ``max_us``, ``total_us`` and ``overruns``
    (run time above a non-zero budget) stay 0 without a stopwatch.  ``runs`` is the row's own
    count plus the count of each fused run containing it (summed when read: a fused run counts
    once, in its own counter, not once per row).
    """

    __slots__ = ("_own", "_fused", "max_us", "total_us", "overruns")

    def __init__(self) -> None:
        self._own = _Count()
        #: the counters of the fused runs this row is part of (see Scheduler.fuse)
        self._fused: tuple[_Count, ...] = ()
        self.max_us = 0
        self.total_us = 0
        self.overruns = 0

    @property
    def runs(self) -> int:
        n = self._own.runs
        for c in self._fused:
            n += c.runs
        return n

    @runs.setter
    def runs(self, v: int) -> None:
        self._own.runs += v - self.runs

    def _fold(self) -> None:
        """The fused runs' counts into the row's own (before the due-lists are built again)."""
        self._own.runs = self.runs
        self._fused = ()

    def __repr__(self) -> str:
        return (f"TaskStats(runs={self.runs}, max_us={self.max_us}, "
                f"total_us={self.total_us}, overruns={self.overruns})")


class Scheduler:
    """Runs a validated task table one frame per :meth:`tick`.

    Parameters
    ----------
    loop_rate_hz : int
        Base frame rate; every task rate must divide it.
    tasks : iterable of Task
        The firmware's table; other owners (the MAVLink bridge) append theirs
        with :meth:`add_tasks`.
    stopwatch : callable returning int µs, optional
        Enables run-time statistics.

    Raises
    ------
    ValueError
        Naming the offending task: non-integer or non-dividing rate, phase
        outside ``0..divisor-1``, duplicate priority or name, negative
        budget, non-callable ``fn``.
    """

    __slots__ = ("loop_rate_hz", "frame", "_tasks", "_divisors", "_stats", "_slots",
                 "_period", "_sw", "_fusions")

    def __init__(self, loop_rate_hz: int, tasks: Iterable[Task],
                 stopwatch: Callable[[], int] | None = None) -> None:
        if isinstance(loop_rate_hz, bool) or not isinstance(loop_rate_hz, int) or loop_rate_hz <= 0:
            raise ValueError(f"Scheduler: loop_rate_hz must be a positive int, got {loop_rate_hz!r}")
        self.loop_rate_hz = loop_rate_hz
        self.frame = 0
        self._sw = stopwatch
        self._stats: dict[str, TaskStats] = {}
        #: (row names, fn) of every fused run, longest first (see fuse)
        self._fusions: tuple[tuple[tuple[str, ...], Callable[[], object]], ...] = ()
        self._build(tuple(tasks))

    def fuse(self, names: tuple[str, ...], fn: Callable[[], object]) -> None:
        """Run the rows ``names`` as one call of ``fn`` in every frame where they are due
        consecutively, in that order (no other row between them); each counts a run.

        ``fn`` must do exactly what calling the rows' own fns in that order does (it may take
        a shortcut only where it is proven the same, and call the rows' fns otherwise).
        Longer fusions take a frame's rows first; a frame where the rows are not all due, or
        not adjacent, runs them one by one (or a shorter fusion).  With a stopwatch nothing is
        fused (each row is timed on its own).  Kept over :meth:`add_tasks`.

        Raises ``ValueError`` for fewer than two names, a name not in the table, a repeated
        name or a non-callable ``fn``.
        """
        names = tuple(names)
        known = {t.name for t in self._tasks}
        if len(names) < 2 or len(set(names)) != len(names):
            raise ValueError(f"Scheduler.fuse: {names!r} must name two or more distinct rows")
        for n in names:
            if n not in known:
                raise ValueError(f"Scheduler.fuse: no task named {n!r}")
        if not callable(fn):
            raise ValueError(f"Scheduler.fuse {names!r}: fn is not callable")
        fusions = [f for f in self._fusions if f[0] != names] + [(names, fn)]
        fusions.sort(key=lambda f: -len(f[0]))
        self._fusions = tuple(fusions)
        self._build(self._tasks)

    def add_tasks(self, tasks: Iterable[Task]) -> None:
        """Append rows to the table after construction (ArduCopter's GCS tasks are rows
        of the same table, added by the code that owns them).

        The whole table is validated again (same errors as the constructor; on an error
        the table is unchanged); the frame counter and the counters of existing tasks
        carry on.
        """
        self._build(self._tasks + tuple(tasks))

    def add_task(self, task: Task) -> None:
        """One row; see :meth:`add_tasks`."""
        self.add_tasks((task,))

    def _build(self, tasks: tuple[Task, ...]) -> None:
        loop_rate_hz = self.loop_rate_hz
        ordered = sorted(tasks, key=lambda t: t.priority)
        seen_prio: dict[int, str] = {}
        seen_name: set[str] = set()
        divisors: list[int] = []
        for t in ordered:
            where = f"Scheduler task {t.name!r}"
            if not callable(t.fn):
                raise ValueError(f"{where}: fn is not callable")
            if t.name in seen_name:
                raise ValueError(f"{where}: duplicate task name")
            if t.priority in seen_prio:
                raise ValueError(f"{where}: priority {t.priority} already used by "
                                 f"{seen_prio[t.priority]!r}")
            r = t.rate_hz
            if isinstance(r, bool) or not isinstance(r, int) or r <= 0:
                raise ValueError(f"{where}: rate_hz must be a positive int, got {r!r}")
            if loop_rate_hz % r:
                raise ValueError(f"{where}: rate_hz {r} does not divide loop_rate_hz "
                                 f"{loop_rate_hz}")
            div = loop_rate_hz // r
            if not (isinstance(t.phase, int) and 0 <= t.phase < div):
                raise ValueError(f"{where}: phase {t.phase!r} must be in 0..{div - 1}")
            if t.budget_us < 0:
                raise ValueError(f"{where}: budget_us {t.budget_us} is negative")
            seen_prio[t.priority] = t.name
            seen_name.add(t.name)
            divisors.append(div)
        self._tasks: tuple[Task, ...] = tuple(ordered)
        self._divisors: tuple[int, ...] = tuple(divisors)
        self._stats = {t.name: self._stats.get(t.name) or TaskStats() for t in ordered}
        for st in self._stats.values():
            st._fold()
        # Precomputed due-lists over one hyper-period (lcm of divisors, which
        # divides loop_rate_hz), so a tick is one modulo and one list walk.
        period = math.lcm(*divisors) if divisors else 1
        fusions = () if self._sw is not None else tuple(
            f for f in self._fusions if all(n in seen_name for n in f[0]))
        # each fused run's counter, one per fusion, added to its rows' stats
        counts = {}
        for rows, _ in fusions:
            counts[rows] = c = _Count()
            for r in rows:
                self._stats[r]._fused += (c,)
        # without a stopwatch an entry is (fn, counter); with one (fn, counter, stats, budget)
        self._slots: tuple[tuple[tuple, ...], ...] = tuple(
            self._fused([t for t, d in zip(ordered, divisors) if k % d == t.phase], fusions,
                        counts)
            for k in range(period))
        self._period = period

    def _fused(self, due: list[Task], fusions, counts: dict) -> tuple:
        """One slot's entries: the due rows, runs of fused rows replaced by their fn."""
        out = []
        names = [t.name for t in due]
        i = 0
        while i < len(due):
            for rows, fn in fusions:
                n = len(rows)
                if tuple(names[i:i + n]) == rows:
                    out.append((fn, counts[rows]))
                    i += n
                    break
            else:
                t = due[i]
                st = self._stats[t.name]
                out.append((t.fn, st._own) if self._sw is None else
                           (t.fn, st._own, st, t.budget_us))
                i += 1
        return tuple(out)

    @property
    def _stopwatch(self) -> Callable[[], int] | None:
        """The stopwatch (None: no timing); setting one (a profiler's) unfuses the rows."""
        return self._sw

    @_stopwatch.setter
    def _stopwatch(self, sw: Callable[[], int] | None) -> None:
        self._sw = sw
        self._build(self._tasks)

    @property
    def tasks(self) -> tuple[Task, ...]:
        """The table in run (priority) order."""
        return self._tasks

    def stats(self, name: str) -> TaskStats:
        """Counters of task ``name`` (``KeyError`` if absent)."""
        return self._stats[name]

    def tick(self) -> None:
        """Advance one frame and run the tasks due in it, in priority order."""
        frame = self.frame + 1
        self.frame = frame
        due = self._slots[frame % self._period]
        sw = self._sw
        if sw is None:
            for fn, count in due:
                fn()
                count.runs += 1
            return
        for fn, count, st, budget in due:
            t0 = sw()
            fn()
            elapsed = sw() - t0
            count.runs += 1
            st.total_us += elapsed
            if elapsed > st.max_us:
                st.max_us = elapsed
            if budget and elapsed > budget:
                st.overruns += 1

    def table(self) -> str:
        """Printable task table (name, rate, phase, budget, priority, runs)."""
        head = ("name", "rate_hz", "phase", "budget_us", "priority", "runs")
        rows = [head] + [(t.name, str(t.rate_hz), str(t.phase), str(t.budget_us),
                          str(t.priority), str(self._stats[t.name].runs)) for t in self._tasks]
        widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
        lines = [f"scheduler @ {self.loop_rate_hz} Hz, frame {self.frame}"]
        for r in rows:
            lines.append("  ".join(c.ljust(w) if i == 0 else c.rjust(w)
                                   for i, (c, w) in enumerate(zip(r, widths))))
        return "\n".join(lines)
