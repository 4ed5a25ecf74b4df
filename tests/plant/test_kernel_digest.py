"""The compiled plant kernel's trajectories, pinned bit for bit over the effect combinations.

A speed change of ``fcsim/plant/kernel.py`` or ``fcsim/plant/batch.py`` must not change one bit
of a flight (issue 16).  Each case flies a vehicle with a set of effects in both plant variants,
from rest on the ground and from a tumbling start in the air, through random ESC pulses and a
mid-run fault (weak motor, gust, external force and moment), and hashes the state and outputs
after every advance.  The digests were recorded with the kernel as it was before the speed work
(commit 11414f3); the batch path (plain and with its controller) is hashed over all cases at once.
"""
from __future__ import annotations

import hashlib

import numpy as np
import pytest
from plant_helpers import with_variant

from fcsim.config import load_vehicle
from fcsim.effects import (ActuatorDelay, BatterySag, ComOffset, EscVoltage, FlappingMoment, GroundEffect,
                           InertiaError, MotorLag, QuadraticDrag, RotorDrag, ThrustScale, TranslationalLift,
                           WeakMotor, Wind, YawTorqueScale)
from fcsim.plant import kernel as K
from fcsim.plant import layout as L
from fcsim.plant.batch import PlantBatch
from fcsim.plant.vehicle import Plant

EFFECTS = {
    "default": {},
    "lag": {"motor_lag": MotorLag(0.03)},
    "sag": {"battery_sag": BatterySag(0.3)},
    "sag_lag": {"battery_sag": BatterySag(0.2), "motor_lag": MotorLag(0.02)},
    "esc_voltage_sag": {"esc_voltage": EscVoltage(7.4), "battery_sag": BatterySag(0.1)},
    "lumped_drag": {"rotor_drag": RotorDrag(0.08, 0.02), "quadratic_drag": QuadraticDrag(0.01, 0.02),
                    "flapping_moment": FlappingMoment(k_lon_nm_s_m=0.003, k_lat_nm_s_m=0.002)},
    "per_rotor": {"rotor_drag": RotorDrag(0.08, 0.02, True), "flapping_moment": FlappingMoment(0.003, per_rotor=True),
                  "translational_lift": TranslationalLift(0.02), "wind": Wind(1.0, -2.0, 0.1)},
    "ground_effect": {"ground_effect": GroundEffect(0.0635)},
    "delay_lag": {"actuator_delay": ActuatorDelay(0.004), "motor_lag": MotorLag(0.02)},
    "frame_errors": {"thrust_scale": ThrustScale(0.95), "weak_motor": WeakMotor(2, 0.9),
                     "com_offset": ComOffset(0.01, -0.005), "yaw_torque_scale": YawTorqueScale(-1.0),
                     "inertia_error": InertiaError(1.1, 0.9, 1.2)},
}

#: sha256 of every case, compiled kernel (the reference path agrees to 1e-9: test_integration)
PINNED = {
    "default/newton_euler": "ded4acbbb491c15dcf23aeb5babe7db3e177b93545871d85dfac4e4c45e4f206",
    "default/thesis": "bb40ab946c5ab1dc39abd5a61568849b8a96d23ddcff1ab66a123316efb5538e",
    "lag/newton_euler": "e0c46da448edf1319d43d3e5a4337e38dc8a50b36b45b284263b2c1fbc0d25f9",
    "lag/thesis": "8fc4f339db4320474fa848b633aea83a094e43f347526470f9608ad02b5ebffc",
    "sag/newton_euler": "c2e384e644af17e467a5d56a3314076ba3514289880c64a78cb2a6ed98e97b39",
    "sag/thesis": "746856a7573978baf208f5e020a004bec477d6bee23d38e012612eabe8b2e5e4",
    "sag_lag/newton_euler": "8d9fa97d09d172a4dff7b51a5fc0f73a332977d905d481369d37b3e2e93aa14b",
    "sag_lag/thesis": "a374c0f2dbc806605c5ff1ed31b0983134a206e3889534ab9375fc629d6936a7",
    "esc_voltage_sag/newton_euler": "e0540309e561d09c9d986855c18401c190cb9b3a7002c91138193c9a9c75dcb2",
    "esc_voltage_sag/thesis": "2003d7c4815198832d1cc359378ba8d4b8309a6aef8f256c59e7eb13bd51ea99",
    "lumped_drag/newton_euler": "f8b7b03a0fb74bf2fcdf66576ca35bf85eec963fdf7e9e25a74b7d902a4e1e95",
    "lumped_drag/thesis": "284be3be08f6d42a7d0a6abdac3b5c37b2a0f7899865d9fd43e8b95e65ed4689",
    "per_rotor/newton_euler": "8f8bce6dcf89f133c110aa7d44290ced0562c4fe54ac9e11224ced663c248cf4",
    "per_rotor/thesis": "bead8c44df5ba652af5fadb37a0155213333acaa7610cd30cf29dc50f3aeed62",
    "ground_effect/newton_euler": "f7e03876a36c04d4be01e07facc483b7ae6fd7ad24acc7e54732bafd389ae5f1",
    "ground_effect/thesis": "bc86039312389f38520169b5f542dde9fd5db050551fe330d55f423a6c2c6504",
    "delay_lag/newton_euler": "c34ad30e6f7ed11644af7db0de9e81a04332f4de6b7ab2499f6885a851d556e0",
    "delay_lag/thesis": "2dc7a3b7c134f4db4bfbfd149e9c8fd772431dc500000a6bee8c197d114e95b9",
    "frame_errors/newton_euler": "c670c2f2217c063a42502e0cb507e87b267ca316738986d46064ff8e97c4fa2d",
    "frame_errors/thesis": "5bc41b482d98ab225743db4bf15d8d7c36640beab1c74a6f9ffef83f0b652a28",
    "crazyflie21/newton_euler": "e8fcfb2a63f1d7a2f4f7527fae78ea773fb25b3e7d52b16fba3a65a329422890",
    "batch_advance": "15e9b8c1d5b8ed015441bb54e7bad6ddde8c38fbb35eb8acf227d6f0c4b5e9d2",
    "batch_fly": "8e694ba1e7bb5d7bf3b3ea6da3bddd1afe2029fd318c838997abcaac7f262e1e",
}


