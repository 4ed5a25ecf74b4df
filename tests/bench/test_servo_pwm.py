"""Arduino map / Servo library pulse chain (thesis appendix A.1)."""
import pytest

from fcsim.bench.servo_pwm import (ServoTiming, analog_to_angle, arduino_map, command_range_report,
                                   command_to_pulse_us, frame_start_us, servo_write_pulse_us)


def test_arduino_map_truncates_toward_zero():
    assert arduino_map(1023, 0, 1023, 0, 179) == 179
    assert arduino_map(1022, 0, 1023, 0, 179) == 178       # 178.82 truncated, not rounded
    assert arduino_map(6, 0, 1023, 0, 179) == 1            # 1.05
    assert arduino_map(5, 0, 1023, 0, 179) == 0            # 0.87
    assert arduino_map(-5, 0, 10, 0, 3) == -1              # C division: -1.5 → -1, not -2


def test_servo_write_angle_endpoints():
    assert servo_write_pulse_us(0) == 544.0
    assert servo_write_pulse_us(179) == 2389.0             # map(179,0,180,544,2400) = 2389.69 → 2389
    assert servo_write_pulse_us(180) == 2400.0
    assert servo_write_pulse_us(90) == 1472.0
    assert servo_write_pulse_us(500) == 2400.0             # angles clamp to 180


def test_servo_write_microseconds_and_clamp():
    assert servo_write_pulse_us(1500) == 1500.0
    assert servo_write_pulse_us(3000) == 2400.0


def test_servo_ticks_quantise_at_8mhz():
    fio = ServoTiming(clock_hz=8_000_000)
    assert fio.tick_us == 1.0
    assert ServoTiming().tick_us == 0.5
    assert servo_write_pulse_us(1500, fio) == 1500.0


def test_analog_chain_monotone_and_range():
    pulses = [command_to_pulse_us(c) for c in range(1024)]
    assert all(b >= a for a, b in zip(pulses, pulses[1:]))
    assert pulses[0] == 544.0 and pulses[-1] == 2389.0
    assert analog_to_angle(512) == 89
    with pytest.raises(ValueError):
        analog_to_angle(1024)


def test_command_range_dead_and_saturated_for_1000_2000_esc():
    r = command_range_report(1000, 2000)
    assert r.dead == (0, 257)              # angle 44 → 997 µs; 258 → angle 45 → 1008 µs
    assert r.saturated == (812, 1023)      # angle 142 → 2008 µs
    assert r.live == (258, 811)
    assert r.dead_fraction == pytest.approx(258 / 1024)
    assert command_to_pulse_us(257) < 1000 < command_to_pulse_us(258)


def test_frame_start_rounds_up_to_20ms():
    assert frame_start_us(0) == 0
    assert frame_start_us(1) == 20_000
    assert frame_start_us(40_000) == 40_000
