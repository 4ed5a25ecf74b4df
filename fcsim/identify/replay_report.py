"""What the closed-loop replay shows: metrics, ``replay.png`` and the report section.

The replay itself is :mod:`fcsim.identify.replay`. Metrics are RMS over every replayed
log sample after each window's start (the start is the measured state by construction):
attitude error (deg, ZYX roll/pitch/yaw, yaw wrapped), velocity error (m/s, NED), height
error (m), and the correction effort per axis (µs: RMS over motors of that axis' share of
the added pulse). A model closer to the vehicle drifts less and needs less correction.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

AXES = ("roll", "pitch", "yaw", "collective")
#: a window whose mean height is below this is shown as the near-ground example
NEAR_GROUND_M = 0.5
VEHICLES = (("baseline", "C0"), ("extended", "C1"))


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x ** 2))) if x.size else float("nan")


def replay_metrics(windows, vehicle: str) -> dict:
    """RMS errors and correction effort of ``vehicle`` over ``windows`` (module doc)."""
    errs = [w.errors(vehicle) for w in windows]
    att = np.concatenate([e["euler_deg"][1:] for e in errs])
    vel = np.concatenate([e["v_ned"][1:] for e in errs])
    hgt = np.concatenate([e["height_m"][1:] for e in errs])
    eff = np.concatenate([w.sim[vehicle]["effort_us"][:-1] for w in windows])
    end = [float(np.hypot(*e["v_ned"][-1, :2])) for e in errs]

    def r(v):
        return round(float(v), 5)
    return {"attitude_rms_deg": {k: r(_rms(att[:, j])) for j, k in enumerate(AXES[:3])},
            "velocity_rms_m_s": {k: r(_rms(vel[:, j])) for j, k in enumerate("NED")},
            "horizontal_velocity_rms_m_s": r(_rms(np.hypot(vel[:, 0], vel[:, 1]))),
            "horizontal_velocity_error_at_window_end_mean_m_s": r(np.mean(end)),
            "height_rms_m": r(_rms(hgt)),
            "effort_rms_us": {k: r(_rms(eff[:, j])) for j, k in enumerate(AXES)}}


def representative_windows(result) -> list[int]:
    """Indices of the windows to plot: largest baseline horizontal velocity error, and
    the lowest window when it is near the ground (and not the same one)."""
    ws = result.windows
    herr = [_rms(np.hypot(*w.errors("baseline")["v_ned"][:, :2].T)) for w in ws]
    pick = [int(np.argmax(herr))]
    low = int(np.argmin([np.mean(w.meas["height_m"]) for w in ws]))
    if low != pick[0] and np.mean(ws[low].meas["height_m"]) < NEAR_GROUND_M:
        pick.append(low)
    return pick


def plot_replay(path: Path, result) -> None:
    """``replay.png``: measured vs baseline vs extended on the representative windows."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    pick = representative_windows(result)
    rows = (("roll [deg]", "euler_deg", 0), ("pitch [deg]", "euler_deg", 1),
            ("v north [m/s]", "v_ned", 0), ("v east [m/s]", "v_ned", 1),
            ("height [m]", "height_m", None))
    fig, axes = plt.subplots(len(rows) + 1, len(pick), figsize=(5.2 * len(pick), 9.5),
                             sharex="col", squeeze=False)
    for col, i in enumerate(pick):
        w = result.windows[i]
        t = w.t_s
        for ax, (label, key, j) in zip(axes[:-1, col], rows):
            m = w.meas[key] if j is None else w.meas[key][:, j]
            ax.plot(t, m, color="k", lw=1.2, label="measured")
            for name, colour in VEHICLES:
                s = w.sim[name][key]
                ax.plot(t, s if j is None else s[:, j], color=colour, lw=0.9, label=name)
            ax.set_ylabel(label, fontsize=8)
            ax.tick_params(labelsize=7)
        ax = axes[-1, col]
        for name, colour in VEHICLES:
            e = w.sim[name]["effort_us"]
            for j, style in ((0, "-"), (1, "--"), (2, "-."), (3, ":")):
                ax.plot(t, e[:, j], color=colour, ls=style, lw=0.8,
                        label=f"{name} {AXES[j]}")
        ax.set_ylabel("correction [µs]", fontsize=8)
        ax.set_xlabel(f"time (s), {Path(w.log).name}", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6, ncol=2, loc="upper right")
        axes[0, col].set_title(f"window {i + 1} of {len(result.windows)} "
                               f"(mean height {np.mean(w.meas['height_m']):.2f} m)", fontsize=9)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def _row(label: str, b, e) -> str:
    return f"| {label} | {b:.4g} | {e:.4g} |"


def report_section(result, image: str | None = "replay.png") -> list[str]:
    """The report's Markdown lines for the replay (table of baseline vs extended)."""
    lines = ["## Closed-loop replay (measured vs simulated, before and after)", ""]
    if not result.available:
        return lines + [result.reason[:1].upper() + result.reason[1:] + ".", ""]
    g = result.gains
    hz = [round((k[2] ** (1.0 / 3.0)) / (2.0 * np.pi), 2) for k in (g.roll, g.yaw, g.height)]
    n_s = sum(float(w.t_s[-1] - w.t_s[0]) for w in result.windows)
    lines += [f"The logged motor commands drive the simulator's plant, once as the baseline "
              f"vehicle and once as the extended one, from the measured state (position, "
              f"velocity, attitude, rates, rotor speeds) at the start of each "
              f"{result.window_s:g} s window ({len(result.windows)} windows, {n_s:.1f} s). "
              f"Open loop the attitude would diverge within a second, so a small PID adds "
              f"µs through the mixer to hold the simulated attitude (roll/pitch {hz[0]:g} Hz, "
              f"yaw {hz[1]:g} Hz) and height ({hz[2]:g} Hz) on the measured ones; horizontal "
              "velocity is free. A model closer to the vehicle drifts less (velocity error) "
              "and needs less correction (effort).", ""]
    plant_fx = [e for e in result.effects if e not in result.sensor_only]
    if not result.effects:
        lines += ["No effect was accepted: baseline and extended are the same vehicle.", ""]
    elif not plant_fx:
        lines += ["The accepted effects are all sensor-side, so both replays move alike.", ""]
    if result.sensor_only:
        lines += [f"{', '.join(result.sensor_only)} change only what the sensors read, not "
                  "the plant's motion: they do not change this replay.", ""]
    if image:
        lines += [f"![replay]({image})", ""]
    b, e = result.metrics["baseline"], result.metrics["extended"]
    lines += ["| RMS over the replayed samples | baseline | extended |", "|---|---|---|"]
    for k in AXES[:3]:
        lines.append(_row(f"attitude error {k} (deg)", b["attitude_rms_deg"][k],
                          e["attitude_rms_deg"][k]))
    for k in "NED":
        lines.append(_row(f"velocity error {k} (m/s)", b["velocity_rms_m_s"][k],
                          e["velocity_rms_m_s"][k]))
    lines.append(_row("horizontal velocity error at window end, mean (m/s)",
                      b["horizontal_velocity_error_at_window_end_mean_m_s"],
                      e["horizontal_velocity_error_at_window_end_mean_m_s"]))
    lines.append(_row("height error (m)", b["height_rms_m"], e["height_rms_m"]))
    for k in AXES:
        lines.append(_row(f"correction effort {k} (µs)", b["effort_rms_us"][k],
                          e["effort_rms_us"][k]))
    return lines + [""]
