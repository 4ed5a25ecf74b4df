"""Reader and writer of the measured flight-log CSV (contract v1, flight-log-csv.md).

Columns are the contract's; a header cell may carry its unit as ``name [unit]`` or
``name (unit)`` (also a sidecar ``[units]`` table): the contract unit is accepted as is, the
few conversions in :data:`UNIT_SCALE` are applied, any other unit is refused ("unknown
units"). Empty cells mean "no new sample" (NaN). Extra columns are kept. The sidecar
``<log>.meta.toml`` (``flight.csv.meta.toml`` or ``flight.meta.toml``) may hold
``vehicle = "name"``, ``notes = "..."`` or a list, ``[sources]`` (column -> "mocap"/"ekf")
and ``[units]``.
"""

from __future__ import annotations

import csv
import math
import os
import re
import tomllib
from pathlib import Path

import numpy as np

from fcsim.io.flight_log import (ACCEL, CMD, CONTRACT_COLUMNS, EULER, GYRO, QUAT, W,
                                 FlightLog, LogError, add_quat_from_euler)
from fcsim.io.quality import finish

REQUIRED = ("t", *GYRO, *ACCEL)

#: Contract unit of each column family (None: dimensionless).
_UNIT_OF = {"t": "s", **{c: "us" for c in CMD}, **{c: "rad/s" for c in (*W, *GYRO)},
            **{c: "m/s2" for c in ACCEL}, **{c: "m" for c in ("x", "y", "z")},
            **{c: "m/s" for c in ("vx", "vy", "vz")}, **{c: None for c in QUAT},
            **{c: "rad" for c in EULER}, "vbat": "V", **{c: "gauss" for c in ("mx", "my", "mz")}}
#: Accepted spellings -> (canonical unit, factor to the contract unit).
UNIT_SCALE = {
    "s": ("s", 1.0), "ms": ("s", 1e-3), "us": ("s", 1e-6), "µs": ("s", 1e-6),
    "rad/s": ("rad/s", 1.0), "deg/s": ("rad/s", math.pi / 180.0), "rpm": ("rad/s", math.pi / 30.0),
    "m/s2": ("m/s2", 1.0), "m/s^2": ("m/s2", 1.0), "m/s²": ("m/s2", 1.0), "g": ("m/s2", 9.80665),
    "m": ("m", 1.0), "m/s": ("m/s", 1.0), "rad": ("rad", 1.0), "deg": ("rad", math.pi / 180.0),
    "v": ("V", 1.0), "mv": ("V", 1e-3), "gauss": ("gauss", 1.0), "ga": ("gauss", 1.0),
    "mgauss": ("gauss", 1e-3), "ut": ("gauss", 1e-2), "": (None, 1.0), "-": (None, 1.0),
}
_HEADER = re.compile(r"^\s*([^\[\(]+?)\s*(?:[\[\(]\s*([^\]\)]*?)\s*[\]\)])?\s*$")


def sidecar_path(path: str | os.PathLike) -> Path | None:
    """The ``<log>.meta.toml`` sidecar next to ``path``, if any."""
    p = Path(path)
    for cand in (p.with_name(p.name + ".meta.toml"), p.with_suffix(".meta.toml")):
        if cand.is_file():
            return cand
    return None


def read_sidecar(path: str | os.PathLike) -> dict:
    """Sidecar TOML contents (``{}`` when none); a broken sidecar is a LogError."""
    side = sidecar_path(path)
    if side is None:
        return {}
    try:
        with open(side, "rb") as fh:
            return tomllib.load(fh)
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise LogError(f"{side}: unreadable sidecar TOML ({exc})") from None


def _scale_for(path, name: str, unit: str | None) -> float:
    """Factor from the declared unit to the contract unit (extras: kept as written)."""
    if unit is None or name not in _UNIT_OF:
        return 1.0
    key = unit.strip().lower().replace(" ", "").replace("µ", "u")
    want = _UNIT_OF[name]
    if want == "us" and key == "us":
        return 1.0
    got = UNIT_SCALE.get(key)
    if got is None or got[0] != want:
        raise LogError(f"{path}: column {name}: unknown units {unit!r} "
                       f"(contract unit {want or 'none'}, header line 1)")
    return got[1]


