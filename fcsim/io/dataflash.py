"""Reader of ArduPilot DataFlash binary logs (``.bin``) through pymavlink ``DFReader_binary``.

ArduPilot logs body rates and specific force in FRD and the EKF state in NED, so the
mapping is renaming plus unit conversion (ArduPilot ``LogStructure.h`` units):

| message (instance 0)  | fields                        | column                     |
|-----------------------|-------------------------------|----------------------------|
| IMU                   | GyrX, GyrY, GyrZ (rad/s)      | gx, gy, gz                 |
| IMU                   | AccX, AccY, AccZ (m/s²)       | ax, ay, az                 |
| ATT                   | Roll, Pitch, Yaw (DEGREES)    | roll, pitch, yaw (rad) → q |
| RCOU                  | C1..C14 (µs)                  | out1..out14                |
| XKF1 / NKF1 (core 0)  | PN, PE, PD; VN, VE, VD        | x, y, z; vx, vy, vz        |
| BAT (instance 0)      | Volt (V)                      | vbat                       |
| ESC (Instance i)      | RPM                           | wout{i+1} (rad/s)          |
| MAG (instance 0)      | MagX, MagY, MagZ (milligauss) | mx, my, mz (gauss)         |

Time base: ``TimeUS`` (µs since boot) of each message; streams merged on the union.
Older logs with per-instance names (IMU2, ESC1..) use instance 0 / ESCn -> ``wout{n}``.
"""

from __future__ import annotations

import math
import os
from collections import defaultdict

import numpy as np

from fcsim.io.flight_log import (RPM_TO_RAD_S, FlightLog, LogError, add_quat_from_euler,
                                 merge_streams, read_log_bytes)
from fcsim.io.quality import finish

HEAD = b"\xa3\x95"
DEG = math.pi / 180.0

#: message -> (stream, {field: (column, scale)})
MESSAGE_MAP = {
    "IMU": ("imu", {"GyrX": ("gx", 1.0), "GyrY": ("gy", 1.0), "GyrZ": ("gz", 1.0),
                    "AccX": ("ax", 1.0), "AccY": ("ay", 1.0), "AccZ": ("az", 1.0)}),
    "ATT": ("att", {"Roll": ("roll", DEG), "Pitch": ("pitch", DEG), "Yaw": ("yaw", DEG)}),
    "RCOU": ("rcou", {f"C{i}": (f"out{i}", 1.0) for i in range(1, 33)}),
    "XKF1": ("ekf", {"PN": ("x", 1.0), "PE": ("y", 1.0), "PD": ("z", 1.0),
                     "VN": ("vx", 1.0), "VE": ("vy", 1.0), "VD": ("vz", 1.0)}),
    "BAT": ("bat", {"Volt": ("vbat", 1.0)}),
    "MAG": ("mag", {"MagX": ("mx", 1e-3), "MagY": ("my", 1e-3), "MagZ": ("mz", 1e-3)}),
}
MESSAGE_MAP["NKF1"] = ("ekf", MESSAGE_MAP["XKF1"][1])
#: Field that names the instance, per message (absent in older logs).
_INSTANCE_FIELD = {"IMU": "I", "XKF1": "C", "NKF1": "C", "BAT": "Inst", "MAG": "I"}


def _instance(m, typ: str) -> int:
    field = _INSTANCE_FIELD.get(typ)
    for f in (field, "Instance", "I"):
        if f and hasattr(m, f):
            return int(getattr(m, f))
    return 0


def read_dataflash(path: str | os.PathLike) -> FlightLog:
    """Read an ArduPilot DataFlash ``.bin`` into a :class:`FlightLog` (table above)."""
    from pymavlink.DFReader import DFReader_binary
    path = str(path)
    head = read_log_bytes(path, 3)
    if head[:2] != HEAD:
        raise LogError(f"{path}: not a DataFlash log (no 0xA3 0x95 header)")
    try:
        reader = DFReader_binary(path, zero_time_base=False)
    except Exception as exc:  # DFReader raises assorted errors on corrupt files
        raise LogError(f"{path}: corrupt DataFlash log ({type(exc).__name__}: {exc})") from None
    rows = defaultdict(list)  # stream -> [(TimeUS, {column: value})]
    n_msgs = 0
    try:
        while True:
            m = reader.recv_msg()
            if m is None:
                break
            n_msgs += 1
            typ = m.get_type()
            if (typ == "ESC" or (typ[:3] == "ESC" and typ[3:].isdigit())) \
                    and hasattr(m, "RPM") and hasattr(m, "TimeUS"):
                idx = _instance(m, "ESC") if typ == "ESC" else int(typ[3:] or 1) - 1
                rows[f"esc{idx}"].append((m.TimeUS, {f"wout{idx + 1}": m.RPM * RPM_TO_RAD_S}))
                continue
            if typ not in MESSAGE_MAP or not hasattr(m, "TimeUS") or _instance(m, typ) != 0:
                continue
            stream, fields = MESSAGE_MAP[typ]
            vals = {col: float(getattr(m, f)) * s for f, (col, s) in fields.items()
                    if hasattr(m, f)}
            rows[stream].append((m.TimeUS, vals))
    except Exception as exc:
        raise LogError(f"{path}: corrupt DataFlash log after {n_msgs} messages "
                       f"({type(exc).__name__}: {exc})") from None
    if not rows:
        raise LogError(f"{path}: DataFlash log has none of " + ", ".join(MESSAGE_MAP)
                       + f" ({n_msgs} messages read)")
    streams = {}
    for stream, recs in rows.items():
        keys = sorted({k for _, v in recs for k in v})
        t = np.array([r[0] for r in recs], dtype=np.int64) * 1e-6
        streams[stream] = (t, {k: np.array([v.get(k, np.nan) for _, v in recs]) for k in keys})
    t_s, cols, notes = merge_streams(streams)
    add_quat_from_euler(cols)
    outs = sorted((k for k in cols if k.startswith("out")), key=lambda k: int(k[3:]))
    meta = {"vehicle": None, "notes": notes, "cmd_units": "us", "output_columns": outs,
            "messages": sorted(rows)}
    return finish(path, "dataflash", t_s, cols, meta)
