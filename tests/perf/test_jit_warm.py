"""``python -m fcsim.jit_warm`` fills an empty numba cache and writes the warm marker; the next process
loads instead of compiling."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

pytestmark = pytest.mark.slow     # the first child compiles every kernel (6-20 s)


def _warm(cache_dir) -> tuple[float, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), FCSIM_JIT="1")
    out = subprocess.run([sys.executable, "-m", "fcsim.jit_warm"], capture_output=True, text=True, env=env,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    took = float(out.stdout.split(" in ")[1].split(" s")[0])
    return took, out.stdout


def test_jit_warm_fills_the_cache_dir_and_the_next_start_loads_it(tmp_path):
    first, text = _warm(tmp_path)
    assert str(tmp_path) in text
    index = list(tmp_path.rglob("*.nbi"))
    assert len(index) >= 5                      # plant kernel, IMU view, batch loops
    names = " ".join(f.name for f in index)
    assert all(law in names for law in ("imu_step", "dcm_step", "control_step"))   # the firmware's laws
    assert list(tmp_path.rglob("*.nbc"))
    from fcsim.plant.jit_marker import cache_is_warm
    assert "warm marker" in text and cache_is_warm(where=tmp_path)    # every kernel is in the cache
    second, _ = _warm(tmp_path)
    assert second < 0.5 * first, (first, second)
