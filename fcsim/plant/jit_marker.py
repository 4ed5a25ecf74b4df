"""The "warm" marker: a note, beside numba's cache, that every plant kernel is compiled into it.

``python -m fcsim.jit_warm`` (and the test suite's warm-up) writes the marker once every
kernel it compiled has its index file in the cache.  The marker holds the key the cached
machine code depends on: the hash of the plant's and the frame burst's sources (the same
one ``jit.py`` stamps the cache with; the burst's code embeds the plant's kernels), the hash
of the firmware laws' sources (``firmware_model/lib``), numba's version, the Python build and the machine.  ``cache_is_warm()``
compares that key with the running install, reading files only: it does not import numba
(≈ 0.25 s), so ``fcsim sitl`` can decide before the plant is imported whether this start
loads compiled kernels or runs the Python reference kernel while the cache is filled in
the background (a JIT runtime's tiered start: interpret first, compiled code next time).

Where the marker lives follows numba's own cache location: ``NUMBA_CACHE_DIR`` when set,
else ``fcsim/plant/__pycache__`` beside the sources; when that cannot be written (a
read-only install, where numba falls back to its user-wide cache) a per-install folder
under the user's cache directory (``$XDG_CACHE_HOME`` or ``~/.cache``).
"""
from __future__ import annotations

import hashlib
import json
import os
import platform
import sys
from pathlib import Path

from fcsim.plant.jit import FIRMWARE_LAW_DIR, PACKAGE_DIR, sources_hash

MARKER_NAME = "fcsim-jit-warm.json"
LOCK_NAME = "fcsim-jit-warm.lock"


def marker_dir(package_dir: Path = PACKAGE_DIR) -> Path:
    """The directory of the warm marker (and of the background compile's lock file)."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    if env:
        return Path(env)
    cache = package_dir / "__pycache__"
    if os.access(cache if cache.exists() else package_dir, os.W_OK):
        return cache
    user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return user / "fcsim" / hashlib.sha256(str(package_dir).encode()).hexdigest()[:16]


def _numba_version() -> str | None:
    from importlib import metadata
    try:
        return metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None


def cache_key(package_dir: Path = PACKAGE_DIR) -> dict | None:
    """What the cached machine code depends on; None when numba is not installed."""
    numba = _numba_version()
    if numba is None:
        return None
    return {"sources_sha256": sources_hash(package_dir), "firmware_laws_sha256": sources_hash(FIRMWARE_LAW_DIR),
            "numba": numba, "python": sys.version, "machine": platform.machine()}


def cache_is_warm(package_dir: Path = PACKAGE_DIR, where: Path | None = None) -> bool:
    """True when the warm marker in ``where`` (default :func:`marker_dir`) matches this install.

    Cheap: it reads the marker and hashes the kernels' sources; numba is not imported."""
    key = cache_key(package_dir)
    if key is None:
        return False
    path = (where or marker_dir(package_dir)) / MARKER_NAME
    try:
        return json.loads(path.read_text()) == key
    except (OSError, ValueError):
        return False


def write_marker(package_dir: Path = PACKAGE_DIR, where: Path | None = None) -> Path | None:
    """Write the warm marker for this install; returns its path (None if it cannot be written)."""
    key = cache_key(package_dir)
    if key is None:
        return None
    folder = where or marker_dir(package_dir)
    path = folder / MARKER_NAME
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f"{MARKER_NAME}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps(key, indent=1) + "\n")
        os.replace(tmp, path)                   # readers never see half a marker
    except OSError:
        return None
    return path
