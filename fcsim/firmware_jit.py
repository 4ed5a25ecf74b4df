"""The compile hook the simulator hands the firmware: numba for its per-frame laws, or none.

``firmware_model`` never imports a compiler (it is the flight software, not the
simulator); the runner passes :func:`firmware_compiler`'s answer to
``Firmware(..., compile=...)``.  It follows the plant's choice (``fcsim.plant.jit``:
``FCSIM_JIT`` or the tiered start's ``select``): compiled plant kernels -> compiled
firmware laws (``numba.njit(cache=True)``, default error model, so a division by zero
raises as in Python; the firmware gets the compiled entry point for the laws' one
signature, a C-contiguous float64 buffer, which skips the dispatcher's per-call type
resolution -- the modules allocate those buffers themselves); the Python reference
plant -> the firmware's readable classes.
The firmware laws' cache beside ``firmware_model/lib`` is stamped with those sources'
hash like the plant's (``fcsim.plant.jit.clear_stale_cache``).
"""
from __future__ import annotations

from importlib import import_module
from typing import Callable

from fcsim.plant import jit

#: the directories holding the firmware's compiled laws (covered by the stale-cache stamp)
LAW_DIRS = (jit.FIRMWARE_LAW_DIR,)
#: (module, function) of every firmware law: one call per frame each, over one float64 buffer
LAWS = (("firmware_model.lib.imu_law", "imu_step"), ("firmware_model.lib.dcm_law", "dcm_step"),
        ("firmware_model.lib.control_law", "control_step"),
        ("firmware_model.lib.altitude_law", "height_step"),
        ("firmware_model.lib.chain_law", "chain_step"))

_stamped = False
#: law function -> its numba dispatcher (one per process)
_dispatchers: dict[Callable, Callable] = {}
#: the plain law functions registered as callable from compiled code (a chain's callees)
_jitable: set[Callable] = set()


def _register_callees(fn: Callable) -> None:
    """A law that calls other laws names them in its module's ``CALLEES`` (e.g.
    ``firmware_model.lib.chain_law``): each is registered with
    ``numba.extending.register_jitable`` so that the compiled law compiles them inline (the
    stale-cache stamp hashes their directory, so a changed callee recompiles the caller)."""
    from numba.extending import register_jitable
    for callee in getattr(import_module(fn.__module__), "CALLEES", ()):
        if callee not in _jitable:
            register_jitable(callee)
            _jitable.add(callee)


def law_signature(fn: Callable | None = None):
    """The signature a law is compiled for: a C-contiguous float64 buffer, or the buffers the
    law names in its ``law_buffers`` attribute (dtype names, e.g. the fast loop's chain:
    its float64 buffer and the two drivers' int64 accumulators)."""
    import numba
    names = getattr(fn, "law_buffers", ("float64",))
    return tuple(getattr(numba.types, n)[::1] for n in names)


def _dispatcher(fn: Callable):
    """``numba.njit(cache=True)(fn)``, once per function; the first clears a stale law cache."""
    global _stamped
    d = _dispatchers.get(fn)
    if d is None:
        import numba
        if not _stamped:
            for d in LAW_DIRS:
                jit.clear_stale_cache(d)
            _stamped = True
        _register_callees(fn)
        d = _dispatchers[fn] = numba.njit(cache=True)(fn)
    return d


def njit_law(fn: Callable) -> Callable:
    """``fn`` compiled by numba (``njit(cache=True)``) for :func:`law_signature`, returned as the
    compiled overload's entry point: the firmware calls it with its own float64 buffers only,
    so the dispatcher's per-call type resolution (~0.15 us a call) is skipped; same machine code,
    same results and exceptions."""
    return _dispatcher(fn).compile(law_signature(fn))


def firmware_compiler() -> Callable | None:
    """:func:`njit_law` when the plant runs compiled kernels, None (reference classes) otherwise."""
    if not jit._enabled():
        return None
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a declared dependency
        return None
    return njit_law


def law_dispatchers() -> dict[str, Callable]:
    """``module.function`` -> the numba dispatcher of each law (the one :func:`njit_law` compiles)."""
    return {f"{mod}.{fn}": _dispatcher(getattr(import_module(mod), fn)) for mod, fn in LAWS}


def warm_laws() -> int:
    """Compile (or load from numba's cache) every law for its one signature, a C-contiguous
    float64 buffer, without running it; returns how many."""
    from firmware_model.lib.law_compiler import compiled
    for mod, fn in LAWS:
        compiled(getattr(import_module(mod), fn), njit_law)
    return len(LAWS)
