"""The two ways a pure firmware law runs in the tests: as written (Python) and compiled (numba)."""
from __future__ import annotations

import numpy as np
import pytest

from fcsim.plant import jit


def hook(variant: str):
    """The ``compile`` hook for ``variant``: the identity (the law as Python) or fcsim's numba one."""
    if variant == "python":
        return lambda fn: fn
    if not jit._enabled():
        pytest.skip("FCSIM_JIT=0: no compiled laws")
    from fcsim.firmware_jit import njit_law
    return njit_law


VARIANTS = ("python", "numba")


def bits(values) -> list[int]:
    """The float64 bit patterns of ``values`` (so -0.0 differs from 0.0 and NaNs compare)."""
    return np.asarray(values, dtype=np.float64).view(np.int64).tolist()
