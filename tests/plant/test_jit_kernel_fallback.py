"""The plant kernel when numba lacks the two private options ``kernel_jit`` uses.

``fcsim/plant/jit_kernel.py`` compiles the kernel without numba's runtime (``_nrt=False``) and
with helpers inlined (``forceinline``).  Neither option is in numba's user guide, so a numba
release without them must fall back to the ordinary ``plant.jit.jit`` compile: slower, the same
numbers.  This test makes that fallback happen in a fresh interpreter (``_supported`` answering
False, an empty compile cache so nothing compiled with the options is loaded) and runs the pinned
trajectory digests there: every case must still match, bit for bit.

It compiles the whole kernel from nothing (about 15 s of CPU), so it runs in CI's second stage.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from fcsim.plant import kernel as K

ROOT = Path(__file__).resolve().parents[2]

PROBE = """
import sys
import fcsim.plant.jit_kernel as JK
JK._supported = lambda: False            # a numba without _nrt / forceinline
import pytest
rc = pytest.main(["-p", "no:cacheprovider", "-m", "", "tests/plant/test_kernel_digest.py"])
from fcsim.plant import kernel as K
opts = K.step.targetoptions
print("FALLBACK-OPTIONS", sorted(opts), flush=True)
sys.exit(rc if "_nrt" not in opts and "forceinline" not in opts else 99)
"""


@pytest.mark.ci_long
@pytest.mark.skipif(K.step.py_func is K.step, reason="FCSIM_JIT=0: nothing is compiled")
def test_kernel_compiled_without_the_private_options_keeps_every_pinned_trajectory(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"),
               PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    env.pop("FCSIM_JIT", None)
    done = subprocess.run([sys.executable, "-c", PROBE], cwd=ROOT, env=env, capture_output=True,
                          text=True, timeout=600)
    out = done.stdout + done.stderr
    assert "FALLBACK-OPTIONS" in out, out[-2000:]
    assert done.returncode == 0, out[-2000:]
    passed = re.search(r"(\d+) passed", out)
    assert passed and int(passed.group(1)) >= 22, out[-2000:]     # 21 single-plant cases + the batch
    assert "failed" not in out and "skipped" not in out, out[-2000:]
