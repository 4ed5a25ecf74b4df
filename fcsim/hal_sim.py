"""``SimHal``: the firmware's HAL implemented against the plant.

The firmware sees chips on an I2C bus (the emulated SparkFun 9DOF stick),
analog pins (battery divider, current sensor, MaxSonar range finder), a
receiver, PWM outputs, a GPS module and a parameter store — never the plant.
``update_sensors()`` presents the plant's current truth to the devices; the
runner calls it before each firmware loop pass.

Every device was constructed with the simulation's fault state (a
:class:`DeviceFaults`, :class:`fcsim.faults.SimFaults` in a simulation) and asks
it, as ArduPilot's SITL sensor backends read the ``SIM_`` parameters: the IMU
truth goes through its filter, a dead chip NACKs, the range finder, battery pin,
GPS and receiver show its failures.  Nothing outside edits a device.
"""
from __future__ import annotations

import math
from typing import Protocol, Sequence

import numpy as np

from fcsim.clock import SimClock
from fcsim.plant import layout as L
from fcsim.config import VehicleConfig
from fcsim.plant.vehicle import Plant
from fcsim.sensors.i2c_bus import SimI2cBus
from fcsim.sensors.imu_board import SparkfunImuBoard
from firmware_model.hal import PIN_BATTERY_A, PIN_BATTERY_V, PIN_RANGEFINDER
from firmware_model.messages import GpsFix

#: default receiver pulses: sticks centred, throttle low, attitude mode, AUX low
#: (what ArduPilot SITL's simulated transmitter does too)
DEFAULT_RC_US = (1500, 1500, 1500, 1000, 2000, 1000, 1000, 1000)
EARTH_RADIUS_M = 6_378_137.0
SONAR_VOLTS_PER_M = (3.3 / 512.0) / 0.0254
#: SIM_RC_FAIL 2: every channel centred except throttle at 950 µs, a receiver's failsafe
#: output (ArduPilot ``libraries/SITL/SITL.cpp`` RC_FAIL "All Channels neutral except
#: Throttle is 950us")
NEUTRAL_RC_US = (1500, 1500, 1500, 950) + (1500,) * (len(DEFAULT_RC_US) - 4)
RC_FAIL_NO_PULSES, RC_FAIL_NEUTRAL = 1, 2
#: deviates per draw of the range finder's noise generator
NOISE_BLOCK = 1024
_MOVED_PAST = ("SimAnalog: pins read after the plant moved past the frame they were due in "
               "(read them between update and the next plant advance)")
# the plant's slots the analog pins read, bound once
_Y_VBAT, _Y_CURRENT, _X_QX, _X_QY, _X_PD = L.Y_VBAT, L.Y_CURRENT, L.X_QX, L.X_QY, L.X_PD


class DeviceFaults(Protocol):
    """What the simulated devices ask of the fault state (``fcsim.faults.SimFaults``)."""

    imu_active: bool
    nack_epoch: int
    rangefinder_epoch: int
    gps_epoch: int

    def filter_imu(self, sf, rate, mag):
        """Specific force, rate and field as the faulty IMU shows them."""

    def chip_nacked(self, chip: str) -> bool:
        """True while ``"accel"``, ``"gyro"`` or ``"mag"`` NACKs on the bus."""

    def battery_v(self, model_v: float) -> float:
        """The pack voltage the battery pin shows for the model's ``model_v``."""

    def rangefinder_dead(self) -> bool:
        """True while the range finder's pin reads 0 V."""

    def rangefinder_filtered(self) -> bool:
        """True while :meth:`filter_rangefinder_v` is more than its input unchanged."""

    def filter_rangefinder_v(self, volts: float, volts_per_m: float) -> float:
        """The range finder's output voltage as the faulty sensor shows it."""

    def gps_dead(self) -> bool:
        """True while the GPS module has no fix."""

    def gps_fix(self, fix: GpsFix | None) -> GpsFix | None:
        """The fix the firmware is given for the module's ``fix``."""

    def rc_fail_mode(self) -> int:
        """0 receiving, 1 no pulses, 2 neutral pulses with the failsafe throttle."""


