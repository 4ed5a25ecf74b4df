"""Telemetry log in MAVProxy's ``.tlog`` form (MAVProxy ``MAVProxy/mavproxy.py``, ``--master`` / ``--out``).

Each record is an 8-byte big-endian timestamp in µs since the Unix epoch
followed by one raw MAVLink packet, for traffic in *both* directions, so
``pymavlink.mavutil.mavlink_connection(path)`` and ``mavlogdump.py`` read it.

Timestamps are firmware-clock µs plus ``epoch_us`` given at construction
(the composition root may pass a wall-clock start time it read through
``fcsim/pacing.py``, or a fixed date for reproducible logs); this module
never reads the wall clock, so a lockstep run at 200x writes sim time.

The buffer is flushed when :meth:`flush` is called (the bridge calls it
once per tick), every ``flush_every`` records and on :meth:`close`, so a
Ctrl-C or SIGTERM loses at most one tick of traffic.
"""
from __future__ import annotations

import os
import struct
from typing import BinaryIO

_STAMP = struct.Struct(">Q")


class TlogWriter:
    """Append-only tlog writer.

    ``pending`` (read it, never write it) counts the records written since the last flush.

    Parameters
    ----------
    path : str or os.PathLike or binary file
        Opened for writing (truncating) when a path.
    epoch_us : int
        Added to every firmware timestamp (µs since the Unix epoch at boot).
    flush_every : int
        Records between forced flushes, in addition to :meth:`flush`.
    """

    __slots__ = ("_file", "_owns", "_epoch_us", "_flush_every", "pending", "records", "path")

    def __init__(self, path: "str | os.PathLike[str] | BinaryIO", *, epoch_us: int = 0,
                 flush_every: int = 256) -> None:
        if isinstance(epoch_us, bool) or not isinstance(epoch_us, int) or epoch_us < 0:
            raise ValueError(f"TlogWriter: epoch_us must be a non-negative int, got {epoch_us!r}")
        if hasattr(path, "write"):
            self._file, self._owns, self.path = path, False, getattr(path, "name", "")
        else:
            try:
                self._file = open(path, "wb")
            except OSError as e:
                raise ValueError(f"tlog {os.fspath(path)!r}: cannot open for writing "
                                 f"({e.strerror})") from None
            self._owns, self.path = True, os.fspath(path)
        self._epoch_us = epoch_us
        self._flush_every = max(1, int(flush_every))
        self.pending = 0
        self.records = 0

    def write(self, now_us: int, packet: bytes) -> None:
        """Log one raw packet seen or sent at firmware time ``now_us``."""
        f = self._file
        if f is None:
            return
        f.write(_STAMP.pack(self._epoch_us + now_us))
        f.write(packet)
        self.records += 1
        self.pending += 1
        if self.pending >= self._flush_every:
            self.flush()

    def write_many(self, now_us: int, packets: list[bytes]) -> None:
        """Log ``packets``, all seen or sent at ``now_us``, in order: the file gets the bytes of
        one :meth:`write` each, in one buffered write (a telemetry tick's frames)."""
        f = self._file
        if f is None or not packets:
            return
        stamp = _STAMP.pack(self._epoch_us + now_us)
        f.write(stamp + stamp.join(packets))
        n = len(packets)
        self.records += n
        self.pending += n
        if self.pending >= self._flush_every:
            self.flush()

    def flush(self) -> None:
        """Flush buffered records to the file."""
        if self._file is not None and self.pending:
            self._file.flush()
            self.pending = 0

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if self._file is None:
            return
        self.pending = 1
        self.flush()
        if self._owns:
            self._file.close()
        self._file = None
