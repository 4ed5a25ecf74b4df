"""The lockstep runner: plant + simulated HAL + firmware on one integer-µs clock.

One frame of the firmware (10 ms at AeroQuad's 100 Hz) is split into
``spins_per_frame`` main-loop passes; before each pass the plant advances to
that instant and the IMU chips are shown its truth, then the firmware
oversamples (``spin``).  At the frame boundary the slow devices update, the
firmware runs its task table (``tick``) and its PWM outputs go to the plant.
Whenever it applies, the frame burst (:mod:`fcsim.burst.frame`) computes the
simulated side of all the frame's passes in one compiled call; the bus then serves
the firmware's registered periodic reads of every pass (``PeriodicI2c`` in
:mod:`firmware_model.hal`) and the firmware takes them in one ``spin``, bit for bit
what the per-pass loop's reads return.  The per-pass loop is the reference and runs
on every other frame.  While a burst frame's stamp holds and its drivers' FIFOs take the
passes' sums, :meth:`Simulation.step_frame` checks the stamp and calls the burst kernel
itself (the straight frame: no fault-version question, no ``FrameBurst.run`` call).
Nothing here reads the wall clock: real-time pacing is an optional
``WallPacer``, and the same seed gives an identical recording.

Construction runs one way, as ArduCopter's: the parameter registry, the fault
state (:class:`fcsim.faults.SimFaults`, always built, configured from the
``SIM_*`` parameters the registry holds), the plant and the HAL devices that
ask it, then the firmware.  Whoever owns more per-frame work (the MAVLink
bridge of ``fcsim/sitl_app.py``) is built afterwards against
:attr:`Simulation.api` and appends its rows to the firmware's task table with
:meth:`Simulation.add_tasks`.
"""
from __future__ import annotations

import enum
import math
from typing import Callable, Iterable

import numpy as np

from fcsim.burst import kernel as _BK
from fcsim.burst.frame import SURE_FINITE, FrameBurst
from fcsim.burst.frame import compiled as frame_burst_compiled
from fcsim.clock import SimClock
from fcsim.config import VehicleConfig
from fcsim.fault_params import SIM_PARAM_NAMES, SIM_PARAMS
from fcsim.faults import SimFaults
from fcsim.firmware_jit import firmware_compiler
from fcsim.hal_sim import SimHal
from fcsim.plant.layout import Y_CRASHED as _Y_CRASHED
from fcsim.plant.vehicle import Plant
from fcsim.recorder import Recorder
from fcsim.scenario import GESTURE_HOLD_US, Scenario, Step
from fcsim.sensors.sim_epoch import SENSOR_EPOCH as _EPOCH
from fcsim.sensors.sim_epoch import EpochList, epoch_moving, epoch_moving_list
from firmware_model.firmware import Firmware
from firmware_model.messages import FlightMode
from firmware_model.param_defs import FIRMWARE_PARAMS
from firmware_model.params import ParamDef, ParamRegistry
from firmware_model.profiles import with_profile
from firmware_model.scheduler import Task


class SimOutcome(enum.Enum):
    """How a run ended (or that it still runs)."""

    RUNNING = "running"
    COMPLETE = "complete"
    CRASHED = "crashed"
    NAN = "nan"
    STOPPED = "stopped"        # a predicate asked to stop


_RUNNING, _NAN, _CRASHED = SimOutcome.RUNNING, SimOutcome.NAN, SimOutcome.CRASHED
#: :meth:`Simulation._straight`'s answers beside an outcome: the first frame was not a straight
#: one (nothing flown), and run's ``until`` said stop
_NOT_STRAIGHT, _STOPPED = object(), object()
#: the burst kernel's control slots the stamped frame reads and writes (module constants)
_C_PLANT_US, _C_START_US, _C_HEAD, _C_NOISE_OK, _C_STOP, _C_DONE, _STOP_NONE = (
    _BK.C_PLANT_US, _BK.C_START_US, _BK.C_HEAD, _BK.C_NOISE_OK, _BK.C_STOP, _BK.C_DONE, _BK.STOP_NONE)