class MemoryStorage:
    """``ParamStorage`` in memory (tests, throw-away runs)."""

    def __init__(self, blob: bytes | None = None) -> None:
        self.blob = blob
        self.saves = 0

    def load(self) -> bytes | None:
        """The stored blob, None when nothing was saved."""
        return self.blob

    def save(self, blob: bytes) -> None:
        """Keep ``blob`` (and count the save)."""
        self.blob = bytes(blob)
        self.saves += 1


class SimPwm:
    """PWM outputs: the last pulse written per channel."""

    def __init__(self, channels: int = 8) -> None:
        self.pulses_us: list[int] = [1000] * channels
        self.writes = 0

    def write_us(self, pulses_us: Sequence[int]) -> None:
        """Set the first ``len(pulses_us)`` channels."""
        self.pulses_us[:len(pulses_us)] = pulses_us
        self.writes += 1


class SimRc:
    """A transmitter + receiver: pulses set by scenarios/tests, a frame every 20 ms.

    ``present = False`` is a board with no receiver wired (a ground station flies
    alone): no frames, every channel reads 0, as AeroQuad's capture buffers.
    ``lost`` is a receiver that stopped (set by tests and scenarios); the fault
    state's SIM_RC_FAIL stops the frames or sends the neutral failsafe pulses.
    """

    FRAME_US = 20_000

    def __init__(self, clock: SimClock, faults: DeviceFaults) -> None:
        self._clock = clock
        self._faults = faults
        self.pulses_us: list[int] = list(DEFAULT_RC_US)
        self.lost = False
        self.present = True
        self._last_frame_us = 0

    def set(self, channel: int, pulse_us: int) -> None:
        """The transmitter's pulse of one channel (0-based), µs."""
        self.pulses_us[channel] = int(pulse_us)

    def update(self) -> None:
        """A new frame every 20 ms while a receiver is wired and receiving."""
        now = self._clock.now_us()
        # the frame time first: it fails on most calls (the other tests only read state)
        if now - self._last_frame_us >= self.FRAME_US and self.present and not self.lost \
                and self._faults.rc_fail_mode() != RC_FAIL_NO_PULSES:
            self._last_frame_us = now

    def channels_us(self) -> Sequence[int]:
        """The pulses the receiver outputs (0 without a receiver)."""
        if not self.present:
            return (0,) * len(self.pulses_us)
        return NEUTRAL_RC_US if self._faults.rc_fail_mode() == RC_FAIL_NEUTRAL else self.pulses_us

    def last_frame_us(self) -> int:
        """Sim µs of the last frame received."""
        return self._last_frame_us


