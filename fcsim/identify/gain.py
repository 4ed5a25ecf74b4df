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
