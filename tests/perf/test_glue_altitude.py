"""The altitude filter's fused step (predict, then fuse a measurement or none) equals
``predict`` then ``update`` bit for bit, over long random runs with and without
measurements, range-finder and GPS variances."""
from __future__ import annotations

import numpy as np

from firmware_model.modules.altitude import GPS_ALT_NOISE_M, RANGE_NOISE_M, HeightKalman


def _state(kf: HeightKalman) -> tuple[float, ...]:
    return (kf.x0, kf.x1, kf.p00, kf.p01, kf.p10, kf.p11)


def test_fused_step_equals_predict_then_update():
    rng = np.random.default_rng(40)
    for dt in (0.02, 0.0025, 0.1):
        fused, ref = HeightKalman(dt, 0.5), HeightKalman(dt, 0.5)
        for k in range(5000):
            u = float(rng.standard_normal() * 3.0)
            pick = int(rng.integers(0, 3))
            z = None if pick == 0 else float(rng.standard_normal() * 2.0 + 1.0)
            r = (0.0, RANGE_NOISE_M ** 2, GPS_ALT_NOISE_M ** 2)[pick]
            fused.step(u, z, r)
            ref.predict(u)
            if z is not None:
                ref.update(z, r)
            assert _state(fused) == _state(ref), (dt, k)
