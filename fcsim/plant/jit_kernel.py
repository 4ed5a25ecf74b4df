"""Compilation of the allocation-free plant kernel: no reference counting, helpers inlined.

The plant kernel (``fcsim/plant/kernel.py``) and the batch loops (``fcsim/plant/batch.py``) only
read and write arrays they are given; they never allocate one or return one.  Compiled by
``plant.jit.jit`` they still pay for numba's runtime (NRT): every array passed to a helper and
every slice (``scratch[0:9]``) takes and drops a reference with an atomic increment in an
out-of-line call (dozens per RK4 step), and each helper call passes seven words per array.
That was most of a step's cost: 0.9 M vehicle-steps/s on one thread (CPU time, the 1000-vehicle
benchmark), 2.2 M compiled as below; 1.16 → 0.45 µs per step inside one ``Plant.advance``.

``kernel_jit`` compiles such a function as ``plant.jit.jit`` does (same cache, same
``FCSIM_JIT=0`` reference path, same ``py_func``) with two numba target options:

* ``_nrt=False``: compiled without the runtime, so no reference counts at all.  It also enforces
  the kernel's rule: an allocation (``np.empty``, a copying slice) no longer compiles.  The
  option is safe here because nothing compiled this way owns an array past its return.
* ``forceinline=True`` (the default; ``inline=False`` for the entry points called per vehicle):
  LLVM's ``alwaysinline`` on the helper, so ``step`` is one function without calls.

Neither changes an arithmetic operation: without ``fastmath`` LLVM keeps every IEEE ``+ - * /``
and ``sqrt`` in source order and calls the same libm, so flights stay bit-identical
(``tests/plant/test_kernel_digest.py`` pins them).  Both options are numba's own but not in its
user guide: ``forceinline`` is a target option since numba 0.55 (numba/numba PR 7538), ``_nrt``
is the runtime switch its maintainers keep private (numba/numba issue 1204), listed in
``numba/core/options.py``.  A numba without them gets plain ``plant.jit.jit``: slower, the same
numbers.
"""
from __future__ import annotations

from fcsim.plant.jit import jit


def _supported() -> bool:
    try:
        from numba.core.options import DefaultOptions
    except ImportError:  # pragma: no cover - numba is a declared dependency
        return False
    return hasattr(DefaultOptions, "_nrt") and hasattr(DefaultOptions, "forceinline")


def kernel_jit(fn=None, *, inline: bool = True):
    """``plant.jit.jit`` without numba's runtime and, with ``inline``, inlined into its callers.

    Use as ``@kernel_jit`` (a helper) or ``@kernel_jit(inline=False)`` (an entry point).
    """
    if fn is None:
        return lambda f: kernel_jit(f, inline=inline)
    compiled = jit(fn)      # the project's choice: FCSIM_JIT, the stale-cache stamp, py_func
    if compiled is fn or not _supported():
        return compiled
    import numba
    return numba.njit(cache=True, error_model="numpy", _nrt=False, forceinline=inline)(fn)
