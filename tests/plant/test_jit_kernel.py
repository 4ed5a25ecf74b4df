"""``kernel_jit``: the plant kernel compiled without numba's runtime, helpers inlined, and the
plain-Python reference path untouched (the trajectories themselves: test_kernel_digest)."""
from __future__ import annotations

import numpy as np
import pytest

from fcsim.plant import batch as B
from fcsim.plant import jit as J
from fcsim.plant import kernel as K
from fcsim.plant.jit_kernel import kernel_jit

compiled = pytest.mark.skipif(K.step.py_func is K.step, reason="FCSIM_JIT=0: the reference path")


@compiled
def test_kernel_helpers_are_inlined_and_entry_points_are_not_and_none_counts_references():
    for fn in (K.derivative, K.body_wrench, K.battery_state, K.rk4_step, K.step, K.ground_contact, B.hover_pwm):
        assert fn.targetoptions["_nrt"] is False and fn.targetoptions["forceinline"] is True, fn
    for fn in (K.advance, B.advance_batch, B.fly_batch):
        assert fn.targetoptions["_nrt"] is False and fn.targetoptions["forceinline"] is False, fn


@compiled
def test_without_the_runtime_an_allocation_does_not_compile():
    # what the kernel's rule (no temporary arrays) rests on: numba refuses to build one
    import numba
    from numba.core.errors import TypingError

    def allocates(n):
        return np.empty(n).sum()
    with pytest.raises(TypingError):
        numba.njit(_nrt=False)(allocates)(3)


def test_reference_choice_returns_the_plain_function(monkeypatch):
    monkeypatch.setattr(J, "_selected", False)     # what FCSIM_JIT=0 or the tiered start chooses

    def f(x):
        return x + 1.0
    assert kernel_jit(f) is f and kernel_jit(inline=False)(f) is f and f.py_func is f