class SimAnalog:
    """Analog pins: battery volts and amps, the MaxSonar's output voltage.

    The pins are sampled once per frame (:meth:`update`).  A sample is a pure function of
    the plant's state, the fault state's settings and the next range-finder deviate, so
    while the fault state passes the range finder's voltage through unchanged it is taken
    when first read (the plant does not move between a frame's :meth:`update` and the
    firmware's task table); a frame nobody read skips its deviate, so every sample is the
    one the per-frame sampling gives.  The range finder and the battery pins are taken at
    their own first reads (:attr:`split_pins`): the altitude row reads the range finder at
    50 Hz, the battery row its pins at 10 Hz.  With a range-finder bias, noise or stuck value
    configured every frame is sampled at once (the fault state's draws and held value
    stay in their order).
    """

    def __init__(self, plant: Plant, rng: np.random.Generator, rangefinder_noise_m: float,
                 rangefinder_max_m: float, faults: DeviceFaults) -> None:
        self._plant = plant
        self._rng = rng
        self._noise = rangefinder_noise_m
        self._max = rangefinder_max_m
        self._faults = faults
        self._volts = {PIN_BATTERY_V: 0.0, PIN_BATTERY_A: 0.0, PIN_RANGEFINDER: 0.0}
        # the range finder's deviates, drawn a block at a time: the same sequence as one
        # ``standard_normal()`` per frame (this generator serves nothing else)
        self._deviates: list[float] = []
        self._next_deviate = 0
        #: plant time of the frame whose sample is still to be taken (None: taken)
        self._pending_us: int | None = None
        self._pending_draws = False      # that sample draws a range-finder deviate
        self._skipped = 0                # deviates of unread frames not yet passed over
        self._thesis = plant.thesis      # the plant's variant, fixed when it was built
        #: the fault state's range-finder answers, re-asked when its rangefinder_epoch moves
        self._rf_epoch = -1
        self._rf_filtered = self._rf_dead = False
        #: True (default): each pin group sampled at its own first read -- the range finder at
        #: the altitude row's 50 Hz read, the battery's volts and amps at the battery row's
        #: 10 Hz reads -- instead of every pin at the first read of any; the values and the
        #: deviates are the same (a frame is a pure function of the plant, which does not move
        #: between update and the reads; tests/perf/test_dev10_analog.py)
        self.split_pins = True
        #: plant time of the frame whose battery pins are still to be sampled (None: taken)
        self._pending_batt_us: int | None = None

    def _standard_normal(self) -> float:
        i = self._next_deviate
        if i >= len(self._deviates):
            self._deviates = self._rng.standard_normal(NOISE_BLOCK).tolist()
            i = 0
        self._next_deviate = i + 1
        return self._deviates[i]

    def _skip_deviates(self) -> None:
        """Pass over the deviates of the frames nobody read, as drawing them one by one."""
        k, i, block = self._skipped, self._next_deviate, self._deviates
        self._skipped = 0
        while k > 0:
            if i >= len(block):
                block = self._deviates = self._rng.standard_normal(NOISE_BLOCK).tolist()
                i = 0
            step = min(k, len(block) - i)
            i += step
            k -= step
        self._next_deviate = i

    def update(self) -> None:
        """Sample the pins from the plant (once per frame; see the class notes)."""
        if self._pending_us is not None and self._pending_draws:
            self._skipped += 1               # the unread frame's deviate
        faults = self._faults
        if faults.rangefinder_epoch != self._rf_epoch:
            self._rf_epoch = faults.rangefinder_epoch
            self._rf_filtered = faults.rangefinder_filtered()
            self._rf_dead = faults.rangefinder_dead()
            # a pending sample draws a deviate unless the range finder is dead: fixed until
            # the epoch moves (the check above used the last frame's answer, as it must)
            self._pending_draws = not self._rf_dead
        if self._rf_filtered:
            self._pending_us = self._pending_batt_us = None
            self._sample()
            return
        self._pending_us = self._pending_batt_us = self._plant.time_us

    def _sample(self, filtered: bool = True) -> None:
        """The pins' values from the plant now, with the fault state's range-finder answers
        as :meth:`update` last read them (the fault state re-derives them only in its own
        update, before a plant advance, and moves ``rangefinder_epoch`` when they change).
        ``filtered=False`` (a sample taken at its first read): the filter passes the voltage
        through, so its call is left out."""
        self._sample_battery()
        self._sample_rangefinder(filtered)

    def _sample_battery(self) -> None:
        """The battery pins' values from the plant now (part of :meth:`_sample`)."""
        pl, volts = self._plant, self._volts
        # the plant's battery_v / battery_a read as Python floats (through the plant's
        # memoryviews: the values ``item`` gives)
        y = pl.y_mv
        v = y[_Y_VBAT]
        volts[PIN_BATTERY_V] = self._faults.battery_v(v if v > 0 else pl.battery_v)
        volts[PIN_BATTERY_A] = y[_Y_CURRENT]

    def _sample_rangefinder(self, filtered: bool = True) -> None:
        """The range finder's pin from the plant now, drawing this frame's deviate (part of
        :meth:`_sample`)."""
        pl, faults, volts = self._plant, self._faults, self._volts
        x = pl.x_mv
        # this sample's range-finder deviate: the one after those of the unread frames
        i = self._next_deviate + self._skipped
        if self._rf_dead:
            if self._skipped:
                self._skip_deviates()
            volts[PIN_RANGEFINDER] = 0.0
            return
        # the sonar looks along body z from the centre-of-mass plane; the quaternion's x, y
        # read as Python floats (q_ned_frd's tuple of numpy scalars cost 4 µs a frame here)
        if self._thesis:
            q = pl.q_ned_frd
            qx, qy = float(q[1]), float(q[2])
        else:
            qx, qy = x[_X_QX], x[_X_QY]
        cos_tilt = 1.0 - 2.0 * (qx * qx + qy * qy)
        # the clamps as max(lo, v) / min(hi, v) decide (v only when strictly beyond the bound,
        # so -0.0 and NaN give the bound as they do), without a builtin call each
        height = -x[_X_PD]
        height = height if height > 0.0 else 0.0
        dist = height / cos_tilt if cos_tilt > 0.2 else self._max
        block = self._deviates
        if i < len(block):                   # within the block drawn: skip and draw at once
            self._skipped = 0
            self._next_deviate = i + 1
            z = block[i]
        else:
            if self._skipped:
                self._skip_deviates()
            z = self._standard_normal()
        dist = dist + self._noise * z
        dist = dist if dist > 0.0 else 0.0
        top = self._max
        dist = dist if dist < top else top
        volts_rf = dist * SONAR_VOLTS_PER_M
        volts_rf = volts_rf if volts_rf > 1e-4 else 1e-4
        volts[PIN_RANGEFINDER] = (faults.filter_rangefinder_v(volts_rf, SONAR_VOLTS_PER_M)
                                  if filtered else volts_rf)

    def _take_pending(self) -> None:
        """Every pin group still pending sampled (the plant still at the frame they are due in)."""
        rf, batt = self._pending_us, self._pending_batt_us
        now = self._plant.time_us
        if (rf is not None and rf != now) or (batt is not None and batt != now):
            raise RuntimeError(_MOVED_PAST)
        self._pending_us = self._pending_batt_us = None
        if batt is not None:
            self._sample_battery()
        if rf is not None:
            self._sample_rangefinder(False)

    def read_volts(self, pin: int) -> float:
        """The last sample of ``pin`` (0 V for an unknown pin)."""
        if self.split_pins:
            if pin == PIN_RANGEFINDER:
                pending = self._pending_us
                if pending is not None:
                    if self._plant.time_us != pending:
                        raise RuntimeError(_MOVED_PAST)
                    self._pending_us = None
                    self._sample_rangefinder(False)
                return self._volts[PIN_RANGEFINDER]
            if pin == PIN_BATTERY_V or pin == PIN_BATTERY_A:
                pending = self._pending_batt_us
                if pending is not None:
                    if self._plant.time_us != pending:
                        raise RuntimeError(_MOVED_PAST)
                    self._pending_batt_us = None
                    self._sample_battery()
                return self._volts[pin]
        if self._pending_us is not None or self._pending_batt_us is not None:
            self._take_pending()              # the readable form: every pin at the first read
        return self._volts.get(pin, 0.0)

    @property
    def volts(self) -> dict[int, float]:
        """Every pin's last sample (a copy), volts by pin."""
        if self._pending_us is not None or self._pending_batt_us is not None:
            self._take_pending()
        return dict(self._volts)


