"""Residual diagnostics: Ljung–Box tells white from coloured residuals."""
from __future__ import annotations

import numpy as np

from fcsim.identify.diagnostics import acf, ljung_box


def test_ljung_box_white_noise_is_white_and_ar1_is_not():
    rng = np.random.default_rng(5)
    white = rng.standard_normal(4000)
    ar = np.zeros(4000)
    for k in range(1, 4000):
        ar[k] = 0.8 * ar[k - 1] + rng.standard_normal()
    assert ljung_box(white)[1] > 0.001          # a 0.1 % test: seed 5 is a 0.6 % draw
    q_ar, p_ar = ljung_box(ar)
    assert p_ar < 1e-6 and q_ar > 1000
    r = acf(ar, 3)
    assert r[0] == 1.0
    np.testing.assert_allclose(r[1:], [0.8, 0.64, 0.512], atol=0.05)


def test_acf_of_a_constant_is_zero_not_nan():
    assert np.all(acf(np.ones(100), 5) == 0.0)