def _cases():
    base = load_vehicle()
    for name, effects in EFFECTS.items():
        for variant in ("newton_euler", "thesis"):
            yield f"{name}/{variant}", with_variant(base.with_effects(effects), variant)
    yield "crazyflie21/newton_euler", load_vehicle("configs/vehicles/crazyflie21.toml")


CASES = dict(_cases())


def _fly(cfg, h, airborne: bool) -> None:
    pl = Plant(cfg)
    if airborne:
        pl.reset(position_ned=(0.0, 0.0, -0.4), velocity_ned=(0.5, 0.2, 0.3), euler_rad=(0.1, -0.05, 0.3),
                 rates_frd_rad_s=(0.2, 0.1, -0.3))
    rng = np.random.default_rng(5)
    for k in range(30):
        pl.set_pwm_motors(rng.uniform(1200, 1900, pl.n_motors))
        if k == 10:
            pl.e[L.E_MOTOR_MULT + 1], pl.e[L.E_WIND_N], pl.e[L.E_FX], pl.e[L.E_MZ] = 0.7, 0.5, 0.02, 1e-4
        pl.advance(int(rng.integers(1, 12)))
        h.update(pl.x.tobytes())
        h.update(pl.y.tobytes())


def case_digest(cfg) -> str:
    h = hashlib.sha256()
    _fly(cfg, h, False)
    _fly(cfg, h, True)
    return h.hexdigest()


def batch_digests() -> tuple[str, str]:
    cfgs = list(CASES.values())
    b = PlantBatch(cfgs)
    rng = np.random.default_rng(3)
    plain = hashlib.sha256()
    for _ in range(20):
        b.pwm_us[:, :4] = rng.uniform(1300, 1900, (len(cfgs), 4))
        b.advance(7)
        plain.update(b.x.tobytes())
        plain.update(b.y.tobytes())
    b = PlantBatch(cfgs)
    b.setpoints[:, 0] = -1.0
    b.setpoints[::3, 1] = 0.1
    flown = hashlib.sha256()
    for _ in range(10):
        b.fly(50, 2)
        flown.update(b.x.tobytes())
        flown.update(b.y.tobytes())
    return plain.hexdigest(), flown.hexdigest()


compiled_only = pytest.mark.skipif(K.step.py_func is K.step, reason="digests pinned for the compiled kernel")


@compiled_only
@pytest.mark.parametrize("name", list(CASES))
def test_single_plant_trajectory_is_pinned(name):
    assert case_digest(CASES[name]) == PINNED[name]


@compiled_only
def test_batch_trajectories_are_pinned():
    assert batch_digests() == (PINNED["batch_advance"], PINNED["batch_fly"])


if __name__ == "__main__":      # print the table (to record it on a reference tree)
    for n, c in CASES.items():
        print(f'    "{n}": "{case_digest(c)}",')
    a, f = batch_digests()
    print(f'    "batch_advance": "{a}",\n    "batch_fly": "{f}",')
