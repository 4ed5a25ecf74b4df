"""fcsim's own recording format (``.npz``): one float array per column plus ``t``.

Layout (schema ``fcsim.recording/1``): arrays ``t`` (s, strictly increasing) and one per
column, named as in the flight-log contract (``gx``, ``cmd1`` ...) plus any truth or
firmware columns (``truth_x``, ``fw_roll`` ...); array ``meta`` is a 0-d unicode array
holding a JSON object ``{"schema": "fcsim.recording/1", "vehicle": ..., "seed": ...,
"notes": [...]}``. Saved without pickles, so reading never executes code.
"""

from __future__ import annotations

import json
import os
import zipfile
from typing import Mapping

import numpy as np

from fcsim.io.flight_log import FlightLog, LogError, add_quat_from_euler
from fcsim.io.quality import finish

SCHEMA = "fcsim.recording/1"


def write_recording(path: str | os.PathLike, t_s, columns: Mapping[str, np.ndarray],
                    meta: Mapping) -> None:
    """Write a recording atomically (temp file in the same folder, then rename).

    Parameters
    ----------
    path : destination ``.npz``
    t_s : sample times (s), strictly increasing
    columns : column name -> values, same length as ``t_s``
    meta : JSON-serialisable; ``schema`` is set to ``fcsim.recording/1``
    """
    path = str(path)
    t_s = np.asarray(t_s, dtype=np.float64)
    arrays = {"t": t_s}
    for k, v in columns.items():
        if k in ("t", "meta"):
            raise LogError(f"{path}: column {k}: reserved name in a recording")
        v = np.asarray(v, dtype=np.float64)
        if v.shape != t_s.shape:
            raise LogError(f"{path}: column {k}: {v.shape} samples, t has {t_s.shape}")
        arrays[k] = v
    full_meta = {**dict(meta), "schema": SCHEMA}
    arrays["meta"] = np.array(json.dumps(full_meta))
    tmp = path + ".tmp"
    with open(tmp, "wb") as fh:
        np.savez(fh, **arrays)
    os.replace(tmp, path)


def read_recording(path: str | os.PathLike) -> FlightLog:
    """Read a ``fcsim.recording/1`` ``.npz`` into a :class:`FlightLog` (source "recording")."""
    path = str(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
        raise LogError(f"{path}: unreadable or corrupt recording ({exc})") from None
    if "meta" not in arrays:
        raise LogError(f"{path}: column meta: missing (not an fcsim recording)")
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except json.JSONDecodeError as exc:
        raise LogError(f"{path}: column meta: not JSON ({exc})") from None
    if not isinstance(meta, dict) or meta.get("schema") != SCHEMA:
        raise LogError(f"{path}: column meta: schema is not {SCHEMA}")
    if "t" not in arrays:
        raise LogError(f"{path}: column t: missing")
    t = arrays.pop("t").astype(np.float64)
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if len(bad):
        raise LogError(f"{path}: column t, row {int(bad[0]) + 1}: time not increasing "
                       f"({t[bad[0]]!r} -> {t[bad[0] + 1]!r})")
    cols = {k: v.astype(np.float64) for k, v in arrays.items()}
    add_quat_from_euler(cols)
    meta.setdefault("notes", [])
    return finish(path, "recording", t, cols, meta)
