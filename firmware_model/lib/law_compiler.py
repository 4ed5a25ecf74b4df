"""How the firmware runs its pure per-frame laws: as written, or compiled by the builder's hook.

The firmware never chooses a compiler itself (``firmware_model`` imports nothing of the
simulator): whoever builds :class:`~firmware_model.firmware.Firmware` passes ``compile``,
a callable taking a plain function and returning a callable with the same behaviour on
the law's one argument, its ``float64`` buffer, or on the buffers a law names in its
``law_buffers`` attribute (dtype names: the fast loop's chain, ``chain_law.chain_step``, takes
its float64 buffer and two int64 accumulators; in fcsim, when compiled kernels are selected,
the entry point ``numba.njit(cache=True)`` compiles for that signature), or ``None``
for the readable reference classes.  :func:`compiled` applies it once per function and
hook, so a reboot or a second simulation in the same process reuses the compiled code.
"""
from __future__ import annotations

from typing import Callable

#: (hook, function) -> the hook's result for that function
_done: dict[tuple[Callable, Callable], Callable] = {}


def compiled(fn: Callable, compile: Callable | None) -> Callable:
    """``compile(fn)``, made once per (hook, function); ``fn`` itself when ``compile`` is None."""
    if compile is None:
        return fn
    key = (compile, fn)
    out = _done.get(key)
    if out is None:
        out = _done[key] = compile(fn)
    return out