class SimGps:
    """A 5 Hz GPS module from the plant's truth, about the configured home."""

    PERIOD_US = 200_000

    def __init__(self, plant: Plant, clock: SimClock, rng: np.random.Generator,
                 faults: DeviceFaults) -> None:
        self._plant = plant
        self._clock = clock
        self._rng = rng
        self._faults = faults
        h = plant.cfg.home
        self._lat0, self._lon0, self._alt0 = h.latitude_deg, h.longitude_deg, h.altitude_m
        #: metres east per radian of longitude at home
        self._east_m_per_rad = EARTH_RADIUS_M * math.cos(math.radians(self._lat0))
        self._fix: GpsFix | None = None
        self._next_us = 0

    def update(self) -> None:
        """A new fix every 200 ms (none while the fault state says the module is dead)."""
        now = self._clock.now_us()
        if self._faults.gps_dead():
            self._fix = None
            return
        if now < self._next_us:
            return
        self._next_us = now + self.PERIOD_US
        # the plant's position and velocity and the deviates as Python floats: the same
        # IEEE operations as on numpy scalars, without their cost (and the fix's altitude a
        # float like its other fields)
        x = self._plant.x_mv
        n, e, d = x[L.X_PN], x[L.X_PE], x[L.X_PD]
        z0, z1, z2 = self._rng.standard_normal(3).tolist()
        lat = self._lat0 + math.degrees((n + z0 * 0.3) / EARTH_RADIUS_M)
        lon = self._lon0 + math.degrees((e + z1 * 0.3) / self._east_m_per_rad)
        vel = (x[L.X_VN], x[L.X_VE], x[L.X_VD])
        self._fix = GpsFix(now, 3, lat, lon, self._alt0 - d + z2 * 0.5, vel, 10, 0.8, 1.2)

    def latest(self) -> GpsFix | None:
        """The fix the firmware reads, as the fault state lets it through."""
        return self._faults.gps_fix(self._fix)


