"""Plots of stand data against the fits (matplotlib, Agg backend, PNG files).

``bench run``: force and torque against ω per propeller with the thesis's
quadratic fits (thesis figures 3.7, 3.8) and their residuals.  ``bench fit``:
per file, thrust against speed (speed law) and against the command (ESC-line
baseline and the extended command map), and the residuals.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (backend first)
import numpy as np  # noqa: E402

from fcsim.bench.fit import command_map_thrust  # noqa: E402
from fcsim.bench.processing import StandPoints  # noqa: E402
from fcsim.io.stand_log import StandLog  # noqa: E402


def _params(fit_dict: dict) -> dict:
    vals = {k: v["value"] for k, v in fit_dict["params"].items()}
    vals.update(fit_dict.get("fixed", {}))
    return vals


def plot_run(points: StandPoints, rep: dict, out_dir: str | Path) -> list[Path]:
    """Force and torque vs ω with the fits, and residuals: ``bench_run.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    kf, kt = rep["fit"]["kf_n_s2_rad2"], rep["fit"]["kt_nm_s2_rad2"]
    w = points.speed_rad_s
    grid = np.linspace(0.0, w.max() * 1.05, 200)
    fig, ax = plt.subplots(2, 2, figsize=(11, 8), sharex=True)
    for p in np.unique(points.propeller):
        m = points.propeller == p
        ax[0, 0].plot(w[m], points.force_n[m], "o", ms=4, label=f"H{p + 1}")
        ax[0, 1].plot(w[m], points.torque_nm[m], "o", ms=4, label=f"H{p + 1}")
        ax[1, 0].plot(w[m], points.force_n[m] - kf * w[m] ** 2, "o", ms=4)
        ax[1, 1].plot(w[m], points.torque_nm[m] - kt * w[m] ** 2, "o", ms=4)
    ax[0, 0].plot(grid, kf * grid ** 2, "k-", label=f"F = {kf:.3e} w^2")
    ax[0, 1].plot(grid, kt * grid ** 2, "k-", label=f"T = {kt:.3e} w^2")
    for a, lab in zip(ax.flat, ("force [N]", "torque [N m]", "force residual [N]",
                                "torque residual [N m]")):
        a.set_ylabel(lab)
        a.grid(True, alpha=0.3)
    for a in ax[1]:
        a.set_xlabel("w [rad/s]")
        a.axhline(0.0, color="k", lw=0.8)
    ax[0, 0].legend(fontsize=8)
    ax[0, 1].legend(fontsize=8)
    fig.suptitle(f"bench run: {rep['vehicle']}, {rep['propellers']} propellers, seed {rep['seed']}")
    fig.tight_layout()
    path = out / "bench_run.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return [path]


def plot_file(log: StandLog, res: dict, out_dir: str | Path) -> Path:
    """Thrust vs speed and vs command with fits, and residuals: ``<name>.png``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(2, 2, figsize=(11, 8))
    sm, cm = log.speed_mask(), log.command_mask()
    if "speed_law" in res:
        law = _params(res["speed_law"]["chosen"])
        w = log.speed_rad_s[sm]
        grid = np.linspace(0.0, w.max() * 1.05, 200)

        def pred(x):
            return law["kf"] * x ** 2 + law.get("b", 0.0) * x + law.get("c", 0.0)
        ax[0, 0].plot(w, log.thrust_n[sm], "o", ms=4, label="data")
        ax[0, 0].plot(grid, pred(grid), "k-", label=res["speed_law"]["chosen"]["model"])
        ax[1, 0].plot(w, log.thrust_n[sm] - pred(w), "o", ms=4)
    ax[0, 0].set_xlabel("w [rad/s]")
    ax[0, 0].set_ylabel("thrust [N]")
    ax[1, 0].set_xlabel("w [rad/s]")
    ax[1, 0].set_ylabel("speed-law residual [N]")
    u = log.normalised_command
    ax[0, 1].plot(log.command[cm], log.thrust_n[cm], "o", ms=4, label="data")
    if (~cm).any():
        ax[0, 1].plot(log.command[~cm], log.thrust_n[~cm], "x", ms=6, label="excluded")
    if "command_map" in res:
        cmap = _params(res["command_map"]["chosen"])
        vr = res["command_map"]["v_ref_v"]
        order = np.argsort(log.command)
        ext = command_map_thrust(u, log.voltage_v / vr, cmap["a_n"], cmap["expo"], cmap["gamma"])
        ax[0, 1].plot(log.command[order], ext[order], "k-", label="command map")
        ax[1, 1].plot(log.command[cm], (log.thrust_n - ext)[cm], "o", ms=4, label="command map")
        if "gain" in res:
            base = res["kf_n_s2_rad2"] * (res["gain"]["baseline_speed_at_full_rad_s"] * u) ** 2
            ax[0, 1].plot(log.command[order], base[order], "r--", label="Kf w^2, linear ESC")
            ax[1, 1].plot(log.command[cm], (log.thrust_n - base)[cm], "r.", label="Kf w^2, linear ESC")
    ax[0, 1].set_xlabel(f"command [{log.command_units}]")
    ax[0, 1].set_ylabel("thrust [N]")
    ax[1, 1].set_xlabel(f"command [{log.command_units}]")
    ax[1, 1].set_ylabel("residual [N]")
    for a in ax.flat:
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=8)
    fig.suptitle(log.name)
    fig.tight_layout()
    path = out / (Path(log.name).stem + ".png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
