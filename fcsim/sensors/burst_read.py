"""Burst reads of a chip's register file, with the per-pass cache both IMU chips use.

A real driver reads the same bursts every loop pass (six data bytes, a status byte).  The
first read of a burst goes through :meth:`RegisterFile.read` (readable registers only,
auto-increment, wrap); a contiguous burst seen before is then served as one slice of the
register bytes.  Whether a burst clears the chip's data-ready flag (the ADXL345 clears
INT_SOURCE.DATA_READY when DATAX0..DATAZ1 are read, the ITG-3200 clears
INT_STATUS.RAW_DATA_RDY when INT_STATUS is read) is worked out once per burst by the chip's
:meth:`BurstReadChip._burst_clears`.  ``cached_reads = False`` is the readable reference path
(every read through the register file); the two give the same bytes
(tests/perf/test_chip_fast_path.py).  :class:`~fcsim.sensors.i2c_bus.SimI2cBus` serves a cached
burst itself from :meth:`BurstReadChip.burst_slices` (one call less per transaction).
"""
from __future__ import annotations

from fcsim.sensors.i2c_bus import RegisterFile


class BurstReadChip:
    """``read_registers`` for a chip holding ``_file`` (its :class:`RegisterFile`).

    A subclass calls :meth:`_init_burst_reads` in its constructor and defines
    :meth:`_burst_clears`."""

    #: the register holding the data-ready flag and the AND mask that clears it
    STATUS_REG: int = 0
    STATUS_CLEAR_MASK: int = 0xFF

    def _init_burst_reads(self, file: RegisterFile) -> None:
        self._file = file
        self._regs = file.regs
        self._clears: dict[tuple[int, int], bool] = {}
        #: contiguous, readable bursts seen before → whether they clear the data-ready flag
        self._fast: dict[tuple[int, int], bool] = {}
        #: False: every read goes through RegisterFile.read (the readable reference path)
        self.cached_reads = True
        #: register writes attempted so far (configuration may have changed when it moved;
        #: the runner's frame burst reloads the chip's state then)
        self.writes = 0
        #: None, or the callable of whoever holds this chip's signal state (low-pass, output
        #: timing, noise cursor) between frames -- the runner's frame burst, which writes it back
        #: when called; the chip calls it before its own code reads or changes that state
        #: (``sample``, ``set_input``, ``write_registers``)
        self.held_by = None

    def _burst_clears(self, addresses: list[int]) -> bool:
        """Whether a burst over ``addresses`` clears the data-ready flag (chip-specific)."""
        raise NotImplementedError

    def burst_slices(self) -> tuple[dict, bytearray, int, int] | None:
        """What a bus needs to serve this chip's cached bursts itself, as :meth:`read_registers`
        does: (the live ``(register, count) → clears`` dict, the register bytes, the status
        register, its clear mask); None when ``read_registers`` is replaced (a subclass or an
        instance attribute), so every read goes through it."""
        if type(self).read_registers is not BurstReadChip.read_registers or "read_registers" in vars(self):
            return None
        return self._fast, self._regs, self.STATUS_REG, self.STATUS_CLEAR_MASK

    def read_registers(self, register: int, count: int) -> bytes | None:
        """Burst read of ``count`` bytes from ``register``; ``None`` = NACK (unreadable)."""
        key = (register, count)
        clears = self._fast.get(key)
        if clears is not None:           # a burst seen before that is one contiguous slice
            regs = self._regs
            out = bytes(regs[register:register + count])
            if clears:
                regs[self.STATUS_REG] &= self.STATUS_CLEAR_MASK
            return out
        out = self._file.read(register, count)
        if out is None:
            return None
        clears = self._clears.get(key)
        if clears is None:  # bursts repeat every loop pass: work it out once per burst
            clears = self._clears[key] = self._burst_clears(self._file.addresses(register, count))
        if self.cached_reads and count > 0 and self._file.contiguous(register, count):
            self._fast[key] = clears
        if clears:
            self._file.regs[self.STATUS_REG] &= self.STATUS_CLEAR_MASK
        return out
