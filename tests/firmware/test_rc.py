"""AeroQuad Receiver.h processing (AeroQuad v3.2 ``Libraries/AQ_Receiver``)."""
import pytest

from firmware_model.lib.rc import (Channel, ChannelCal, ReceiverProcessor, default_cals,
                                   is_attitude_mode, stick_to_angle_rad, stick_to_rate_rad_s)

CENTRED = [1500, 1500, 1500, 1000, 1000, 1000, 1000, 1000]


def test_rc_default_cals_smooth_only_yaw():
    cals = default_cals(8)
    assert cals[Channel.YAW].smooth_factor == 0.5
    assert all(c == ChannelCal() for i, c in enumerate(cals) if i != Channel.YAW)


def test_rc_passthrough_except_yaw_ramps_in_from_zero():
    rx = ReceiverProcessor()
    first = rx.process([1600, 1400, 1500, 1200, 1900, 1000, 1000, 1000])
    assert first[Channel.ROLL] == 1600 and first[Channel.PITCH] == 1400
    assert first[Channel.THROTTLE] == 1200 and first[Channel.MODE] == 1900
    assert first[Channel.YAW] == 750  # smooth = 0*0.5 + 1500*0.5, centring leaves it
    for _ in range(20):
        out = rx.process([1600, 1400, 1500, 1200, 1900, 1000, 1000, 1000])
    assert out[Channel.YAW] == pytest.approx(1500, abs=1)


def test_rc_yaw_int_truncation_settles_short_of_rising_input():
    rx = ReceiverProcessor()
    for _ in range(40):
        out = rx.process([1500, 1500, 1701, 1000, 1000, 1000, 1000, 1000])
    assert out[Channel.YAW] == 1700


def test_rc_xmit_factor_scales_about_1500_only_on_sticks():
    rx = ReceiverProcessor(xmit_factor=0.5)
    out = rx.process([1700, 1300, 1500, 1800, 1000, 1000, 1000, 1000])
    assert out[Channel.ROLL] == 1600 and out[Channel.PITCH] == 1400
    assert out[Channel.THROTTLE] == 1800


def test_rc_slope_and_offset_applied_before_smoothing():
    cals = [ChannelCal(slope=2.0, offset=-1500.0)] + list(default_cals(8)[1:])
    rx = ReceiverProcessor(cals)
    assert rx.process([1550] + CENTRED[1:])[Channel.ROLL] == 1600


def test_rc_short_channel_list_refused_with_sizes():
    with pytest.raises(ValueError, match="got 4 channels, calibration has 8"):
        ReceiverProcessor().process([1500] * 4)


def test_rc_stick_scaling_constants():
    assert stick_to_rate_rad_s(2000) == pytest.approx(2.5)
    assert stick_to_rate_rad_s(1000) == pytest.approx(-2.5)
    assert stick_to_angle_rad(2000) == pytest.approx(0.75)
    assert stick_to_angle_rad(1500) == 0.0


def test_rc_mode_switch_threshold():
    assert is_attitude_mode(1501) and not is_attitude_mode(1500)


def _reference_process(cals, xf, sm, cmd, raw_us):
    """ReceiverProcessor.process as first written (per channel, straight from the table)."""
    for ch in range(len(cals)):
        c = cals[ch]
        data = int(c.slope * raw_us[ch] + c.offset)
        sm[ch] = int(sm[ch] * (1.0 - c.smooth_factor) + data * c.smooth_factor)
        if ch < Channel.THROTTLE:
            cmd[ch] = int((sm[ch] - 1500) * xf + 1500)
        else:
            cmd[ch] = sm[ch]
    return list(cmd)


def test_process_equals_the_straight_table_arithmetic_on_any_input():
    import random
    rng = random.Random(16)
    for trial in range(40):
        cals = list(default_cals(8))
        if trial % 3 == 1:
            cals[1] = ChannelCal(slope=rng.uniform(0.5, 1.5), offset=rng.uniform(-50, 50),
                                 smooth_factor=rng.uniform(0.1, 1.0))
        proc = ReceiverProcessor(cals, xmit_factor=rng.choice([1.0, 0.8, 1.25]))
        sm, cmd = [0] * 8, [0] * 8
        for step in range(60):
            raw = [rng.choice([rng.randint(900, 2100), 0, -3, rng.uniform(800, 2200),
                               2 ** 60 + rng.randint(0, 99), -(2 ** 55)]) for _ in range(8)]
            if step == 30:
                proc.cals = tuple(default_cals(8))      # a replaced table is followed
                cals = list(proc.cals)
            assert proc.process(raw) == _reference_process(cals, proc.xmit_factor, sm, cmd, raw)
