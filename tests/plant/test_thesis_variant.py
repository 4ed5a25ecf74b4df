"""Where the thesis variant (eq. 2.8, body inertia in world axes) parts from physics.

The cases and the measures live in ``fcsim/thesis_compare.py`` (which draws
the figure of ``docs/thesis-variant.md``); here the numbers are asserted.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from fcsim.thesis_compare import (
    CASES, attitude_gap_rad, body_from_euler_rates, energy_drift, euler_rates_from_body,
    momentum_drift, run_case,
)


@pytest.fixture(scope="module")
def rolled_turn(cfg):
    return {v: run_case(cfg, CASES["rolled_turn"], v) for v in ("newton_euler", "thesis")}


@pytest.fixture(scope="module")
def tumble(cfg):
    return {v: run_case(cfg, CASES["tumble"], v) for v in ("newton_euler", "thesis")}


def test_thesis_variant_kinematic_inverse_round_trips():
    euler, rates = (0.4, -0.3, 1.2), (0.7, -1.1, 0.25)
    np.testing.assert_allclose(body_from_euler_rates(euler, euler_rates_from_body(euler, rates)), rates,
                               rtol=1e-12)


def test_thesis_variant_rolled_turn_is_a_false_equilibrium(cfg, rolled_turn):
    """Rolled 30°, turning about the vertical, no torque.

    Thesis: ω = ψ̇·a3 and diag(I) in world axes make ω × I·ω = 0, so roll and
    turn rate stay put while the true world angular momentum R·I·ω turns with
    the heading: its horizontal part is ψ̇·(Izz − Iyy)·sin φ·cos φ, and
    max |L(t) − L(0)| = 2·|L_h|.  Newton–Euler: L fixed, the body nutates.
    """
    ixx, iyy, izz = cfg.body.inertia_kg_m2
    phi, r = math.radians(30.0), 2.0
    th, ne = rolled_turn["thesis"], rolled_turn["newton_euler"]
    np.testing.assert_allclose(th.euler_ned_rad[:, 0], phi, atol=1e-12)
    l_h = r * (izz - iyy) * math.sin(phi) * math.cos(phi)
    l_mag = r * math.hypot(iyy * math.sin(phi), izz * math.cos(phi))
    assert momentum_drift(th) == pytest.approx(2 * l_h / l_mag, rel=2e-3)     # 0.419
    assert momentum_drift(ne) < 1e-10
    assert energy_drift(ne) < 1e-10
    # the real body swings through level and beyond (nutation), the thesis's does not
    assert ne.euler_ned_rad[:, 0].min() < math.radians(-20.0)


def test_thesis_variant_tumble_breaks_energy_and_momentum(tumble):
    """Torque-free tumble from (2, 1, 0.5) rad/s: physics conserves ½ωᵀIω and R·I·ω."""
    ne, th = tumble["newton_euler"], tumble["thesis"]
    assert momentum_drift(ne) < 1e-10
    assert energy_drift(ne) < 1e-10
    assert momentum_drift(th) > 1.0       # measured 2.25
    assert energy_drift(th) > 0.3         # measured 0.61


def test_thesis_variant_agrees_near_level(cfg):
    """1°-scale attitude, 0.05 rad/s rates, hover thrust, 1 s: second-order gap only.

    The rates (0.05 rad/s) move the attitude by ≈ 5° in 1 s; the variants
    differ by ω²-terms ≈ 0.05² rad/s² → ≈ ½·2.5e-3 rad = 0.07° (measured 0.12°).
    """
    runs = {v: run_case(cfg, CASES["near_level"], v) for v in ("newton_euler", "thesis")}
    gap = attitude_gap_rad(runs["newton_euler"], runs["thesis"])
    assert gap.max() < math.radians(0.2)
    assert gap[10] < math.radians(2e-3)           # 0.1 s: still well below 0.002°
    dpos = np.linalg.norm(runs["newton_euler"].position_ned_m - runs["thesis"].position_ned_m, axis=1)
    assert dpos.max() < 3e-3
    # but they do differ: the thesis variant is not the same model
    assert gap.max() > math.radians(0.01)
