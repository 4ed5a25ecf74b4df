"""A simulated two-wire bus and the register-file helper the emulated chips share.

:class:`SimI2cBus` implements :class:`firmware_model.hal.I2cBus`: devices are
attached by 7-bit address, a transaction to an absent (or NACK-forced)
device returns ``False`` / ``None`` and never raises, exactly as the Arduino
``Wire`` library reports a NACK (``endTransmission() != 0``, ``requestFrom``
returning no bytes).  Per-device fault injection (:meth:`SimI2cBus.set_nack`)
and transaction / NACK counters are there for the commander's dead-device
handling.

:class:`RegisterFile` holds one chip's 256-byte register space with the sets
of readable / writable addresses and the chip's auto-increment rule; the
chips build on it (docs/sensors.md, "Unknown registers").
"""
from __future__ import annotations

from array import array
from typing import Callable, Mapping, Protocol, runtime_checkable

from fcsim.sensors.sim_epoch import SENSOR_EPOCH


@runtime_checkable
class I2cDevice(Protocol):
    """One slave on the bus, register-addressed as all three IMU chips are."""

    address: int

    def write_registers(self, register: int, data: bytes) -> bool:
        """Write ``data`` from ``register`` on (auto-increment); ``False`` = NACK."""
        ...

    def read_registers(self, register: int, count: int) -> bytes | None:
        """Burst-read ``count`` bytes from ``register``; ``None`` = NACK."""
        ...


class DeviceStats:
    """Transaction counters of one address (mutable, owned by the bus).  :attr:`transactions`
    includes the frames a :class:`FrameTally` counted for the bus (:meth:`SimI2cBus.count_frames`)."""

    __slots__ = ("_tx", "nacks", "_bus")

    def __init__(self, transactions: int = 0, nacks: int = 0, bus: "SimI2cBus | None" = None) -> None:
        self._tx, self.nacks, self._bus = transactions, nacks, bus

    @property
    def transactions(self) -> int:
        """Transactions addressed to this address, the bus's tallied frames' included."""
        bus = self._bus
        if bus is not None and bus._lazy is not None:
            bus._fold()
        return self._tx

    @transactions.setter
    def transactions(self, n: int) -> None:
        bus = self._bus
        if bus is not None and bus._lazy is not None:
            bus._fold()
        self._tx = n

    def __repr__(self) -> str:
        return f"DeviceStats(transactions={self.transactions}, nacks={self.nacks})"

    def __eq__(self, other) -> bool:
        if not isinstance(other, DeviceStats):
            return NotImplemented
        return (self.transactions, self.nacks) == (other.transactions, other.nacks)

    __hash__ = None


class FrameTally:
    """A count of frames an engine served without counting each one's transactions
    (:meth:`SimI2cBus.count_frames`): the bus folds ``frames`` × the per-frame counts in when a
    counter is read or the tally is replaced."""

    __slots__ = ("frames",)

    def __init__(self) -> None:
        self.frames = 0


#: the cached bursts of a device that has none (every read goes through read_registers)
_NO_SLICES: Mapping[tuple[int, int], bool] = {}
#: int64 slots of one periodic burst's FIFO accumulator: word totals x3, count, axis order x3, spare
FIFO_SLOTS = 8
#: periodic bursts with FIFO slots per block (a full block is followed by a new one)
FIFO_HANDLES = 32


