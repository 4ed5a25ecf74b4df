"""Log download: the stored tlogs over LOG_REQUEST_LIST / LOG_ENTRY / LOG_REQUEST_DATA /
LOG_DATA / LOG_REQUEST_END (the MAVLink log protocol QGroundControl's log page uses,
``LogDownloadController``).

* The logs are the ``*.tlog`` files of one directory (the state directory's ``logs/``),
  oldest first by name; ids are 0-based as on PX4 (QGC adds one only for ArduPilot).
  The log being written counts too, with the size flushed so far.
* LOG_REQUEST_LIST(start, end) → one LOG_ENTRY per id in range (``time_utc`` is the
  file's modification time, ``size`` its length).  No logs → one LOG_ENTRY with
  ``num_logs`` 0, so the client stops waiting.
* LOG_REQUEST_DATA(id, ofs, count) → LOG_DATA packets of up to 90 bytes from ``ofs``,
  paced at ``per_tick`` packets per telemetry tick (a burst would overflow a UDP
  socket); a request at or past the end gets one LOG_DATA with ``count`` 0.  A new
  request replaces the one running (QGC re-asks for the bins it missed).
* LOG_REQUEST_END stops the transfer and closes the file.
* LOG_ERASE deletes every stored tlog but the one being written (QGC's "Erase All"; PX4
  and ArduPilot erase their logs the same way) and says how many in a STATUSTEXT; it is
  refused while a transfer runs.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import BinaryIO, Callable

from pymavlink.dialects.v20 import common as mavlink

CHUNK = 90                            # LOG_DATA.data length
#: LOG_DATA packets per second of sim time while a transfer runs (≈ 180 kB/s)
LOG_DATA_PER_S = 2000


class _Transfer:
    __slots__ = ("log_id", "file", "ofs", "end", "peer")

    def __init__(self, log_id: int, file: BinaryIO, ofs: int, end: int,
                 peer: tuple[int, int]) -> None:
        self.log_id, self.file, self.ofs, self.end, self.peer = log_id, file, ofs, end, peer


class LogProtocol:
    """LOG_* handlers and the paced LOG_DATA sender (:meth:`stream`, every telemetry tick)."""

    def __init__(self, log_dir: "str | os.PathLike[str] | None", mav: mavlink.MAVLink,
                 send: Callable[[object], None], *, sysid: int, compid: int,
                 loop_rate_hz: int = 100, before_read: Callable[[], None] = lambda: None,
                 writing: "str | os.PathLike[str] | None" = None,
                 say: Callable[[int, str], None] = lambda severity, text: None) -> None:
        self._dir = Path(log_dir) if log_dir is not None else None
        self._mav = mav
        self._send = send
        self._sysid, self._compid = sysid, compid
        self._per_tick = max(1, LOG_DATA_PER_S // loop_rate_hz)
        self._before_read = before_read     # flush the tlog being written
        self._writing = Path(writing).resolve() if writing else None   # never erased
        self._say = say
        #: the log download running (None: none); :meth:`stream` sends its next LOG_DATAs
        self.transfer: _Transfer | None = None
        self.handlers = {
            "LOG_REQUEST_LIST": self.handle_request_list,
            "LOG_REQUEST_DATA": self.handle_request_data,
            "LOG_REQUEST_END": self.handle_request_end,
            "LOG_ERASE": self.handle_erase,
        }

    def logs(self) -> list[Path]:
        """The stored tlogs, id order."""
        if self._dir is None or not self._dir.is_dir():
            return []
        return sorted(p for p in self._dir.glob("*.tlog") if p.is_file())

    def _for_us(self, msg) -> bool:
        return msg.target_system == self._sysid and msg.target_component in (0, self._compid)

    def handle_request_list(self, msg) -> None:
        """LOG_REQUEST_LIST: one LOG_ENTRY per log in the requested id range (id, count, time,
        size), or an empty entry when there are none."""
        if not self._for_us(msg):
            return
        self._before_read()
        logs = self.logs()
        n = len(logs)
        if n == 0:
            self._send(self._mav.log_entry_encode(0, 0, 0, 0, 0))
            return
        last = min(msg.end, n - 1)
        for i in range(msg.start, last + 1):
            st = logs[i].stat()
            self._send(self._mav.log_entry_encode(i, n, n - 1, int(st.st_mtime), st.st_size))

    def handle_request_data(self, msg) -> None:
        """LOG_REQUEST_DATA: start sending ``count`` bytes of log ``id`` from ``ofs``; an unknown
        id or an offset past the end gets an empty LOG_DATA."""
        if not self._for_us(msg):
            return
        self._close()
        self._before_read()
        logs = self.logs()
        if not 0 <= msg.id < len(logs):
            self._send(self._mav.log_data_encode(msg.id, msg.ofs, 0, bytes(CHUNK)))
            return
        path = logs[msg.id]
        size = path.stat().st_size
        end = min(size, msg.ofs + msg.count)
        if msg.ofs >= end:
            self._send(self._mav.log_data_encode(msg.id, msg.ofs, 0, bytes(CHUNK)))
            return
        f = path.open("rb")
        f.seek(msg.ofs)
        self.transfer = _Transfer(msg.id, f, msg.ofs, end, (msg.get_srcSystem(), msg.get_srcComponent()))

    def handle_erase(self, msg) -> None:
        """LOG_ERASE: delete the stored tlogs except the one being written; refused (said in a
        STATUSTEXT) while a transfer runs."""
        if not self._for_us(msg):
            return
        if self.transfer is not None:
            self._say(mavlink.MAV_SEVERITY_WARNING, "Logs not erased: a download is running")
            return
        erased = kept = 0
        for p in self.logs():
            if self._writing is not None and p.resolve() == self._writing:
                kept += 1
                continue
            try:
                p.unlink()
                erased += 1
            except OSError:
                kept += 1
        self._say(mavlink.MAV_SEVERITY_INFO, f"Logs erased: {erased}, kept {kept}")

    def handle_request_end(self, msg) -> None:
        """LOG_REQUEST_END: stop the running transfer."""
        if self._for_us(msg):
            self._close()

    @property
    def transferring(self) -> bool:
        """True while a log transfer is running."""
        return self.transfer is not None

    def stream(self) -> None:
        """Send the next ``per_tick`` LOG_DATA packets of the running transfer."""
        x = self.transfer
        if x is None:
            return
        for _ in range(self._per_tick):
            n = min(CHUNK, x.end - x.ofs)
            data = x.file.read(n)
            if not data:
                self._close()
                return
            self._send(self._mav.log_data_encode(x.log_id, x.ofs, len(data),
                                                 data.ljust(CHUNK, b"\0")))
            x.ofs += len(data)
            if x.ofs >= x.end:
                self._close()
                return

    def _close(self) -> None:
        if self.transfer is not None:
            self.transfer.file.close()
            self.transfer = None

    def close(self) -> None:
        """Stop any transfer and close its file."""
        self._close()