class SimHal:
    """The whole HAL for one simulated vehicle (see ``firmware_model.hal.Hal``).

    Parameters
    ----------
    plant, clock, cfg
        The simulated vehicle, its clock and its configuration.
    rng : numpy.random.Generator
        Spawned into the IMU board's, the analog pins' and the GPS's streams.
    faults : DeviceFaults
        The simulation's fault state, asked by every device.
    storage : ParamStorage, optional
        Where parameters persist (default: in memory).
    """

    def __init__(self, plant: Plant, clock: SimClock, cfg: VehicleConfig,
                 rng: np.random.Generator, faults: DeviceFaults, storage=None) -> None:
        rng_imu, rng_analog, rng_gps = rng.spawn(3)
        self.clock = clock
        self.plant = plant
        self._faults = faults
        self.i2c = SimI2cBus()
        self.board = SparkfunImuBoard(self.i2c, cfg, rng_imu)
        self._chips = (("accel", self.board.accel), ("gyro", self.board.gyro),
                       ("mag", self.board.mag))
        self._nack_epoch = 0
        self.pwm = SimPwm()
        self.rc = SimRc(clock, faults)
        rf = cfg.sensors.rangefinder
        self.analog = SimAnalog(plant, rng_analog, rf.noise_m, rf.max_range_m, faults)
        self.gps = SimGps(plant, clock, rng_gps, faults)
        self.storage = storage if storage is not None else MemoryStorage()
        #: the first instant at which the receiver or the GPS has work in update_slow, valid
        #: while the fault state's gps_epoch stays at _gps_epoch (0: at once)
        self._slow_due_us = 0
        self._gps_epoch = -1

    def update_sensors(self) -> None:
        """Present the plant's truth to the IMU chips (every loop pass), through the
        fault state's filter; a chip the fault state calls dead NACKs on the bus."""
        faults = self._faults
        if faults.nack_epoch != self._nack_epoch:
            self.sync_nacks()
        sf, rate, mag = self.plant.imu_view()
        if faults.imu_active:
            sf, rate, mag = faults.filter_imu(sf, rate, mag)
        self.board.update(self.clock.now_us(), sf, rate, mag)

    def sync_nacks(self) -> None:
        """Make the bus NACK exactly the chips the fault state calls dead (when its
        ``nack_epoch`` moved; part of :meth:`update_sensors`, and of the runner's frame burst)."""
        faults = self._faults
        if faults.nack_epoch != self._nack_epoch:
            self._nack_epoch = faults.nack_epoch
            for name, chip in self._chips:
                self.i2c.set_nack(chip.address, faults.chip_nacked(name))

    def update_slow(self) -> None:
        """Receiver frame, analog pins and GPS (once per firmware frame).

        The receiver's and the GPS's ``update`` are called only on the frames where they
        can do something: a receiver frame due (every 20 ms), a fix due (every 200 ms) or
        the fault state calling the GPS dead (it then drops its fix); on every other frame
        both would return at their first test.  The earliest of those instants is kept
        (:meth:`_update_rc_gps` sets it), so such a frame asks one comparison and the fault
        state's ``gps_epoch`` (which moves when the GPS dies or comes back).  The runner's
        straight frame (``Simulation.step_frame``) writes this body out at the frame's end
        instant, the clock's (tests/perf/test_kern12_tail.py)."""
        now = self.clock.now_us()
        if now >= self._slow_due_us or self._faults.gps_epoch != self._gps_epoch:
            self._update_rc_gps(now)
        self.analog.update()

    def _update_rc_gps(self, now: int) -> None:
        """The receiver's and the GPS's update where due, then the next instant either is due:
        the receiver's next frame (now again while it takes none: lost, no pulses, not wired),
        the GPS's next fix (now again while the fault state calls it dead)."""
        rc, gps, faults = self.rc, self.gps, self._faults
        self._gps_epoch = faults.gps_epoch
        if now - rc._last_frame_us >= rc.FRAME_US:
            rc.update()
        dead = faults.gps_dead()
        if now >= gps._next_us or dead:
            gps.update()
        due = rc._last_frame_us + rc.FRAME_US
        gps_due = now if dead else gps._next_us
        self._slow_due_us = due if due < gps_due else gps_due