class SimPeriodicRead:
    """A burst registered with :meth:`SimI2cBus.register_periodic`
    (:class:`firmware_model.hal.PeriodicRead`): what the bus engine read for the driver since
    its last :meth:`take`, in pass order (``None``: a NACKed pass; bytes: one or more passes'
    bursts end to end), or, when the driver set :attr:`deliver`, handed to it as served.

    :attr:`fifo` is the burst's accumulator in one of the bus's FIFO blocks (:data:`FIFO_SLOTS`
    int64 at :attr:`fifo_at` of the block ``fifo.obj``: the three word totals in the driver's
    axis order, the count, the driver's axis order); once the driver adopted it (:attr:`fifo_axes` set) an engine
    may add a frame's totals and count there itself instead of calling :attr:`deliver`."""

    __slots__ = ("address", "register", "count", "_active", "results", "_deliver", "words", "fifo",
                 "fifo_at", "_fifo_axes")

    def __init__(self, address: int, register: int, count: int, fifo=None, fifo_at: int = -1) -> None:
        self.address, self.register, self.count = address, register, count
        self._active = True
        self.results: list = []
        #: the driver's ``deliver(data, passes, sums)`` and its burst's word format
        #: (:class:`firmware_model.hal.PeriodicRead`), or None
        self._deliver = None
        self.words = None
        self.fifo, self.fifo_at = fifo, fifo_at    # (the slots' offset in the bus's block)
        self._fifo_axes = None

    @property
    def deliver(self):
        """The driver's function the engine hands each result to, or None; setting it moves
        :data:`~fcsim.sensors.sim_epoch.SENSOR_EPOCH` and withdraws :attr:`fifo_axes` (a new
        receiver of the results has not adopted the FIFO)."""
        return self._deliver

    @deliver.setter
    def deliver(self, fn) -> None:
        self._deliver = fn
        self._fifo_axes = None
        SENSOR_EPOCH.bump()

    @property
    def fifo_axes(self):
        """None, or the driver's axis order (slot i of :attr:`fifo` totals the burst's word
        ``fifo_axes[i]``), set when the driver reads its sums and count from :attr:`fifo` and
        takes the engine's totals added there as :attr:`deliver`'s would be; a change moves
        :data:`~fcsim.sensors.sim_epoch.SENSOR_EPOCH`."""
        return self._fifo_axes

    @fifo_axes.setter
    def fifo_axes(self, axes) -> None:
        if axes is not None:
            if self.fifo is None:
                raise ValueError("SimPeriodicRead.fifo_axes: this burst has no FIFO slots")
            axes = tuple(int(i) for i in axes)
            if sorted(axes) != [0, 1, 2]:
                raise ValueError(f"SimPeriodicRead.fifo_axes: {axes!r} is not an order of the three words")
            self.fifo[4], self.fifo[5], self.fifo[6] = axes
        self._fifo_axes = axes
        SENSOR_EPOCH.bump()

    @property
    def active(self) -> bool:
        """False while the driver reads the chip itself (:class:`firmware_model.hal.PeriodicRead`);
        a change moves :data:`~fcsim.sensors.sim_epoch.SENSOR_EPOCH`."""
        return self._active

    @active.setter
    def active(self, value: bool) -> None:
        if value != self._active:
            self._active = value
            SENSOR_EPOCH.bump()

    def take(self) -> list:
        """The results since the last call (in pass order), and none kept."""
        r = self.results
        if r:
            self.results = []
        return r


