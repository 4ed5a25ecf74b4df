"""What the AeroQuad-style drivers share: health bookkeeping and oversampled bursts.

A transaction that NACKs never raises: it clears :attr:`healthy` and counts
:attr:`consecutive_failures`, so the commander can notice a dead device.
:class:`OversampledAxes` is AeroQuad's ``measure*Sum`` / ``evaluate*`` pair: one
6-byte burst per main-loop pass summed per body axis, the frame takes the mean
(C integer truncation by default, as the board's ``long / int``).
"""
from __future__ import annotations

import struct
from operator import itemgetter
from array import array
from typing import Callable, Sequence

from firmware_model.hal import I2cBus


#: int64 slots of a driver's accumulator: body-axis sums x3, count, (a bus FIFO's axis order x3, spare)
ACC_SLOTS = 8


def c_div(total: int, count: int) -> int:
    """Integer division truncating toward zero, as C's ``long / int``."""
    q = abs(total) // count
    return q if total >= 0 else -q


def _axis_sums(fmt: str, pair: tuple[int, int, int], n: int) -> Callable[[bytes], tuple[int, int, int]]:
    """A function summing ``n`` bursts of three int16 (``fmt``, e.g. ``"<hhh"``, one burst)
    laid end to end, per body axis (``pair[i]`` is the pair holding body axis i): one unpack and
    the additions written out (generated once per count, as ``dataclasses`` generates code)."""
    unpack = struct.Struct(fmt[0] + fmt[1:] * n).unpack
    terms = ["+".join(f"r[{3 * k + p}]" for k in range(n)) for p in pair]
    src = f"def sums(data):\n    r = unpack(data)\n    return ({terms[0]}, {terms[1]}, {terms[2]})\n"
    env = {"unpack": unpack}
    exec(src, env)  # noqa: S102 - generated from the count and the axis order alone
    return env["sums"]


class I2cDeviceDriver:
    """A chip on the bus with AeroQuad's detect-then-init start-up."""

    def __init__(self, bus: I2cBus, address: int) -> None:
        self.bus = bus
        self.address = address
        self.detected = False
        self.healthy = False
        self.consecutive_failures = 0
        self.total_failures = 0

    def _record(self, ok: bool) -> bool:
        if ok:
            self.consecutive_failures = 0
        else:
            self.consecutive_failures += 1
            self.total_failures += 1
        self.healthy = ok
        return ok

    def _detect_and_init(self, id_register: int, is_ours: Callable[[int], bool],
                         writes: Sequence[tuple[int, int]]) -> bool:
        """Read the identity register, then run the init writes; False if absent/NACK."""
        ident = self.bus.read(self.address, id_register, 1)
        self.detected = ident is not None and is_ours(ident[0])
        if not self._record(self.detected):
            return False
        ok = all(self.bus.write(self.address, reg, bytes((val,))) for reg, val in writes)
        return self._record(ok)


