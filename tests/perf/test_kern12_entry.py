"""The stamped frames call the burst kernel through its compiled entry point.

``FrameBurst._stamp`` hands the stamped frames (``FrameBurst.run``'s and the runner's straight
frame) ``kernel_entry``'s callable: numba's compiled overload of ``frame_burst`` for the one
signature of the arrays the plant and the burst allocate, without the dispatcher's type
resolution of ten arguments per call.  These tests fly the entry point against the dispatcher
(the same stamp with ``frame_burst`` itself) and the per-pass reference frame by frame at 100 and
400 Hz (the full state of tests/perf/test_pass_batch.py), check that no second overload is
compiled (the entry point is the dispatcher's own machine code for these arrays), and that an
array of another dtype, rank, layout or writability is refused with a TypeError naming it (the
entry point itself would read it as raw memory).
"""
from __future__ import annotations

import numpy as np
import pytest

from fcsim.burst import frame as F
from fcsim.burst import kernel as BK
from fcsim.config import load_vehicle
from fcsim.fault_params import SIM_PARAMS
from fcsim.runner import Simulation
from fcsim.scenario import load_scenario
from tests.perf.test_frame_burst import HOVER_STEPS
from tests.perf.test_pass_batch import _state

pytestmark = pytest.mark.skipif(not F.compiled(), reason="the burst runs only with compiled kernels")


def _fly(path, rate, frames, monkeypatch):
    with monkeypatch.context() as m:
        if path == "dispatcher":                     # the same stamps, the dispatcher called
            m.setattr(F, "kernel_entry", lambda kargs: BK.frame_burst)
        sim = Simulation(load_vehicle(), seed=5, scenario=load_scenario(HOVER_STEPS), loop_rate_hz=rate,
                         spins_per_frame=5, extra_params=SIM_PARAMS)
        if path == "reference":
            sim.burst = None
        rows, stamped = [], 0
        for _ in range(frames):
            fast = None if sim.burst is None else sim.burst._fast
            if fast is not None:
                stamped += 1
                assert (fast[9] is BK.frame_burst) == (path == "dispatcher")
            rows.append((sim.step_frame(), sim.frames) + _state(sim))
    return rows, stamped


@pytest.mark.parametrize("rate,frames", [(100, 500), (400, 1600)])
def test_the_entry_point_flies_as_the_dispatcher_and_the_reference(rate, frames, monkeypatch):
    got = {p: _fly(p, rate, frames, monkeypatch) for p in ("entry", "dispatcher", "reference")}
    assert got["entry"][1] > frames // 2              # most frames were stamped (the entry point ran)
    assert got["entry"][1] == got["dispatcher"][1]
    ref = got["reference"][0]
    for path in ("entry", "dispatcher"):
        rows = got[path][0]
        assert len(rows) == len(ref)
        for k, (a, b) in enumerate(zip(rows, ref)):
            assert a == b, f"{path} vs reference differ at frame {k}"


def _kargs():
    sim = Simulation(load_vehicle(), seed=3, loop_rate_hz=100, spins_per_frame=5)
    for _ in range(300):
        sim.step_frame()
        if sim.burst._fast is not None:
            return sim.burst._fast[10]
    raise AssertionError("no stamped frame in 3 s")


def test_the_entry_point_is_the_dispatchers_one_overload():
    kargs = _kargs()
    entry = F.kernel_entry(kargs)
    assert entry is not BK.frame_burst and callable(entry)
    assert len(BK.frame_burst.overloads) == 1          # the stamping frame's; no second compile
    (cres,) = BK.frame_burst.overloads.values()
    assert cres.entry_point is entry
    import numba
    assert cres.signature.args == tuple(numba.typeof(a) for a in kargs)


def _bad_versions(a):
    """Arrays the entry point would misread in place of ``a``."""
    other = np.int64 if a.dtype != np.int64 else np.float64
    ro = a.copy()
    ro.flags.writeable = False
    yield "dtype", a.astype(other)
    yield "byte order", a.astype(a.dtype.newbyteorder()) if a.dtype.itemsize > 1 else a.astype(other)
    yield "rank", a.reshape(-1) if a.ndim == 2 else a.reshape(1, -1)
    yield "layout", np.repeat(a, 2, axis=-1)[..., ::2] if a.size else None
    yield "writability", ro
    yield "type", a.tolist()


def test_a_wrong_array_is_refused_naming_the_argument():
    kargs = _kargs()
    for i, (name, dtype, ndim) in enumerate(F.KERNEL_ARGS):
        for what, bad in _bad_versions(kargs[i]):
            if bad is None:                           # (an empty array is contiguous either way)
                continue
            args = kargs[:i] + (bad,) + kargs[i + 1:]
            with pytest.raises(TypeError, match=f"kernel argument '{name}' must be a writable, aligned, "
                                                f"C-contiguous {ndim}-d {dtype} array"):
                F.kernel_entry(args)
    with pytest.raises(TypeError, match="takes 10 arrays, got 9"):
        F.kernel_entry(kargs[:9])
    assert F.kernel_entry(kargs) is F.kernel_entry(tuple(a for a in kargs))   # the good ones pass
