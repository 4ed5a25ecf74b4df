"""Reader of PX4 ULog (``.ulg``) files through ``pyulog``.

PX4 already logs in the project's frames (NED world, FRD body, SI units, quaternions
Hamilton w-first rotating FRD into NED), so the mapping is renaming and the RPM scale:

| topic (instance 0)        | field                      | column            |
|---------------------------|----------------------------|-------------------|
| sensor_combined           | gyro_rad[0..2]             | gx, gy, gz        |
| sensor_combined           | accelerometer_m_s2[0..2]   | ax, ay, az        |
| vehicle_attitude          | q[0..3]                    | qw, qx, qy, qz    |
| vehicle_local_position    | x, y, z, vx, vy, vz        | same              |
| actuator_outputs          | output[0..15] (µs)         | out1..out16       |
| actuator_motors           | control[0..11] (0..1)      | motor_norm1..     |
| esc_status                | esc[i].esc_rpm             | wout{i+1} (rad/s) |
| battery_status            | voltage_v                  | vbat              |
| vehicle_magnetometer      | magnetometer_ga[0..2]      | mx, my, mz        |

Time base: each topic's ``timestamp`` (µs since boot) -> s, streams merged on the union.
Unused actuator_outputs channels (always 0 or NaN) are dropped.
"""

from __future__ import annotations

import os

import numpy as np

from fcsim.io.flight_log import RPM_TO_RAD_S, FlightLog, LogError, merge_streams, read_log_bytes
from fcsim.io.quality import finish

MAGIC = b"ULog\x01\x12\x35"


def _vec(prefix: str, names, n=None):
    return {f"{prefix}[{i}]": (c, 1.0) for i, c in enumerate(names[:n] if n else names)}


#: topic -> {field: (column, scale)}
TOPIC_MAP = {
    "sensor_combined": {**_vec("gyro_rad", ("gx", "gy", "gz")),
                        **_vec("accelerometer_m_s2", ("ax", "ay", "az"))},
    "vehicle_attitude": _vec("q", ("qw", "qx", "qy", "qz")),
    "vehicle_local_position": {k: (k, 1.0) for k in ("x", "y", "z", "vx", "vy", "vz")},
    "actuator_outputs": _vec("output", tuple(f"out{i}" for i in range(1, 17))),
    "actuator_motors": _vec("control", tuple(f"motor_norm{i}" for i in range(1, 13))),
    "esc_status": {f"esc[{i}].esc_rpm": (f"wout{i + 1}", RPM_TO_RAD_S) for i in range(8)},
    "battery_status": {"voltage_v": ("vbat", 1.0)},
    "vehicle_magnetometer": _vec("magnetometer_ga", ("mx", "my", "mz")),
}


def _truncation_note(path: str) -> str | None:
    """Walk the message headers (uint16 size, uint8 type) and say if the file ends
    inside a message: pyulog silently drops such a partial last message."""
    with open(path, "rb") as fh:
        buf = fh.read()
    idx, n = 16, len(buf)
    while idx + 3 <= n:
        size = buf[idx] | (buf[idx + 1] << 8)
        if idx + 3 + size > n:
            break
        idx += 3 + size
    if idx == n:
        return None
    return f"ULog: file truncated inside a message at byte {idx} (partial message dropped)"


def read_ulog(path: str | os.PathLike) -> FlightLog:
    """Read a PX4 ULog into a :class:`FlightLog` (mapping in the module docstring)."""
    from pyulog import ULog
    path = str(path)
    head = read_log_bytes(path, 16)
    if not head.startswith(MAGIC) or len(head) < 16:
        raise LogError(f"{path}: not a ULog file (bad magic)")
    try:
        ulog = ULog(path, list(TOPIC_MAP))
    except Exception as exc:  # pyulog raises bare Exception/struct.error/IndexError
        raise LogError(f"{path}: corrupt or truncated ULog ({type(exc).__name__}: {exc})"
                       ) from None
    streams = {}
    notes = []
    for d in ulog.data_list:
        if d.multi_id != 0 or d.name not in TOPIC_MAP:
            continue
        fields = TOPIC_MAP[d.name]
        cols = {}
        for f, (col, scale) in fields.items():
            if f in d.data:
                cols[col] = np.asarray(d.data[f], dtype=float) * scale
        if d.name == "actuator_outputs":
            cols = {k: v for k, v in cols.items() if np.nanmax(np.abs(v), initial=0.0) > 0}
        if d.name == "battery_status" and "vbat" not in cols \
                and "voltage_filtered_v" in d.data:
            cols["vbat"] = np.asarray(d.data["voltage_filtered_v"], dtype=float)
        if cols:
            streams[d.name] = (np.asarray(d.data["timestamp"], dtype=np.int64) * 1e-6, cols)
    if ulog.file_corruption:
        notes.append("ULog: pyulog reports file corruption; data after it may be missing")
    trunc = _truncation_note(path)
    if trunc:
        notes.append(trunc)
    dropouts = sum(x.duration for x in ulog.dropouts)
    if dropouts:
        notes.append(f"ULog: logger dropouts total {dropouts} ms")
    missing = [t for t in TOPIC_MAP if t not in streams and t != "actuator_motors"]
    if missing:
        notes.append("ULog topics not found: " + ", ".join(missing))
    t_s, cols, merge_notes = merge_streams(streams)
    if len(t_s) == 0:
        raise LogError(f"{path}: ULog has none of the topics " + ", ".join(TOPIC_MAP))
    meta = {"vehicle": ulog.msg_info_dict.get("sys_name"), "notes": notes + merge_notes,
            "cmd_units": "us", "topics": sorted(streams),
            "output_columns": sorted((k for k in cols if k.startswith("out")),
                                     key=lambda k: int(k[3:]))}
    return finish(path, "ulog", t_s, cols, meta)