def read_csv_log(path: str | os.PathLike) -> FlightLog:
    """Read a flight-log CSV exactly per contract v1.

    Raises
    ------
    LogError
        One line naming the file, the column and the row: missing required column,
        non-numeric cell, non-increasing time, NaN-only required column, unknown units.
    """
    path = str(path)
    side = read_sidecar(path)
    side_units = dict(side.get("units", {}))
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            # keep each row's file line number: blank lines are skipped, not renumbered
            rows = [(reader.line_num, r) for r in reader if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise LogError(f"{path}: unreadable CSV ({exc})") from None
    if not rows:
        raise LogError(f"{path}: empty file, no header")
    names, scales = [], []
    for cell in rows[0][1]:
        m = _HEADER.match(cell)
        name = m.group(1).strip() if m else cell.strip()
        unit = m.group(2) if m and m.group(2) is not None else side_units.get(name)
        names.append(name)
        scales.append(_scale_for(path, name, unit))
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise LogError(f"{path}: column {dup}: appears twice in the header (line {rows[0][0]})")
    for req in REQUIRED:
        if req not in names:
            raise LogError(f"{path}: column {req}: missing required column "
                           f"(header line {rows[0][0]})")
    data = np.full((len(rows) - 1, len(names)), np.nan)
    lines = np.array([ln for ln, _ in rows[1:]], dtype=int)
    for i, (line, row) in enumerate(rows[1:]):
        if len(row) != len(names):
            raise LogError(f"{path}: row {line}: {len(row)} cells, header has {len(names)}")
        for j, cell in enumerate(row):
            cell = cell.strip()
            if cell:
                try:
                    data[i, j] = float(cell)
                except ValueError:
                    raise LogError(f"{path}: column {names[j]}, row {line}: "
                                   f"not a number {cell!r}") from None
    data *= np.asarray(scales)
    cols = {n: data[:, j] for j, n in enumerate(names)}
    t = cols.pop("t")
    if len(t) == 0:
        raise LogError(f"{path}: no data rows")
    if not np.isfinite(t).all():
        line = lines[int(np.flatnonzero(~np.isfinite(t))[0])]
        raise LogError(f"{path}: column t, row {line}: empty time cell")
    bad = np.flatnonzero(~(np.diff(t) > 0))
    if len(bad):
        line = lines[int(bad[0]) + 1]
        raise LogError(f"{path}: column t, row {line}: time not increasing "
                       f"({t[bad[0]]!r} -> {t[bad[0] + 1]!r})")
    for req in REQUIRED[1:]:
        if not np.isfinite(cols[req]).any():
            raise LogError(f"{path}: column {req}: NaN-only required column "
                           f"(rows {lines[0]}-{lines[-1]})")
    motor_ok = {}
    for grp in (CMD, W):
        missing = [c for c in grp if c not in cols or not np.isfinite(cols[c]).any()]
        motor_ok[grp[0][:-1]] = missing
    if motor_ok["cmd"] and motor_ok["w"]:
        raise LogError(f"{path}: column {motor_ok['cmd'][0]}: needs cmd1..cmd4 or w1..w4 "
                       f"(missing or NaN-only: {', '.join(motor_ok['cmd'] + motor_ok['w'])})")
    add_quat_from_euler(cols)
    notes = side.get("notes", [])
    meta = {"sidecar": side, "vehicle": side.get("vehicle"),
            "notes": [notes] if isinstance(notes, str) else list(notes),
            "column_source": dict(side.get("sources", {}))}
    return finish(path, "csv", t, cols, meta)


def _fmt(v: float) -> str:
    return "" if not math.isfinite(v) else repr(float(v))


def write_csv_log(log: FlightLog, path: str | os.PathLike) -> None:
    """Write ``log`` as a contract-conformant CSV (atomic) and its sidecar if it has meta.

    Contract columns come first in canonical order, extras after; NaN cells are empty.
    Refuses (LogError) a log that lacks a required column or both cmd and w.
    """
    path = str(path)
    for req in REQUIRED[1:]:
        if not log.has(req):
            raise LogError(f"{path}: column {req}: cannot write contract CSV without it")
    if not (all(log.has(c) for c in CMD) or all(log.has(c) for c in W)):
        raise LogError(f"{path}: column cmd1: cannot write contract CSV without cmd1..4 or w1..4")
    names = [c for c in CONTRACT_COLUMNS if c in log.columns]
    names += sorted(c for c in log.columns if c not in names and c != "t")
    tmp = path + ".tmp"
    with open(tmp, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["t", *names])
        cols = [log.columns[c] for c in names]
        for i, t in enumerate(log.t_s):
            w.writerow([_fmt(t), *(_fmt(c[i]) for c in cols)])
    os.replace(tmp, path)
    side = {k: v for k, v in (("vehicle", log.meta.get("vehicle")),
                              ("notes", list(log.meta.get("notes", ()))),
                              ("sources", dict(log.meta.get("column_source", {})))) if v}
    if side:
        import tomli_w
        with open(path + ".meta.toml", "wb") as fh:
            tomli_w.dump(side, fh)
