"""``python -m fcsim.jit_warm``: compile every numba kernel into the on-disk cache now.

A fresh install pays numba's compilation (≈ 6 s on a quiet 2-core machine, 12–16 s on a
loaded one).  Run this once after ``pip install`` (or in an image build) and every later
start loads the cached machine code instead; without it, the first real-time
``fcsim sitl`` runs the Python reference kernel and starts this module in the background
(``--background``: low priority, one at a time) so the next start is compiled.  The cache
goes where numba puts it: ``__pycache__`` beside the sources, or -- when that directory is
not writable, as in a system-wide install -- numba's user-wide cache directory; the
``NUMBA_CACHE_DIR`` environment variable overrides both (numba's "Notes on Caching").
When every kernel is in the cache the warm marker is written (``fcsim/plant/jit_marker.py``).
"""
from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

#: the modules whose numba kernels ``warm`` compiles (and, beside them, the firmware's laws:
#: ``fcsim.firmware_jit.LAWS``, compiled through the firmware's hook, not module attributes)
KERNEL_MODULES = ("fcsim.plant.kernel", "fcsim.plant.vehicle", "fcsim.plant.batch",
                  "fcsim.burst.kernel")
#: niceness of the background compile (it shares the CPU with the running simulation)
BACKGROUND_NICE = 10
#: a lock file without a readable pid older than this is stale (its writer died mid-write)
_UNREADABLE_LOCK_STALE_S = 60.0


def warm() -> float:
    """Build and step a single plant, a simulation and a batch: every kernel they call is compiled."""
    from fcsim.pacing import Stopwatch      # the one module that reads the wall clock
    watch = Stopwatch()
    t0 = watch()
    from fcsim.plant.batch import PlantBatch
    from fcsim.config import load_vehicle
    from fcsim.runner import Simulation
    cfg = load_vehicle()
    sim = Simulation(cfg)
    sim.run(0.05)
    for threaded in (False, True):
        b = PlantBatch([cfg, cfg], threaded=threaded)
        b.advance(2)
    PlantBatch([cfg]).fly(1, 1)
    from fcsim.firmware_jit import warm_laws
    warm_laws()                             # the firmware's laws (a short sim never arms)
    return (watch() - t0) * 1e-6


def kernels_in_cache() -> tuple[int, list[str]]:
    """How many kernels of :data:`KERNEL_MODULES` and firmware laws are compiled in this process,
    and the names of those whose index file is not in numba's on-disk cache."""
    from numba.core.dispatcher import Dispatcher
    from fcsim.firmware_jit import law_dispatchers
    found = [(f"{name}.{attr}", obj) for name in KERNEL_MODULES if (mod := sys.modules.get(name))
             for attr, obj in vars(mod).items() if isinstance(obj, Dispatcher) and obj.__module__ == name]
    found += list(law_dispatchers().items())    # the firmware's laws, compiled through its hook
    compiled, missing = 0, []
    for qualname, obj in found:
        if not isinstance(obj, Dispatcher) or not obj.signatures:
            continue
        compiled += 1
        index = getattr(getattr(getattr(obj, "_cache", None), "_cache_file", None), "_index_path", None)
        if index is None or not Path(index).exists():
            missing.append(qualname)
    return compiled, missing


def warm_and_mark() -> tuple[float, Path | None]:
    """:func:`warm`, then the warm marker when every compiled kernel is in the cache; returns
    the seconds taken and the marker's path (None if not written)."""
    from fcsim.plant.jit import _enabled
    from fcsim.plant.jit_marker import write_marker
    took = warm()
    if not _enabled():
        return took, None
    compiled, missing = kernels_in_cache()
    if compiled == 0 or missing:
        return took, None
    return took, write_marker()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def lock_holder(lock: Path) -> int | None:
    """The pid of the live process holding ``lock``; None when it is free or stale (-1: a live
    writer has not written its pid yet)."""
    from fcsim.pacing import wall_epoch_us      # the one module that reads the wall clock
    try:
        text = lock.read_text().strip()
        age_s = wall_epoch_us() * 1e-6 - lock.stat().st_mtime
    except OSError:
        return None
    if not text.isdigit():
        return -1 if age_s < _UNREADABLE_LOCK_STALE_S else None    # -1: being written right now
    pid = int(text)
    return pid if _pid_alive(pid) else None