class SimI2cBus:
    """The simulated I2C master (``Wire``) with attachable devices.

    Examples
    --------
    >>> bus = SimI2cBus()
    >>> bus.read(0x53, 0x00, 1) is None      # nobody there: NACK, no exception
    True
    """

    def __init__(self) -> None:
        self._devices: dict[int, I2cDevice] = {}
        self._forced_nack: set[int] = set()
        self._stats: dict[int, DeviceStats] = {}
        #: address → (the device's read_registers, its stats, and the chip's cached bursts:
        #: :meth:`BurstReadChip.burst_slices`, an empty dict for other devices) for present,
        #: un-NACKed devices; rebuilt on attach / detach / set_nack, so a read is one lookup
        #: instead of three and a cached burst is served without a call into the chip
        self._readers: dict[int, tuple[Callable[[int, int], bytes | None], DeviceStats]] = {}
        #: address → (the device's write_registers, its stats) for present, un-NACKed devices
        #: (rebuilt with :attr:`_readers`): a write is one lookup, not ``_begin``'s three
        self._writers: dict[int, tuple[Callable[[int, bytes], bool], DeviceStats]] = {}
        self._tx = 0
        self.nacks = 0
        #: (the tally, its frames already folded in, the bus's transactions per frame, per
        #: address (counters, transactions per frame)) of :meth:`count_frames`, or None
        self._lazy = None
        #: (address, register, count) → the periodic burst registered for it (registration order)
        self._periodic: dict[tuple[int, int, int], SimPeriodicRead] = {}
        #: the current block of the periodic bursts' FIFO accumulators
        #: (:attr:`SimPeriodicRead.fifo`, slots end to end; a handle names its block); an engine
        #: views a block once (fixed size: never reallocated); each registration takes fresh
        #: slots (a rebooted firmware's old driver keeps its own), a full block a new block
        self.fifo_block = array("q", bytes(8 * FIFO_SLOTS * FIFO_HANDLES))
        self._fifo_view = memoryview(self.fifo_block)
        self._fifo_next = 0
        #: moves on every registration (an engine re-reads :meth:`periodic_reads` then)
        self.periodic_version = 0
        #: moves whenever who answers changes (attach, detach, set_nack); both versions move
        #: :data:`~fcsim.sensors.sim_epoch.SENSOR_EPOCH` too
        self.readers_version = 0

    @property
    def transactions(self) -> int:
        """Transactions addressed over the bus (every address), the tallied frames' included."""
        if self._lazy is not None:
            self._fold()
        return self._tx

    @transactions.setter
    def transactions(self, n: int) -> None:
        if self._lazy is not None:
            self._fold()
        self._tx = n

    def count_frames(self, tally: FrameTally | None, per_frame: int = 0, per_address=()) -> None:
        """From now on each frame ``tally`` counts is ``per_frame`` transactions on the bus and
        ``per_address`` ((address, transactions per frame) ...) on those addresses, folded into
        the counters when they are read (an engine serving a run of identical frames counts one
        integer per frame); None: the frames counted so far folded in, and no tally."""
        self._fold()
        self._lazy = None if tally is None else (tally, tally.frames, per_frame,
                                                 tuple((self.stats(a), n) for a, n in per_address))

    def _fold(self) -> None:
        lazy = self._lazy
        if lazy is None:
            return
        tally, base, per_frame, rows = lazy
        n = tally.frames - base
        if n:
            self._lazy = (tally, tally.frames, per_frame, rows)
            self._tx += n * per_frame
            for st, k in rows:
                st._tx += n * k

    # -- wiring ------------------------------------------------------------
    def attach(self, device: I2cDevice) -> None:
        """Connect ``device`` at its ``address`` (7-bit, not already taken)."""
        address = device.address
        if not 0x08 <= address <= 0x77:
            raise ValueError(f"SimI2cBus.attach: address 0x{address:02X} is not a 7-bit slave address")
        if address in self._devices:
            raise ValueError(f"SimI2cBus.attach: address 0x{address:02X} is already taken")
        self._devices[address] = device
        self._rebuild_readers()

    def detach(self, address: int) -> None:
        """Disconnect whatever sits at ``address`` (a pulled wire)."""
        self._devices.pop(address, None)
        self._rebuild_readers()

    def _rebuild_readers(self) -> None:
        readers, writers = {}, {}
        for a, d in self._devices.items():
            if a not in self._forced_nack:
                writers[a] = (d.write_registers, self.stats(a))
                probe = getattr(d, "burst_slices", None)
                sl = probe() if probe is not None else None
                fast, regs, status, mask = sl if sl is not None else (_NO_SLICES, None, 0, 0xFF)
                readers[a] = (d.read_registers, self.stats(a), fast, regs, status, mask)
        self._readers = readers
        self._writers = writers
        self.readers_version += 1
        SENSOR_EPOCH.bump()

    def device(self, address: int) -> I2cDevice | None:
        """The device attached at ``address``, if any."""
        return self._devices.get(address)

    def set_nack(self, address: int, nack: bool) -> None:
        """Make a present device NACK every transaction (fault injection)."""
        if nack:
            self._forced_nack.add(address)
        else:
            self._forced_nack.discard(address)
        self._rebuild_readers()

    def stats(self, address: int) -> DeviceStats:
        """Counters of the transactions addressed to ``address``."""
        st = self._stats.get(address)
        if st is None:  # not setdefault: that would build a DeviceStats on every transaction
            st = self._stats[address] = DeviceStats(bus=self)
        return st

    # -- firmware_model.hal.PeriodicI2c: bursts the engine runs at each pass ----------
    def register_periodic(self, address: int, register: int, count: int) -> SimPeriodicRead:
        """A driver's periodic burst (AP_HAL's ``register_periodic_callback``); registering the
        same burst again (a rebooted firmware's driver) replaces the earlier handle."""
        key = (address, register, count)
        self._periodic.pop(key, None)
        at = self._fifo_next
        if at + FIFO_SLOTS > len(self.fifo_block):
            self.fifo_block = array("q", bytes(8 * FIFO_SLOTS * FIFO_HANDLES))
            self._fifo_view = memoryview(self.fifo_block)
            at = 0
        self._fifo_next = at + FIFO_SLOTS
        handle = SimPeriodicRead(address, register, count, self._fifo_view[at:at + FIFO_SLOTS], at)
        self._periodic[key] = handle
        self.periodic_version += 1
        SENSOR_EPOCH.bump()
        return handle

    def periodic_reads(self) -> tuple[SimPeriodicRead, ...]:
        """The registered periodic bursts, in registration order."""
        return tuple(self._periodic.values())

    def periodic_slice(self, handle: SimPeriodicRead) -> tuple[bytearray, int, int, bool] | None | bool:
        """How the engine may serve ``handle`` without a call into the chip: (the chip's register
        bytes, its status register, the clear mask, whether the burst clears it) when the device
        answers and serves the burst as one cached slice; None when the device does not answer
        (every pass's read NACKs); False when only the chip's ``read_registers`` can answer (the
        passes must read).  Constant while :attr:`readers_version` stays, except False → a slice
        once the burst has been read once."""
        hit = self._readers.get(handle.address)
        if hit is None:
            return None if 0 <= handle.register <= 0xFF and handle.count > 0 else False
        clears = hit[2].get((handle.register, handle.count))
        if clears is None:
            return False
        return hit[3], hit[4], hit[5], clears

    def serve_periodic(self, handle: SimPeriodicRead, data: bytes, passes: int, served,
                       sums=None) -> None:
        """The engine ran ``handle``'s burst at ``passes`` passes, the chip's registers holding
        ``data[count*k : count*(k+1)]`` at pass k; ``served`` is :meth:`periodic_slice`'s answer.
        Counts what each pass's :meth:`read` would have counted (transactions, NACKs), clears the
        data-ready flag as the last pass's read would, and hands the driver the passes' bytes as
        one chunk (or a NACK per pass), with ``sums`` (the totals of the handle's :attr:`words`
        over the passes, which the caller computed) to a driver that takes them."""
        self._tx += passes
        st = self.stats(handle.address)
        st._tx += passes
        deliver = handle._deliver
        if served is None:
            self.nacks += passes
            st.nacks += passes
            if deliver is not None:
                deliver(None, passes, None)
            else:
                handle.results.extend([None] * passes)
            return
        regs, status, mask, clears = served
        if clears:
            regs[status] &= mask
        if deliver is not None:
            deliver(data, passes, sums)
        else:
            handle.results.append(data)

    def periodic_frame_plan(self, handles, passes: int):
        """What :meth:`periodic_frame_server` needs to serve ``handles`` at ``passes`` passes
        each, bound once: (the bus's transactions per frame, per handle (the handle, its address's
        counters, the cached slice's register bytes, status register, clear mask and whether the
        burst clears it, or None for a handle whose device does not answer)); None when a handle's
        passes must read themselves (:meth:`periodic_slice` False).  Valid while
        :attr:`periodic_version` and :attr:`readers_version` stay."""
        rows = []
        for h in handles:
            served = self.periodic_slice(h)
            if served is False:
                return None
            rows.append((h, self.stats(h.address)) + (served if served is not None else (None,) * 4))
        return passes * len(rows), passes, tuple(rows)

    def periodic_frame_server(self, plan):
        """:meth:`serve_periodic` of each handle of a two-handle ``plan`` (:meth:`periodic_frame_plan`) bound once, as a function
        ``serve(data0, data1, sums0, sums1)`` (handle i's bytes of all passes and its words'
        totals or None): the plan's rows, counters and register files are closure constants, so
        a frame pays one call and no row loop.  The same counters, NACKs, clears and results in
        the same order; valid as long as the plan is (the handle's ``deliver`` is read per call)."""
        total, passes, rows = plan
        if len(rows) != 2 or rows[0][2] is None or rows[1][2] is None:   # a NACKing device
            served = tuple((h, None if r[0] is None else tuple(r)) for h, _, *r in rows)
            serve_one = self.serve_periodic

            def serve_each(*args) -> None:   # (handle i's bytes, then handle i's sums)
                n = len(served)
                for (h, answer), data, sums in zip(served, args[:n], args[n:]):
                    serve_one(h, data, passes, answer, sums)
            return serve_each
        (h0, st0, r0, i0, m0, c0), (h1, st1, r1, i1, m1, c1) = rows
        bus = self

        def serve(d0, d1, s0, s1) -> None:
            bus._tx += total
            st0._tx += passes
            if c0:
                r0[i0] &= m0
            f = h0._deliver
            if f is not None:
                f(d0, passes, s0)
            else:
                h0.results.append(d0)
            st1._tx += passes
            if c1:
                r1[i1] &= m1
            f = h1._deliver
            if f is not None:
                f(d1, passes, s1)
            else:
                h1.results.append(d1)
        return serve

    # -- firmware_model.hal.I2cBus ------------------------------------------
    def write(self, address: int, register: int, data: bytes) -> bool:
        """Write ``data`` from ``register``; ``False`` on NACK (absent, forced, refused)."""
        hit = self._writers.get(address)
        if hit is not None and 0 <= register <= 0xFF:     # present, not NACK-forced: _begin inlined
            self._tx += 1
            write, st = hit
            st._tx += 1
            if write(register, bytes(data)):
                return True
            self._nack(address)
            return False
        dev = self._begin(address)
        ok = dev is not None and 0 <= register <= 0xFF and dev.write_registers(register, bytes(data))
        if not ok:
            self._nack(address)
        return ok

    def read(self, address: int, register: int, count: int) -> bytes | None:
        """Burst-read ``count`` bytes from ``register``; ``None`` on NACK."""
        self._tx += 1
        hit = self._readers.get(address)
        if hit is not None:                                  # present, not NACK-forced
            read, st, fast, regs, status, mask = hit
            clears = fast.get((register, count))
            if clears is not None:      # a burst the chip serves as one slice (read before: valid)
                st._tx += 1
                out = bytes(regs[register:register + count])
                if clears:
                    regs[status] &= mask
                return out
        if hit is not None and 0 <= register <= 0xFF and count > 0:
            st._tx += 1
            out = read(register, count)
            if out is None:
                self._nack(address)
            return out
        # _begin inlined: absent, NACK-forced or a bad register / count
        st = self._stats.get(address)
        if st is None:
            st = self.stats(address)
        st._tx += 1
        dev = None if address in self._forced_nack else self._devices.get(address)
        out = None
        if dev is not None and 0 <= register <= 0xFF and count > 0:
            out = dev.read_registers(register, count)
        if out is None:
            self._nack(address)
        return out

    def _begin(self, address: int) -> I2cDevice | None:
        self._tx += 1
        self.stats(address)._tx += 1
        if address in self._forced_nack:
            return None
        return self._devices.get(address)

    def _nack(self, address: int) -> None:
        self.nacks += 1
        self.stats(address).nacks += 1


