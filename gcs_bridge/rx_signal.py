"""Signal-driven readiness of the bridge's UDP sockets: an idle receive tick without a system call.

POSIX signal-driven I/O (``fcntl(fd, F_SETOWN, pid)`` and the ``O_ASYNC`` file status flag, see
the Linux man pages fcntl(2) "Signals" and socket(7) "Signals", or Stevens, *UNIX Network
Programming* vol. 1, "Signal-Driven I/O"): the kernel sends the process ``SIGIO`` when a datagram
arrives on such a socket. The handler here only counts deliveries (:data:`count`). Python runs a
signal's handler in the main thread before its next bytecode, so a bridge ticking in the main
thread that sees :data:`count` unchanged since its last real ``epoll_wait`` knows that no datagram
arrived in between, and its idle receive tick is one compare instead of the system call.

The bridge keeps its ``epoll`` set and asks it whenever the count moved, after any tick that read
(a socket may still hold datagrams that raised no new signal), on its first tick (datagrams queued
before :func:`arm`) and whenever it ticks outside the main thread. :func:`arm` refuses (returns
False, the bridge stays on ``epoll`` alone) off the main thread, without ``F_SETOWN``/``O_ASYNC``/
``SIGIO`` (not Linux or BSD), or when ``SIGIO`` already has someone else's handler. The handler,
once installed, stays for the life of the process: a socket left with ``O_ASYNC`` under the default
action (terminate) would kill the process.
"""
from __future__ import annotations

import os
import signal
import threading
from typing import Iterable

#: SIGIO deliveries the handler has seen (only ever grows)
count = 0
#: the ident of the thread that runs Python's signal handlers
MAIN_THREAD = threading.main_thread().ident


def _on_sigio(_signum, _frame) -> None:
    global count
    count += 1


def supported() -> bool:
    """True where the platform has signal-driven I/O (``SIGIO``, ``F_SETOWN``, ``O_ASYNC``)."""
    try:
        import fcntl
    except ImportError:
        return False
    return (hasattr(signal, "SIGIO") and hasattr(fcntl, "F_SETOWN")
            and hasattr(os, "O_ASYNC"))


def _install() -> bool:
    current = signal.getsignal(signal.SIGIO)
    if current is _on_sigio:
        return True
    if current not in (signal.SIG_DFL, signal.SIG_IGN, None):
        return False                 # someone else's handler: leave it alone
    signal.signal(signal.SIGIO, _on_sigio)
    return True


def arm(filenos: Iterable[int]) -> bool:
    """Ask for ``SIGIO`` on each descriptor (owner: this process) with the counting handler
    installed; False (nothing changed on a refusal before the first descriptor) when that cannot
    be done here: then the caller must keep asking ``epoll`` every tick."""
    if not supported() or threading.get_ident() != MAIN_THREAD:
        return False
    import fcntl
    try:
        if not _install():
            return False
        for fd in filenos:
            fcntl.fcntl(fd, fcntl.F_SETOWN, os.getpid())
            flags = fcntl.fcntl(fd, fcntl.F_GETFL)
            fcntl.fcntl(fd, fcntl.F_SETFL, flags | os.O_ASYNC)
    except (OSError, ValueError):
        return False
    return True
