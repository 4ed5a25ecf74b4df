"""Linearisation about hover (thesis §2.4): A, B, the four double integrators, the CLI."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from fcsim import cli
from fcsim.linearize import INPUT_NAMES, STATE_NAMES, input_matrix, linearize

#: thesis eq. 3.7–3.10, north-west-up frame, 1/s²
THESIS = {"Z/U4": 3.185e-6, "Phi/U1": 8.543e-5, "Theta/U2": 8.365e-5, "Psi/U3": 1.748e-5}
#: NED/FRD sign of each (thrust up is −d; pitch input is nose-down; yaw input is counter-clockwise)
NED_SIGN = {"Z/U4": -1.0, "Phi/U1": 1.0, "Theta/U2": -1.0, "Psi/U3": -1.0}


@pytest.fixture(scope="module")
def lin(cfg):
    return linearize(cfg)


def _s(name: str) -> int:
    return STATE_NAMES.index(name)


def test_linearize_transfer_functions_match_thesis(lin):
    for name, ref in THESIS.items():
        assert lin.tf_thesis[name] == pytest.approx(ref, rel=5e-3)
        assert lin.tf_ned[name] == pytest.approx(NED_SIGN[name] * ref, rel=5e-3)


def test_linearize_transfer_functions_from_vehicle_constants(cfg, lin):
    """Kf/M, √2·Kf·L/(2·Ixx), √2·Kf·L/(2·Iyy), Kt/Izz (thesis eq. 2.48–2.51)."""
    kf, kt, arm = cfg.rotor.kf_n_s2_rad2, cfg.rotor.kt_nm_s2_rad2, cfg.frame.arm_m
    ixx, iyy, izz = cfg.body.inertia_kg_m2
    expected = {"Z/U4": kf / cfg.body.mass_kg, "Phi/U1": math.sqrt(2) * kf * arm / (2 * ixx),
                "Theta/U2": math.sqrt(2) * kf * arm / (2 * iyy), "Psi/U3": kt / izz}
    for name, value in expected.items():
        assert lin.tf_thesis[name] == pytest.approx(value, rel=1e-6)
        den = lin.denominators[name]           # characteristic polynomial s¹²: all poles at 0
        assert den[0] == 1.0 and np.all(np.abs(den[1:]) < 1e-9)


def test_linearize_a_has_the_gravity_couplings(cfg, lin):
    g = cfg.body.gravity_m_s2
    a = lin.a
    assert a[_s("vn"), _s("pitch")] == pytest.approx(-g, rel=1e-6)
    assert a[_s("ve"), _s("roll")] == pytest.approx(g, rel=1e-6)
    for i, j in (("n", "vn"), ("e", "ve"), ("d", "vd"), ("roll", "p"), ("pitch", "q"), ("yaw", "r")):
        assert a[_s(i), _s(j)] == pytest.approx(1.0, rel=1e-9)
    # nothing else: hover is a chain of integrators plus the two tilt couplings
    mask = np.ones_like(a, dtype=bool)
    for i, j in (("vn", "pitch"), ("ve", "roll"), ("n", "vn"), ("e", "ve"), ("d", "vd"),
                 ("roll", "p"), ("pitch", "q"), ("yaw", "r")):
        mask[_s(i), _s(j)] = False
    assert np.all(np.abs(a[mask]) < 1e-6)


def test_linearize_b_is_decoupled(lin):
    """Each input drives exactly its own acceleration row (u = M·ω², M·Mᵀ = 4·I)."""
    b = lin.b
    rows = {"u_roll": "p", "u_pitch": "q", "u_yaw": "r", "u_throttle": "vd"}
    for j, u in enumerate(INPUT_NAMES):
        nz = np.flatnonzero(np.abs(b[:, j]) > 1e-3 * np.abs(b[:, j]).max())
        assert list(nz) == [_s(rows[u])]


def test_linearize_input_matrix_is_orthogonal(cfg):
    m = input_matrix(cfg)
    np.testing.assert_array_equal(m @ m.T, 4 * np.eye(4))
    # thesis eq. 2.30 rows for motors 1 FL, 2 RL, 3 FR, 4 RR
    np.testing.assert_array_equal(m, [[1, 1, -1, -1], [-1, 1, -1, 1], [1, -1, -1, 1], [1, 1, 1, 1]])


def test_linearize_cli_writes_json(tmp_path, capsys):
    out = tmp_path / "lin.json"
    assert cli.main(["linearize", "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert data["schema"] == "fcsim.linearize/1" and data["vehicle"] == "daza-quad"
    assert np.array(data["A"]).shape == (12, 12) and np.array(data["B"]).shape == (12, 4)
    for name, ref in THESIS.items():
        assert data["transfer_functions_thesis_frame"][name]["num"] == pytest.approx(ref, rel=5e-3)
        assert data["transfer_functions_thesis_frame"][name]["den"] == [1.0, 0.0, 0.0]
    assert "Phi/U1" in capsys.readouterr().out


def test_linearize_cli_bad_vehicle_exits_2(tmp_path, capsys):
    assert cli.main(["linearize", "--vehicle", str(tmp_path / "missing.toml")]) == 2
    err = capsys.readouterr().err
    assert "missing.toml" in err and len(err.strip().splitlines()) == 1
    bad = tmp_path / "bad.toml"
    bad.write_text('schema = "fcsim.vehicle/1"\nname = "x"\nwingspan_m = 3\n')
    assert cli.main(["linearize", "--vehicle", str(bad)]) == 2
    assert "wingspan_m" in capsys.readouterr().err
