"""Optional numba compilation of the plant kernel.

``jit`` compiles a function with ``numba.njit(cache=True)`` (the compiled code
is cached beside the source, so only the first run pays for it).  Set the
environment variable ``FCSIM_JIT=0`` to run the plain-Python reference path,
for debugging or where numba is unavailable.  Either way the original Python
function stays reachable as ``fn.py_func``.

numba keys each cached function on its own source file only: a compiled caller
keeps the code of a callee from another module as it was when the caller was
cached.  After an update of the package (a ``git pull`` of an editable install),
stale machine code would run without a word.  So the cache beside this package is
stamped with a hash of every source file of the package, and cleared when the
stamp no longer matches (``clear_stale_cache``).  A cache numba puts elsewhere (its
user-wide fallback for a read-only install) is not covered: a new install there
gets a new path, and with it a new cache.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
#: the firmware's per-frame laws compiled by fcsim/firmware_jit.py (its own stale-cache stamp)
FIRMWARE_LAW_DIR = PACKAGE_DIR.parent.parent / "firmware_model" / "lib"
#: the runner's frame burst (``fcsim/burst/kernel.py``) compiles the plant's kernels into
#: its own code: its cache depends on both directories' sources
BURST_DIR = PACKAGE_DIR.parent / "burst"
STAMP_NAME = "fcsim-jit-sources.sha256"


#: the choice made by :func:`select` (None: follow ``FCSIM_JIT``)
_selected: bool | None = None


def user_choice() -> bool | None:
    """``FCSIM_JIT`` as the user set it: True (compile), False (plain Python) or None (unset)."""
    v = os.environ.get("FCSIM_JIT")
    if v is None or v.strip() == "":
        return None
    return v not in ("0", "false", "no")


def select(enabled: bool) -> None:
    """Choose compiled (True) or plain-Python (False) kernels for this process.

    Takes effect for kernels decorated afterwards, so call it before ``fcsim.plant`` 's
    kernel modules are imported (``fcsim sitl`` does, on a cold cache); ``FCSIM_JIT``
    set by the user is the caller's business to honour (see :func:`user_choice`)."""
    global _selected
    _selected = bool(enabled)


def _enabled() -> bool:
    if _selected is not None:
        return _selected
    return os.environ.get("FCSIM_JIT", "1") not in ("0", "false", "no")


def kernel_dirs(package_dir: Path = PACKAGE_DIR) -> tuple[Path, ...]:
    """The directories holding compiled kernels whose code depends on ``package_dir``'s: the
    plant's and the frame burst's for the installed package, else ``package_dir`` alone."""
    return (package_dir, BURST_DIR) if package_dir == PACKAGE_DIR else (package_dir,)


def sources_hash(package_dir: Path = PACKAGE_DIR) -> str:
    """SHA-256 over the names and bytes of the ``*.py`` files of :func:`kernel_dirs`, in name
    order (a second directory's names prefixed with the directory's)."""
    h = hashlib.sha256()
    for i, d in enumerate(kernel_dirs(package_dir)):
        prefix = f"{d.name}/" if i else ""
        for f in sorted(d.glob("*.py")):
            h.update((prefix + f.name).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def clear_stale_cache(package_dir: Path = PACKAGE_DIR) -> int:
    """Delete numba's cached files in the ``__pycache__`` of each of :func:`kernel_dirs` unless
    its stamp matches the sources; write the stamp.  Returns how many files were removed (0
    where a directory cannot be written: numba then caches elsewhere)."""
    digest = sources_hash(package_dir)
    removed = 0
    for d in kernel_dirs(package_dir):
        cache = d / "__pycache__"
        stamp = cache / STAMP_NAME
        try:
            if stamp.read_text().strip() == digest:
                continue
        except OSError:
            pass
        try:
            cache.mkdir(exist_ok=True)
            for f in (*cache.glob("*.nbi"), *cache.glob("*.nbc")):
                f.unlink()
                removed += 1
            stamp.write_text(digest + "\n")
        except OSError:
            pass
    return removed


_checked = False

#: the module numba's CPU target imports only to learn whether BLAS is there
_BLAS_PROBE = "scipy.linalg.cython_blas"


def _blas_probe_skipped() -> bool:
    """``FCSIM_NUMBA_BLAS=1`` restores numba's own BLAS probe (see :func:`init_numba_target`)."""
    return os.environ.get("FCSIM_NUMBA_BLAS", "0") in ("0", "false", "no", "")


def _refresh_without_blas_probe(ctx) -> bool:
    """``ctx.refresh()`` with the BLAS probe's import refused; True if it was refused."""
    import sys
    hide = _blas_probe_skipped() and "scipy.linalg" not in sys.modules and _BLAS_PROBE not in sys.modules
    if hide:
        sys.modules[_BLAS_PROBE] = None         # type: ignore[assignment]
    try:
        type(ctx).refresh(ctx)
    finally:
        if hide and sys.modules.get(_BLAS_PROBE, 0) is None:
            del sys.modules[_BLAS_PROBE]
    return hide


def skip_blas_probe() -> None:
    """Let numba's first compile or cache load build its CPU target without the scipy BLAS probe.

    When numba first compiles or loads a cached function it refreshes its CPU target,
    and that imports ``numba.np.arraymath``, which imports ``scipy.linalg.cython_blas``
    once to set a flag saying whether ``np.dot`` may call BLAS (``_check_blas`` in
    numba's ``numba/np/arraymath.py``).  Importing ``scipy.linalg`` costs ≈ 0.1-0.35 s
    of a warm ``fcsim sitl`` start on the project's machine (scipy 1.17 clones the whole
    numpy namespace, ``numpy.f2py`` included), and no fcsim kernel calls ``np.dot`` or
    any other BLAS routine.  So for that first refresh only, the probe's import is
    refused (a ``None`` entry in ``sys.modules``, Python's documented way to make an
    import raise ``ImportError``) and the entry is removed at once: ``scipy.linalg``
    imports as usual afterwards (``fcsim identify`` uses it), and numba's
    linear-algebra functions still find BLAS when they are compiled.  The one
    difference left: a one-dimensional ``np.dot`` compiled later in the same process
    uses numba's own loop.  Nothing is refused when scipy.linalg is already imported
    (the probe is free then) or with ``FCSIM_NUMBA_BLAS=1``.  The refresh stays where
    numba does it (the first call), so a process that never runs a kernel pays nothing.
    """
    from numba.core.registry import cpu_target
    ctx = cpu_target.target_context

    def first_refresh() -> None:
        del ctx.refresh                         # from now on numba's own method
        _refresh_without_blas_probe(ctx)

    ctx.refresh = first_refresh


def jit(fn):
    """Compile ``fn`` with numba if enabled; keep ``fn.py_func`` either way."""
    global _checked
    if _enabled():
        try:
            import numba
        except ImportError:  # pragma: no cover - numba is a declared dependency
            pass
        else:
            if not _checked:
                clear_stale_cache()
                skip_blas_probe()
                _checked = True
            return numba.njit(cache=True, error_model="numpy")(fn)
    fn.py_func = fn
    return fn
