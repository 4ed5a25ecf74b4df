"""Fly one hidden-effect log: truth draw → truth plant → standard manoeuvre → contract CSV.

The identifier sees only the CSV (``Recorder.save_csv``, the flight-log
contract) and the baseline vehicle ``configs/vehicles/daza-quad.toml``; the
answer key stays here.  Wall time is read only through ``fcsim.pacing`` (an
unpaced ``WallPacer``), for the sim-seconds-per-wall-second figure.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from fcsim.config import DEFAULT_VEHICLE, load_vehicle
from fcsim.pacing import WallPacer
from fcsim.recorder import Recorder
from fcsim.runner import Simulation
from manoeuvre import fly_standard
from truth_hooks import TruthModel
from truth_models import DRAWS, answer_key, draw_truth, truth_vehicle

BASELINE_VEHICLE = DEFAULT_VEHICLE


def _stream(effect: str | None, seed: int) -> np.random.SeedSequence:
    """Independent, reproducible streams per (effect, seed)."""
    names = list(DRAWS)
    # singles 1..16; a pair "a+b" 100 + 32·i + j (its own streams, not a single's)
    idx = (0 if effect is None else 1 + names.index(effect) if "+" not in effect
           else 100 + 32 * names.index(effect.split("+")[0]) + names.index(effect.split("+")[1]))
    return np.random.SeedSequence((int(seed), idx, 0x51D))


def fly(effect: str | None, seed: int, tmp_dir: str | Path, scale: float = 1.0) -> tuple[Path, dict]:
    """Fly the standard manoeuvre with ``effect`` hidden (None = clean).

    Parameters
    ----------
    effect : str or None
        A name of the spec vocabulary (``truth_models.DRAWS``), a pair "a+b"
        (``truth_models.PAIRS``), or None.
    seed : int
        Draws the magnitude, the nominal perturbations, gusts and sensor noise.
    tmp_dir : path
        Where ``<effect>-<seed>.csv`` is written.
    scale : float
        Shortens hovers, chirps and cruises (``manoeuvre.fly_standard``).

    Returns
    -------
    (csv_path, answer_key)
        The key (``truth_models.answer_key``) plus ``segments``,
        ``duration_s``, ``wall_s`` and ``sim_per_wall`` (sim s per wall s).
    """
    base = load_vehicle(BASELINE_VEHICLE)
    draw_ss, noise_ss = _stream(effect, seed).spawn(2)
    truth = draw_truth(effect, np.random.default_rng(draw_ss), base)
    rec = Recorder()
    sim = Simulation(truth_vehicle(base, truth), seed=int(seed), recorder=rec)
    model = TruthModel(truth.params, np.random.default_rng(noise_ss))
    model.install(sim)
    wall = WallPacer(speedup=None)
    segments = fly_standard(sim, scale)
    wall_s = wall.wall_elapsed_s()
    out = Path(tmp_dir) / f"{effect or 'clean'}-{seed}.csv"
    rec.save_csv(out)
    if model.vbat_log:
        _replace_vbat(out, model.vbat_log)
    t_fly = (segments["takeoff"][0], segments["land"][0])
    key = answer_key(truth, base, model.gyro_bias_mean(*t_fly),
                     _accel_bias_as_logged(out, model.sf_log, t_fly) if model.sf_log else None)
    key.update({"segments": segments, "duration_s": sim.time_s, "wall_s": wall_s,
                "sim_per_wall": sim.time_s / max(wall_s, 1e-9), "seed": int(seed)})
    return out, key


def _accel_bias_as_logged(path: Path, sf_log, t_fly) -> tuple[float, float]:
    """(b_x, b_y) as the log shows them: mean logged accel minus mean true specific force
    over the flight. AeroQuad's oversampled mean is a C integer division (truncation
    toward zero, firmware_model.drivers.i2c_device.c_div): with a few LSB of vibration
    noise it shrinks a constant offset of one or two LSB (3.8·10⁻² m/s²) by ≈ 10 %, and
    no bias model can see past that."""
    from fcsim.io.read_any import read_any
    log = read_any(str(path))
    t = log.t_s
    a = np.array(sf_log)
    t0, t1 = max(t_fly[0], a[0, 0]), min(t_fly[1], a[-1, 0])
    m, ma = (t >= t0) & (t <= t1), (a[:, 0] >= t0) & (a[:, 0] <= t1)
    return tuple(float(np.nanmean(log.columns[c][m]) - np.mean(a[ma, j]))
                 for c, j in (("ax", 1), ("ay", 2)))


def _replace_vbat(path: Path, log: list[tuple[float, float]]) -> None:
    """The truth battery's loaded voltage in the ``vbat`` column (the plant's own is not it)."""
    lines = path.read_text().splitlines()
    header = lines[0].split(",")
    it, iv = header.index("t"), header.index("vbat")
    t_log = np.array([t for t, _ in log])
    v_log = np.array([v for _, v in log])
    out = [lines[0]]
    for line in lines[1:]:
        cells = line.split(",")
        t = float(cells[it])
        cells[iv] = repr(float(np.interp(t, t_log, v_log)))
        out.append(",".join(cells))
    path.write_text("\n".join(out) + "\n")
