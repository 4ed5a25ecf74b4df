"""Signal conditioning shared by the emulated chips: noise blocks, a first-order
low-pass, and integer quantisation with saturation.

All three run on every simulated sample (hundreds per second per chip), so they
work on plain Python floats; the noise is drawn from the injected generator in
blocks and indexed, so there is one numpy call per ``block`` samples.
"""
from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


class GaussianBlock:
    """Standard-normal deviates drawn ``block`` at a time from ``rng``.

    Parameters
    ----------
    rng : numpy.random.Generator
        The chip's own generator (spawned by the board from the config seed).
    block : int
        Deviates per draw (default 3 × 1024: 1024 three-axis samples).
    """

    __slots__ = ("_rng", "_block", "_buf", "_i")

    def __init__(self, rng: np.random.Generator, block: int = 3 * 1024) -> None:
        self._rng = rng
        self._block = block
        self._buf: list[float] = []
        self._i = 0

    def next3(self) -> tuple[float, float, float]:
        """Three independent N(0, 1) deviates."""
        i = self._i
        if i + 3 > len(self._buf):
            self._buf = self._rng.standard_normal(self._block).tolist()
            i = 0
        self._i = i + 3
        b = self._buf
        return b[i], b[i + 1], b[i + 2]


class FirstOrderLowPass3:
    """Three-axis first-order low-pass, discretised exactly for a held input.

    ``y += α·(u − y)`` with ``α = 1 − exp(−Δt/τ)``, ``τ = 1/(2π·f_c)``, Δt the
    elapsed time since the previous input.  This is the zero-order-hold exact
    discretisation of ``τ·ẏ + y = u``; it stands in for the chips' internal
    digital filters (docs/sensors.md).  The first input initialises the state
    (no start-up transient).  ``cutoff_hz = None`` passes the input through.
    """

    __slots__ = ("cutoff_hz", "_y0", "_y1", "_y2", "_t_us", "_dt_us", "_alpha")

    def __init__(self, cutoff_hz: float | None) -> None:
        self.cutoff_hz = cutoff_hz
        self.reset()

    def reset(self) -> None:
        """Forget the state; the next input re-initialises it."""
        self._t_us: int | None = None
        self._y0 = self._y1 = self._y2 = 0.0
        self._dt_us = -1
        self._alpha = 1.0

    def set_cutoff(self, cutoff_hz: float | None) -> None:
        """Change the corner frequency (a register write), keeping the state."""
        if cutoff_hz != self.cutoff_hz:
            self.cutoff_hz = cutoff_hz
            self._dt_us = -1

    def step(self, u: tuple[float, float, float], t_us: int) -> tuple[float, float, float]:
        """Filter input ``u`` applied at ``t_us``; returns the output."""
        t0 = self._t_us
        self._t_us = t_us
        if t0 is None or self.cutoff_hz is None:
            self._y0, self._y1, self._y2 = u[0], u[1], u[2]
            return self._y0, self._y1, self._y2
        dt_us = t_us - t0
        if dt_us != self._dt_us:
            self._dt_us = dt_us
            self._alpha = 1.0 - math.exp(-max(dt_us, 0) * 1e-6 * TWO_PI * self.cutoff_hz)
        a = self._alpha
        self._y0 += a * (u[0] - self._y0)
        self._y1 += a * (u[1] - self._y1)
        self._y2 += a * (u[2] - self._y2)
        return self._y0, self._y1, self._y2


def quantise(value: float, lsb_per_unit: float, lo: int, hi: int) -> int:
    """Round ``value·lsb_per_unit`` to the nearest count and saturate to [lo, hi]."""
    c = math.floor(value * lsb_per_unit + 0.5)
    return lo if c < lo else hi if c > hi else c
