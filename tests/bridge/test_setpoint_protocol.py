import math

import pytest

from firmware_model.messages import ManualControl


def test_setpoint_attitude_target_attitude_and_thrust(rig):
    rig.clock.t_us = 5_000_000
    h = math.sqrt(0.5)
    rig.send(rig.gcs.set_attitude_target_encode(0, 1, 1, 7, [h, h, 0.0, 0.0], 9.0, 9.0, 9.0, 0.62))
    rig.step(1)
    (name, t), = [c for c in rig.vehicle.calls if c[0] == "set_attitude_target"]
    assert t.q_ned_frd == pytest.approx((h, h, 0.0, 0.0))
    assert t.body_rates_rad_s is None
    assert t.thrust_norm == pytest.approx(0.62)
    assert t.timestamp_us == 5_010_000           # stamped on receipt (sim time)


def test_setpoint_attitude_target_rates_and_thrust(rig):
    rig.send(rig.gcs.set_attitude_target_encode(0, 1, 0, 128, [1, 0, 0, 0], 0.1, -0.2, 0.3, 2.0))
    rig.step(1)
    t = rig.vehicle.calls[-1][1]
    assert t.q_ned_frd is None
    assert t.body_rates_rad_s == pytest.approx((0.1, -0.2, 0.3))
    assert t.thrust_norm == 1.0                  # clamped to 0..1


def test_setpoint_attitude_target_unnormalised_q_and_ignores(rig):
    rig.send(rig.gcs.set_attitude_target_encode(0, 1, 1, 64 | 4, [2, 0, 0, 0], 0.1, 0.2, 0.3, 0.5))
    rig.send(rig.gcs.set_attitude_target_encode(0, 1, 1, 7, [0, 0, 0, 0], 0, 0, 0, 0.5))
    rig.send(rig.gcs.set_attitude_target_encode(0, 9, 1, 7, [1, 0, 0, 0], 0, 0, 0, 0.5))
    rig.step(1)
    calls = [c[1] for c in rig.vehicle.calls if c[0] == "set_attitude_target"]
    assert len(calls) == 1                       # zero quaternion and other sysid dropped
    t = calls[0]
    assert t.q_ned_frd == pytest.approx((1, 0, 0, 0)) and t.thrust_norm is None
    assert t.body_rates_rad_s == pytest.approx((0.1, 0.2, 0.0))


def test_setpoint_manual_control_and_rc_override(rig):
    rig.send(rig.gcs.manual_control_encode(1, 100, -200, 500, 50, 3))
    rig.send(rig.gcs.rc_channels_override_encode(1, 1, 1500, 1600, 65535, 1100, 0, 0, 0, 0))
    rig.send(rig.gcs.rc_channels_override_encode(1, 1, 65535, 65535, 1700, 65535, 65535, 65535,
                                                 65535, 65535))
    rig.step(1)
    mc = [c[1] for c in rig.vehicle.calls if c[0] == "set_manual_control"]
    assert mc == [ManualControl(10_000, 100, -200, 500, 50, 3)]
    rc = [c[1] for c in rig.vehicle.calls if c[0] == "set_rc_override"]
    assert rc[0][:5] == (1500, 1600, 0, 1100, 0)
    assert rc[1][:5] == (1500, 1600, 1700, 1100, 0)   # UINT16_MAX keeps the earlier value