def take_lock(lock: Path) -> bool:
    """Create ``lock`` exclusively (``O_EXCL``) with this process's pid; a stale lock (its pid
    gone) is replaced.  False when a live process holds it."""
    lock.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            if lock_holder(lock) is not None:
                return False
            try:
                lock.unlink()                    # stale: its owner died
            except FileNotFoundError:
                pass
            continue
        with os.fdopen(fd, "w") as f:
            f.write(f"{os.getpid()}\n")
        return True
    return False


def release_lock(lock: Path) -> None:
    """Remove ``lock`` if this process holds it."""
    try:
        if lock.read_text().strip() == str(os.getpid()):
            lock.unlink()
    except OSError:
        pass


def _write_pid(lock: Path, pid: int) -> None:
    tmp = lock.with_name(f"{lock.name}.{os.getpid()}.tmp")
    tmp.write_text(f"{pid}\n")
    os.replace(tmp, lock)


def start_background() -> tuple[int | None, bool]:
    """Start one detached, low-priority ``python -m fcsim.jit_warm --background``.

    Returns ``(pid, started)``: the child's pid and True, or the pid of the compile already
    running and False, or ``(None, False)`` when none could be started.  This process takes
    the lock (``O_EXCL``) and hands it to the child, which removes it when done; the child
    runs in its own session (a Ctrl-C of the simulation does not stop the compile) and
    writes its output to ``fcsim-jit-warm.log`` beside the marker."""
    from fcsim.plant.jit_marker import LOCK_NAME, marker_dir
    folder = marker_dir()
    lock = folder / LOCK_NAME
    try:
        if not take_lock(lock):
            return lock_holder(lock), False
        log = open(folder / "fcsim-jit-warm.log", "w")
    except OSError:
        return None, False
    env = dict(os.environ, FCSIM_JIT="1")
    try:
        proc = subprocess.Popen([sys.executable, "-m", "fcsim.jit_warm", "--background", "--lock-taken"],
                                env=env, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                start_new_session=True, close_fds=True)
    except OSError:
        release_lock(lock)
        return None, False
    finally:
        log.close()
    try:
        _write_pid(lock, proc.pid)
    except OSError:
        pass
    return proc.pid, True


def _background(lock_taken: bool) -> int:
    from fcsim.plant.jit_marker import LOCK_NAME, cache_is_warm, marker_dir
    try:
        os.nice(BACKGROUND_NICE)
    except OSError:
        pass
    lock = marker_dir() / LOCK_NAME
    if not lock_taken and not take_lock(lock):
        print(f"fcsim.jit_warm: another compile holds {lock}; nothing to do")
        return 0
    try:
        if cache_is_warm():
            print("fcsim.jit_warm: the cache is already warm")
            return 0
        took, marker = warm_and_mark()
        print(f"fcsim.jit_warm: numba kernels compiled or loaded in {took:.1f} s; marker "
              f"{marker or 'NOT written (a kernel is missing from the cache)'}")
        return 0 if marker else 1
    finally:
        if lock_taken:                          # handed over by start_background
            try:
                lock.unlink()
            except OSError:
                pass
        else:
            release_lock(lock)


def main(argv: list[str] | None = None) -> int:
    """``python -m fcsim.jit_warm [--background]``: compile (or load from numba's cache) every kernel,
    write the warm marker and say how long it took; returns 0 (1 if the marker could not be written)."""
    p = argparse.ArgumentParser(prog="python -m fcsim.jit_warm", description=__doc__.splitlines()[0])
    p.add_argument("--background", action="store_true",
                   help="low priority, and only one at a time (a lock file beside the marker)")
    p.add_argument("--lock-taken", action="store_true", help=argparse.SUPPRESS)   # start_background's child
    args = p.parse_args(argv)
    from fcsim.plant.jit import _enabled
    if not _enabled():
        print("fcsim.jit_warm: FCSIM_JIT=0, nothing to compile")
        return 0
    if args.background:
        return _background(args.lock_taken)
    took, marker = warm_and_mark()
    where = os.environ.get("NUMBA_CACHE_DIR") or "numba's default cache location"
    print(f"fcsim.jit_warm: numba kernels compiled or loaded in {took:.1f} s ({where}); warm marker "
          f"{marker or 'NOT written: a kernel is missing from the cache'}")
    return 0 if marker else 1


if __name__ == "__main__":
    sys.exit(main())