class Simulation:
    """One vehicle in lockstep.

    Parameters
    ----------
    vehicle : VehicleConfig
    seed : int
        Root of every random stream (sensor noise per chip, GPS, range finder).
    loop_rate_hz : int
        Firmware base rate (100 = AeroQuad; 400 as later firmwares).
    spins_per_frame : int
        Main-loop passes (IMU oversamples) per frame.
    params : dict, optional
        Parameter overrides (name → value) applied after storage is loaded.
    storage : ParamStorage, optional
        Where parameters persist (default: in memory).
    extra_params : iterable of ParamDef
        Parameters owned outside the firmware (the simulator's SIM_* set).
    recorder : Recorder, optional
    profile : str
        Parameter profile (``firmware_model.profiles``: "fcsim", "aeroquad-3.2", ...)
        applied under ``params``; a ``PROFILE`` key in ``params`` chooses it too.
    """

    def __init__(self, vehicle: VehicleConfig, *, seed: int = 1, loop_rate_hz: int = 100,
                 spins_per_frame: int = 5, params: dict | None = None, storage=None,
                 extra_params: Iterable[ParamDef] = (),
                 recorder: Recorder | None = None, scenario: Scenario | None = None,
                 stopwatch=None, profile: str = "fcsim") -> None:
        self._physics_hooks: list[Callable[["Simulation"], None]] = EpochList()
        self._pwm_filters: list[Callable[[list[int]], list[int]]] = EpochList()
        self.vehicle = vehicle
        self.seed = seed
        self.clock = SimClock()
        extra = tuple(extra_params)
        if scenario is not None and any(s.fault for s in scenario.steps) and \
                not any(d.name in SIM_PARAM_NAMES for d in extra):
            extra += SIM_PARAMS              # a scenario's fault steps need the SIM_ set
        self._params = ParamRegistry(tuple(FIRMWARE_PARAMS) + extra)
        #: SIM_* fault and environment injection (fcsim/faults.py): the plant and every
        #: HAL device ask it; inert when the registry holds no SIM_ parameters
        self.faults = SimFaults(self.params, np.random.default_rng((seed, 0xFA17)))
        self.plant = Plant(vehicle, self.faults)
        ss = np.random.SeedSequence(seed)
        self.hal = SimHal(self.plant, self.clock, vehicle, np.random.default_rng(ss), self.faults,
                          storage)
        self.load_report = self.params.load(self.hal.storage) if self.hal.storage.load() else None
        #: the parameter profile flown (firmware_model.profiles)
        self.profile = (params or {}).get("PROFILE", profile)
        params = with_profile(profile, params)
        if params:
            self.params.apply_overrides(params, "overrides")
        self._stopwatch = stopwatch
        self.frame_us = 1_000_000 // loop_rate_hz
        if self.frame_us * loop_rate_hz != 1_000_000:
            raise ValueError(f"loop_rate_hz {loop_rate_hz} must divide 1 s in whole µs")
        self.spins_per_frame = max(1, int(spins_per_frame))
        #: rows other owners added to the firmware's table (re-added after a reboot)
        self._added_tasks: tuple[Task, ...] = ()
        self.firmware = Firmware(self.hal, self.params, loop_rate_hz, stopwatch=stopwatch,
                                 compile=firmware_compiler())
        #: the firmware's VehicleApi; the same object speaks for the new firmware after
        #: a reboot, so whoever holds it (the MAVLink bridge) keeps working
        self.api = self.firmware.api
        self.recorder = recorder
        self.scenario = scenario or Scenario.empty(math.inf)
        self._step_index = 0
        self._ramps: list[tuple[int, int, int, int, int]] = []  # channel, from, to, t0, t1
        self._gesture_end_us: int | None = None
        #: sim µs from which the scenario has work (see _apply_scenario); 0: at once
        self._scenario_due_us: float = 0
        #: registry version at which the fault state's update only notes its time (None: not quiet)
        self._faults_quiet_version: int | None = None
        self.outcome = SimOutcome.RUNNING
        self.frames = 0
        #: (sim time s, impact speed m/s) of the crash, None while intact
        self.crash: tuple[float, float] | None = None
        self.reboots = 0
        #: the frame burst (fcsim/burst/frame.py): the sim side of a frame's passes in
        #: one compiled call whenever it applies; None: always the per-pass loop
        self.burst = FrameBurst(self.spins_per_frame) if frame_burst_compiled() else None
        self.hal.update_slow()
        self.hal.update_sensors()
        self.firmware.boot()
        if recorder is not None:
            recorder.meta.update({"vehicle": vehicle.name, "seed": seed, "loop_rate_hz": loop_rate_hz})

    # The parts the frame burst's stamp rests on: setting one (or changing the hooks' or the
    # filters' lists in place, EpochList) moves the sensor epoch, so a stamped frame compares
    # one integer instead of each object (fcsim/sensors/sim_epoch.py).  The frame's own code
    # reads the underlying attributes.
    #: (the frame burst stamps a frame only for a simulation that says so)
    parts_move_epoch = True
    params = epoch_moving("_params", "The parameter registry (firmware and SIM_* parameters).")
    plant = epoch_moving("_plant", "The vehicle's plant (fcsim.plant.vehicle.Plant).")
    firmware = epoch_moving("_firmware", "The firmware flown (a new one after a reboot).")
    hal = epoch_moving("_hal", "The simulated HAL the firmware sees (fcsim.hal_sim.SimHal).")
    clock = epoch_moving("_clock", "The simulated clock (integer µs).")
    faults = epoch_moving("_faults", "The SIM_* fault and environment state (fcsim.faults.SimFaults).")
    recorder = epoch_moving("_recorder", "The flight recorder, or None.")
    physics_hooks = epoch_moving_list(
        "_physics_hooks", "Callables ``hook(sim)`` run before every plant advance (each loop pass), "
        "after the fault state's update: truth models outside the effect library, sweep faults "
        "(a list: appended to in place, or set).")
    pwm_filters = epoch_moving_list(
        "_pwm_filters", "Callables ``f(pulses_us) -> pulses_us`` between the PWM outputs and the "
        "ESCs (a list: appended to in place, or set).")

    def add_tasks(self, tasks: Iterable[Task]) -> None:
        """Append rows to the firmware's task table (ArduCopter's GCS tasks are rows of
        the same table).  They run from the next frame on and survive a reboot.

        Raises ``ValueError`` naming the task that clashes with the table.
        """
        tasks = tuple(tasks)
        self.firmware.scheduler.add_tasks(tasks)
        self._added_tasks += tasks

    # -- stepping ------------------------------------------------------------------------
    def step_frame(self) -> SimOutcome:
        """Advance one firmware frame."""
        burst = self.burst
        fast = None if burst is None else burst._fast
        if fast is not None and fast[0] is not None:
            out = self._straight(fast, None, None, None)
            if out is not _NOT_STRAIGHT:
                return out
        pl, clock, fw, hal = self._plant, self._clock, self._firmware, self._hal
        start = clock.now_us()
        if start >= self._scenario_due_us:       # a step, a ramp or a gesture's end is due
            self._apply_scenario()
        # the first pass's fault update, before either path; while the registry stays at the
        # version the fault state called quiet it would only note the time, and with more than
        # one pass and no physics hook not even that: the note is read only by an update that
        # steps turbulence, none can before the frame's later passes note or update their own
        # instants (the burst notes its last pass, the per-pass loop updates at each), and a
        # quiet version has no turbulence (only a registry change, between frames or by a hook,
        # could start it; a hook keeps the note)
        faults = self._faults
        if self._params.version == self._faults_quiet_version:
            if self.spins_per_frame == 1 or self._physics_hooks:
                faults.note_update(start)
        else:
            faults.update(start)
            self._faults_quiet_version = faults.quiet_version()
        ran = False if burst is None else burst.run(self, start)   # the sim side in one call
        if not ran:                              # the same passes one by one
            self._passes(start)
            if burst is not None:
                burst.frames_per_pass += 1
        return self._frame_tail(pl, fw, hal, ran)

    def _straight(self, fast, stop_us, until, pacer):
        """Straight frames from the clock's instant while the burst's stamp ``fast`` holds: one
        (``stop_us`` None: :meth:`step_frame`, which returns this frame's outcome), or, for
        :meth:`run`, frames back to back with run's per-frame questions (``until``, the
        pacer) until the clock reaches ``stop_us``, a frame does not end as a plain running one,
        ``until`` says stop or the stamp changes -- without run's call of step_frame, the stamp's
        unpacking and the clock's call at every frame.  Returns :data:`_NOT_STRAIGHT` when the
        first frame is not a straight one (nothing flown), None after plain running frames
        (their questions asked here), :data:`_STOPPED` when ``until`` said stop, else the
        outcome of the last frame flown (run asks its questions about it).

        The stamped frame written out (FrameBurst._stamp said "straight": FIFO frames, more
        than one pass, no PWM filter, no recorder, the registry the fault state reads): the
        burst's stamped check and kernel call (FrameBurst.run, where the same lines stand
        with their reasons), then the frame's tail -- no run call, no second look at the
        fault state's version (the stamp's quiet version is the one this frame's first
        update would skip at), no first-pass note (more than one pass, no hook: see below),
        the clock read directly (a SimClock: the burst's structural condition)
        """
        (own, owner, registry, version, e0, pl, fault_epoch, dg, da, kernel, kargs, clock, mag, note,
         note_off, tally, tick_keys, pd, hd, bd, ad, gd) = fast
        burst, frame_us, flown = self.burst, self.frame_us, False
        while True:
            start = clock._now_us
            # (``own``: the burst's instance dict -- a run shadowed there, a test's spy, is called)
            if not (start < self._scenario_due_us and registry.version == version and burst._noise_ok \
                    and "run" not in own \
                    and _EPOCH.value == e0 and self is owner and pl._fault_epoch == fault_epoch \
                    and dg.healthy and da.healthy \
                    and "advance" not in pd and "imu_view" not in pd and "update_sensors" not in hd \
                    and "update" not in bd and "sample" not in ad and "set_input" not in ad \
                    and "read_registers" not in ad and "sample" not in gd and "set_input" not in gd \
                    and "read_registers" not in gd and "update_slow" not in hd):
                return None if flown else _NOT_STRAIGHT
            flown = True
            ctl = burst._ctl_mv
            ctl[_C_PLANT_US], ctl[_C_START_US], ctl[_C_HEAD] = pl.time_us, start, pl._delay_head
            sure = kernel(*kargs)            # (the compiled entry point: FrameBurst._stamp)
            pl.time_us = ctl[_C_PLANT_US]
            pl._delay_head = ctl[_C_HEAD]
            burst._noise_ok = ctl[_C_NOISE_OK]
            stop = ctl[_C_STOP]
            end_us = start + frame_us
            if stop != _STOP_NONE:           # (a sample not quantised: the passes' tail)
                burst._fast = None
                faults = self._faults
                burst._pass_tail(self, start, end_us, ctl[_C_DONE], stop, version, registry,
                                 faults.plant_epoch, faults.nack_epoch)
                return self._frame_tail(pl, self._firmware, self._hal, True)
            clock._now_us = end_us
            due = mag._due_us
            if due is not None and due <= end_us:
                burst._mag_passes(mag, start)
            mag._t_us = end_us
            note(start + note_off)
            tally.frames += 1
            fw, hal = self._firmware, self._hal
            # SimHal.update_slow written out at the clock's instant (the stamp said the HAL's
            # class keeps SimHal's; one shadowed on the instance takes the general path above)
            if end_us >= hal._slow_due_us or hal._faults.gps_epoch != hal._gps_epoch:
                hal._update_rc_gps(end_us)
            hal.analog.update()
            fw.tick()
            if fw.reboot_requested:
                self.reboot()
                return self.outcome
            pl.set_pwm_channels(hal.pwm.pulses_us)
            self.frames += 1
            if (pl.y_mv[_Y_CRASHED] != 0.0) if sure and "tick" not in tick_keys \
                    else pl.crashed_or_not_finite():
                return self._bad_frame(pl, fw)
            out = self.outcome
            if stop_us is None or out is not _RUNNING:
                return out
            # (run's loop after a frame that returned RUNNING: its stop question and its pacer)
            if until is not None and until(self):
                return _STOPPED
            if pacer is not None:
                pacer.wait_until(self._clock.now_us())
            if clock._now_us >= stop_us or burst._fast is not fast or self.burst is not burst:
                return None

    def _frame_tail(self, pl, fw, hal, ran) -> SimOutcome:
        """After the frame's passes: the slow devices, the firmware's tick, a reboot, the PWM
        hand-off, the crash and NaN question and the recorder."""
        hal.update_slow()
        fw.tick()
        if fw.reboot_requested:
            self.reboot()
            return self.outcome
        pulses = hal.pwm.pulses_us
        filters = self._pwm_filters
        if filters:                              # (no loop set up for the usual empty list)
            for f in filters:
                pulses = f(list(pulses))
        pl.set_pwm_channels(pulses)
        # (asked before the recorder, which reads the plant and changes nothing it depends on)
        # (an engine burst frame that vouched for the state, no PWM filter run since: only the
        # crash flag, see SURE_FINITE)
        bad = pl.y_mv[_Y_CRASHED] != 0.0 if ran == SURE_FINITE and not filters \
            else pl.crashed_or_not_finite()
        self.frames += 1
        if self._recorder is not None:
            self._recorder.record(self)
        if not bad:
            return self.outcome
        return self._bad_frame(pl, fw)

    def _bad_frame(self, pl, fw) -> SimOutcome:
        """A frame that ended crashed or with a state not finite: the outcome (and the
        firmware told of a first crash)."""
        if pl.crashed:
            if self.crash is None:
                # the simulation's crash detector: tell the firmware (STATUSTEXT, EMERGENCY,
                # motors off until a reboot), as ArduPilot's crash check would
                self.crash = (self.time_s, pl.last_impact_m_s)
                fw.crash_detected(*self.crash)
            self.outcome = SimOutcome.CRASHED
        elif not pl.state_finite():
            self.outcome = SimOutcome.NAN
        return self.outcome

    def _passes(self, start: int) -> None:
        """The frame's main-loop passes one by one (the reference path; the first pass's fault
        update is done): advance the plant to the pass's instant, show the chips its truth,
        let the firmware oversample."""
        pl, clock, fw, hal = self._plant, self._clock, self._firmware, self._hal
        for k in range(1, self.spins_per_frame + 1):
            target = start + self.frame_us * k // self.spins_per_frame
            n = (target - pl.time_us + pl.dt_us - 1) // pl.dt_us
            if k > 1:
                self._faults.update(clock.now_us())
            for hook in self._physics_hooks:
                hook(self)
            if n > 0:
                pl.advance(n)
            clock.advance(target - clock.now_us())
            hal.update_sensors()
            fw.spin()

    def reboot(self) -> None:
        """MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN: a new firmware on the same HAL and parameters,
        the vehicle put back at rest at home; the mission and the MAVLink link survive."""
        old = self.firmware
        now = self.clock.now_us()
        self.plant.reset()
        self.plant.time_us = now
        self.crash = None
        self.outcome = SimOutcome.RUNNING
        self.firmware = Firmware(self.hal, self.params, old.loop_rate_hz,
                                 stopwatch=self._stopwatch, api=self.api, compile=old.compile)
        self.firmware.scheduler.add_tasks(self._added_tasks)
        self.firmware.navigator.set_items(old.navigator.items)
        self.firmware.commander.texts.extend(old.commander.texts)   # not yet sent ("Rebooting")
        self.reboots += 1
        self.hal.update_slow()
        self.hal.update_sensors()
        self.firmware.boot()

    def run(self, duration_s: float | None = None, until: Callable[["Simulation"], bool] | None = None,
            pacer=None, stop_on_crash: bool = True) -> SimOutcome:
        """Run for ``duration_s`` of sim time (default: the scenario's), or until ``until``."""
        dur = self.scenario.duration_s if duration_s is None else duration_s
        end_us = self.clock.now_us() + int(round(dur * 1e6)) if math.isfinite(dur) else None
        self.outcome = SimOutcome.RUNNING
        clock, step = self._clock, self.step_frame
        # straight frames are flown back to back by _straight (run's questions asked there) while
        # step_frame is Simulation's own (a spy set on the instance or the class sees every frame)
        straight = type(self).step_frame is _STEP_FRAME and "step_frame" not in vars(self)
        stop_us = math.inf if end_us is None else end_us
        while end_us is None or clock.now_us() < end_us:
            burst = self.burst
            fast = None if burst is None or not straight else burst._fast
            if fast is not None and fast[0] is not None:
                out = self._straight(fast, stop_us, until, pacer)
                if out is None:              # plain running frames, their questions asked
                    continue
                if out is _STOPPED:
                    self.outcome = SimOutcome.STOPPED
                    return self.outcome
                if out is _NOT_STRAIGHT:
                    out = step()
            else:
                out = step()
            if out is _RUNNING:
                pass
            elif out is _NAN or (out is _CRASHED and stop_on_crash):
                return out
            if until is not None and until(self):
                self.outcome = SimOutcome.STOPPED
                return self.outcome
            if pacer is not None:
                pacer.wait_until(self.clock.now_us())
        self.outcome = SimOutcome.COMPLETE if not self.plant.crashed else SimOutcome.CRASHED
        return self.outcome

    def run_until(self, predicate: Callable[["Simulation"], bool], timeout_s: float) -> bool:
        """Run until ``predicate`` holds; False if ``timeout_s`` of sim time passed first."""
        out = self.run(timeout_s, until=predicate)
        return out is SimOutcome.STOPPED

    @property
    def time_s(self) -> float:
        """Sim time, s."""
        return self.clock.now_us() * 1e-6

    # -- pilot inputs ---------------------------------------------------------------------
    def set_rc(self, **channels_us: int) -> None:
        """Set receiver pulses by name (roll, pitch, yaw, throttle, mode, aux1..aux3)."""
        from fcsim.scenario import CHANNELS
        for name, v in channels_us.items():
            self.hal.rc.set(CHANNELS[name], v)

    def _apply_scenario(self) -> None:
        """The scenario's steps that are due, the ramps under way and a gesture's release.

        Afterwards ``_scenario_due_us`` is the next instant at which any of them has work
        (the next step's time, the gesture's end, now while a ramp runs): the frame calls
        this only from then on (a call before it would change nothing)."""
        now = self.clock.now_us()
        steps = self.scenario.steps
        while self._step_index < len(steps) and steps[self._step_index].t_us <= now:
            self._apply_step(steps[self._step_index], now)
            self._step_index += 1
        rc = self.hal.rc
        if self._gesture_end_us is not None and now >= self._gesture_end_us:
            rc.set(2, 1500)
            self._gesture_end_us = None
        keep = []
        for ch, a, b, t0, t1 in self._ramps:
            f = min(1.0, (now - t0) / (t1 - t0))
            rc.set(ch, round(a + (b - a) * f))
            if f < 1.0:
                keep.append((ch, a, b, t0, t1))
        self._ramps = keep
        due = steps[self._step_index].t_us if self._step_index < len(steps) else math.inf
        if self._gesture_end_us is not None:
            due = min(due, self._gesture_end_us)
        self._scenario_due_us = now if keep else due

    def _apply_step(self, s: Step, now: int) -> None:
        rc = self.hal.rc
        for ch, v in s.rc:
            if s.ramp_us > 0:
                self._ramps.append((ch, rc.pulses_us[ch], v, now, now + s.ramp_us))
            else:
                rc.set(ch, v)
        if s.gesture is not None:
            rc.set(3, 1000)
            rc.set(2, 2000 if s.gesture == "arm" else 1000)
            self._gesture_end_us = now + GESTURE_HOLD_US
        if s.rc_lost is not None:
            rc.lost = s.rc_lost
        for name, value in s.fault:          # validated against SIM_PARAMS when loaded
            self.params.set(name, value)
        if s.command is not None:
            api = self.api
            if s.command == "arm":
                api.arm()
            elif s.command == "force_arm":
                api.arm(force=True)
            elif s.command == "disarm":
                api.disarm(force=True)
            elif s.command == "mode":
                api.set_mode(FlightMode[str(s.value)])
            elif s.command == "takeoff":
                api.takeoff(float(s.value) if s.value is not None else float("nan"))
            elif s.command == "land":
                api.land()


#: the class's own step_frame (run flies straight frames itself only while it is the one called)
_STEP_FRAME = Simulation.step_frame