class RegisterFile:
    """A chip's 8-bit register space with access sets and an auto-increment rule.

    Parameters
    ----------
    reset : mapping of register → power-on value
        Every register the chip has; absent addresses read as 0x00 when a
        burst runs over them.
    readable, writable : sets of register addresses
        A transaction whose *first* register is not in the set is refused
        (NACK) -- the emulator's strict choice, see docs/sensors.md.
    next_address : callable, optional
        The chip's pointer increment (default ``(r + 1) & 0xFF``); the
        HMC5883L wraps, for example.
    """

    def __init__(self, reset: Mapping[int, int], readable: frozenset[int], writable: frozenset[int],
                 next_address: Callable[[int], int] | None = None) -> None:
        self._reset = dict(reset)
        self.readable = readable
        self.writable = writable
        self._next = next_address or (lambda r: (r + 1) & 0xFF)
        self.regs = bytearray(256)
        # (register, count) -> (addresses, contiguous): bursts repeat every loop pass
        self._bursts: dict[tuple[int, int], tuple[tuple[int, ...], bool]] = {}
        self.reset()

    def reset(self) -> None:
        """Load the power-on values."""
        self.regs[:] = bytes(256)
        for reg, value in self._reset.items():
            self.regs[reg] = value

    def _burst(self, register: int, count: int) -> tuple[tuple[int, ...], bool]:
        key = (register, count)
        hit = self._bursts.get(key)
        if hit is None:
            out = [register]
            for _ in range(count - 1):
                out.append(self._next(out[-1]))
            contiguous = all(out[i] == register + i and out[i] in self.readable for i in range(count))
            hit = (tuple(out), contiguous)
            if count <= 32:  # Wire's buffer; longer bursts are not worth remembering
                self._bursts[key] = hit
        return hit

    def addresses(self, register: int, count: int) -> tuple[int, ...]:
        """The register addresses a burst of ``count`` starting at ``register`` touches."""
        return self._burst(register, count)[0]

    def contiguous(self, register: int, count: int) -> bool:
        """True when a burst is one slice of readable registers (``regs[register:register+count]``)."""
        return register in self.readable and self._burst(register, count)[1]

    def read(self, register: int, count: int) -> bytes | None:
        """Burst read; ``None`` if the first register is not readable."""
        if register not in self.readable:
            return None
        hit = self._bursts.get((register, count))      # inlined _burst: every pass reads twice
        addrs, contiguous = hit if hit is not None else self._burst(register, count)
        regs = self.regs
        if contiguous:
            return bytes(regs[register:register + count])
        readable = self.readable
        return bytes(regs[a] if a in readable else 0 for a in addrs)

    def write(self, register: int, data: bytes) -> list[int] | None:
        """Store ``data``; returns the addresses written, ``None`` (NACK) if any is read-only."""
        if not data:
            # A bare pointer write ("send 0x3C 0x0A", HMC5883L datasheet) is ACKed.
            return [] if register in self.readable or register in self.writable else None
        addrs = self.addresses(register, len(data))
        if any(a not in self.writable for a in addrs):
            return None
        for a, value in zip(addrs, data):
            self.regs[a] = value
        return addrs
