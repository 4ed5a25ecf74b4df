"""Held-out scores: per-channel RMSE and the gain 1 − RMSE_ext/RMSE_base (identify.md).

Channels have different units (m/s², rad/s²), so the gain over several channels is taken
on the ratio of mean squares per channel: gain = 1 − sqrt(mean_c MSE_ext,c / MSE_base,c).
For one channel this is exactly 1 − RMSE_ext/RMSE_base.
"""
from __future__ import annotations

import math

import numpy as np


def rmse_by_channel(resid: dict[str, np.ndarray], mask: np.ndarray, channels) -> dict[str, float]:
    """RMSE of each channel over the rows of ``mask``."""
    return {ch: float(np.sqrt(np.mean(resid[ch][mask] ** 2))) for ch in channels}


def gain(base: dict[str, float], ext: dict[str, float], channels) -> float:
    """1 − sqrt(mean over ``channels`` of (RMSE_ext/RMSE_base)²); 0 when no channel."""
    chs = [c for c in channels if c in base and base[c] > 0]
    if not chs:
        return 0.0
    return 1.0 - math.sqrt(float(np.mean([(ext[c] / base[c]) ** 2 for c in chs])))


def worst_channel_change(base: dict[str, float], ext: dict[str, float]) -> float:
    """Largest relative RMSE increase over all channels (0 if none got worse)."""
    return max([0.0] + [ext[c] / base[c] - 1.0 for c in base if base[c] > 0])


#: a held-out row counts for an effect's gain when the effect's correction there is at
#: least this fraction of its 99th-percentile size (ground effect acts only near the
#: ground, drag only when moving: elsewhere the rows carry noise, not the effect)
ACTIVE_FRACTION = 0.05


def active_rows(pred_ref: dict, pred_ext: dict, sigma: dict, channels, test: np.ndarray) -> np.ndarray:
    """Held-out rows where the correction (ext − ref, per channel in units of σ) acts."""
    chs = [c for c in channels if c in pred_ref]
    if not chs:
        return test
    d = np.sqrt(sum(((pred_ext[c] - pred_ref[c]) / sigma[c]) ** 2 for c in chs))
    ref = float(np.quantile(d[test], 0.99)) if test.any() else 0.0
    if ref <= 0.0:
        return test
    m = test & (d >= ACTIVE_FRACTION * ref)
    return m if m.sum() >= 20 else test


def active_channels(pred_ref: dict, pred_ext: dict, base_rmse: dict, channels, mask) -> list:
    """Channels an effect visibly acts on: its correction's RMS there is at least
    ``ACTIVE_FRACTION`` of that channel's reference residual RMS (rotor drag with k_z ≈ 0
    does not act on az, so az does not dilute its gain)."""
    out = []
    for c in channels:
        if c not in pred_ref or base_rmse.get(c, 0.0) <= 0.0:
            continue
        corr = float(np.sqrt(np.mean((pred_ext[c][mask] - pred_ref[c][mask]) ** 2)))
        if corr >= ACTIVE_FRACTION * base_rmse[c]:
            out.append(c)
    return out or list(channels)