class OversampledAxes(I2cDeviceDriver):
    """Three int16 axes read in one burst and summed until the frame evaluates them.

    ``layout`` is the chip's byte order; ``pair[i]`` is the register pair that holds
    body axis i (the SparkFun 9DOF stick swaps X and Y).
    """

    def __init__(self, bus: I2cBus, address: int, data_register: int, layout: struct.Struct,
                 pair: tuple[int, int, int], integer_mean: bool) -> None:
        super().__init__(bus, address)
        self.integer_mean = integer_mean
        self._reg = data_register
        self._layout = layout
        self._unpack = layout.unpack
        self._pair = pair
        self._body = itemgetter(*pair)       # register-order words -> body axes
        #: the accumulator: body-axis sums, the count (int64 slots, :meth:`_adopt`); the bus
        #: engine's FIFO slots once :meth:`register_periodic` adopted them
        self._acc = memoryview(array("q", bytes(8 * ACC_SLOTS)))
        self._sum = self._acc[0:3]
        #: the bus engine's handle of this driver's burst (:meth:`register_periodic`), or None
        self.periodic = None
        #: True once the engine delivered passes (:meth:`add_passes`); the loop's pass clears it
        self.served = False
        self._sums_n: dict[int, Callable[[bytes], tuple[int, int, int]]] = {}

    def read_raw(self) -> tuple[int, int, int] | None:
        """One burst: raw counts re-ordered into body axes (no sign, no scale)."""
        data = self.bus.read(self.address, self._reg, 6)
        if data is None or len(data) != 6:
            self._record(False)
            return None
        self._record(True)
        r = self._unpack(data)
        p0, p1, p2 = self._pair
        return (r[p0], r[p1], r[p2])

    def measure(self) -> bool:
        """Add one burst to the oversampling sums (runs on every main-loop pass)."""
        return self._add(self.bus.read(self.address, self._reg, 6))

    def register_periodic(self):
        """Register the per-pass burst with the bus engine when the bus offers it
        (:class:`firmware_model.hal.PeriodicI2c`); the handle, or None."""
        reg = getattr(self.bus, "register_periodic", None)
        self.periodic = h = None if reg is None else reg(self.address, self._reg, 6)
        if h is not None and hasattr(h, "deliver"):   # the engine hands each result over as served
            h.words = self._layout.format
            h.deliver = self.add_passes
            fifo = getattr(h, "fifo", None)
            if fifo is not None and hasattr(h, "fifo_axes"):
                self._adopt(fifo)
                h.fifo_axes = self._pair     # the engine may add its totals there itself
        return h

    def _adopt(self, fifo) -> None:
        """Sum and count into the engine's FIFO accumulator (``fifo``: int64 slots, the three
        body-axis sums then the count, as :attr:`_acc`), carrying over what was summed."""
        acc = self._acc
        fifo[0], fifo[1], fifo[2], fifo[3] = acc[0], acc[1], acc[2], acc[3]
        self._acc = fifo
        self._sum = fifo[0:3]

    @property
    def _count(self) -> int:
        """Samples summed since the last evaluation (the accumulator's count slot)."""
        return self._acc[3]

    @_count.setter
    def _count(self, n: int) -> None:
        self._acc[3] = n

    def add_passes(self, data: bytes | None, passes: int, sums=None) -> None:
        """The engine's result of ``passes`` passes handed over as it served them
        (:attr:`firmware_model.hal.PeriodicRead.deliver`): the bytes of that many bursts end to
        end, or None for that many NACKs, and ``sums`` None or the totals of the burst's three
        words over the passes in register order (what unpacking ``data`` and adding would give);
        added as :meth:`add_samples` adds ``[data]`` (or ``[None] * passes``), and noted in
        :attr:`served`."""
        self.served = True
        if sums is None:
            self.add_samples([None] * passes if data is None else [data])
        else:                                # (given with bytes of ``passes`` whole bursts only)
            g0, g1, g2 = self._body(sums)
            self._add_totals(g0, g1, g2, passes)

    def _add_totals(self, g0: int, g1: int, g2: int, n: int) -> None:
        """``n`` good bursts whose body-axis words total ``g0, g1, g2`` added to the sums."""
        s = self._acc
        s[0], s[1], s[2], s[3] = s[0] + g0, s[1] + g1, s[2] + g2, s[3] + n
        if not self.healthy:
            self.consecutive_failures = 0
            self.healthy = True

    def add_samples(self, results: Sequence[bytes | None]) -> None:
        """The engine's results of several passes (:class:`firmware_model.hal.PeriodicRead`:
        ``None`` for a NACKed pass, else one or more passes' 6-byte bursts end to end) added
        as :meth:`measure` adds one burst: the same sums, count and health as a measure per pass.
        An entry whose length is not a multiple of 6 counts as one failed pass (a short burst)."""
        if len(results) == 1:
            data = results[0]
            if data is not None and len(data) % 6 == 0 and data:
                n = len(data) // 6
                sums = self._sums_n.get(n)
                if sums is None:
                    sums = self._sums_n[n] = _axis_sums(self._layout.format, self._pair, n)
                g0, g1, g2 = sums(data)
                self._add_totals(g0, g1, g2, n)
                return
        for data in results:             # NACKs among them, several chunks: pass by pass
            if data is not None and len(data) > 6 and len(data) % 6 == 0:
                for i in range(0, len(data), 6):
                    self._add(data[i:i + 6])
            else:
                self._add(data)

    def _add(self, data: bytes | None) -> bool:
        """One burst's result (the bytes, or None for a NACK) added to the sums."""
        try:
            r = self._unpack(data)          # a NACK (None) or a short burst raises
        except (TypeError, struct.error):
            self._record(False)
            return False
        if not self.healthy:            # (healthy implies no failure counted: see _record)
            self.consecutive_failures = 0
            self.healthy = True
        p0, p1, p2 = self._pair
        s = self._acc
        s[0], s[1], s[2], s[3] = s[0] + r[p0], s[1] + r[p1], s[2] + r[p2], s[3] + 1
        return True

    @property
    def sample_count(self) -> int:
        """Samples summed since the last evaluation."""
        return self._acc[3]

    def _take_mean(self) -> list | None:
        """Mean per body axis of the samples since the last call (None if none); resets."""
        s = self._acc
        n = s[3]
        mean = None
        if n:
            s0, s1, s2 = s[0], s[1], s[2]
            if self.integer_mean:       # c_div written out: C's truncation toward zero
                mean = [abs(s0) // n if s0 >= 0 else -(abs(s0) // n),
                        abs(s1) // n if s1 >= 0 else -(abs(s1) // n),
                        abs(s2) // n if s2 >= 0 else -(abs(s2) // n)]
            else:
                mean = [s0 / n, s1 / n, s2 / n]
        s[0] = s[1] = s[2] = s[3] = 0   # reset in place: no new list per frame
        return mean
