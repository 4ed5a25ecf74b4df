"""``FrameBurst``: the simulated side of a whole frame's main-loop passes in one compiled call.

The runner's per-pass loop (``Simulation.step_frame``) does, before each of the frame's
``spins_per_frame`` firmware passes: the fault state's update, the plant's advance to the
pass's instant, its IMU view and the three chips' ``sample``.  The PWM pulses change only at
the frame's end, so as long as nothing outside the plant and the chips takes part (no physics
hook, no IMU fault filtering the truth, no turbulence stepping the wind per pass, the fast
chip paths and the compiled plant) the simulated half of every pass is known at the frame's
start.  :func:`fcsim.burst.kernel.frame_burst` computes it in one call: the plant
advanced pass by pass and, per pass, the accelerometer's and the gyro's new-sample flag and
data-register bytes.  Then, per pass, as before: the fault state's update (skipped, its
instant noted, while ``SimFaults.quiet_version`` says it has nothing else to do), the clock, the
bytes laid into the chips' register files (data-ready bit set as ``sample`` sets it) and
``fw.spin()`` (the IMU module's spin, called directly) -- the firmware reads the bus between
passes exactly as on the per-pass path, through its drivers, ``SimI2cBus.read`` and the chips'
register bytes (tests/perf/test_spin_paths.py).  The magnetometer measures itself from
the pass's view the burst hands back (its conversion and data lock follow the bus).

Between burst frames the kernel's arrays hold the chips' low-pass, timing and noise-cursor
state; each chip's ``held_by`` names the burst, and the chip's own code (``sample``,
``set_input``, ``write_registers``) has the state written back into the chip object first, so
the per-pass path can take over on any frame (it does whenever the burst does not apply).  The
state is read into the arrays again only when the chip changed since (a register write, a
per-pass frame, a new noise sigma).  Flights are bit-identical on both paths
(tests/perf/test_frame_burst.py).

When the firmware's IMU bursts are registered with the bus as periodic reads
(``firmware_model.hal.PeriodicI2c``) and nothing can run between the passes (no fault update
with work to do), the kernel also lays the registers as the frame's last pass leaves them and
hands back each pass's register bytes, with the totals of each chip's three data words over
the passes; the bus serves every pass's read from them (``SimI2cBus.serve_periodic``:
transactions, NACKs, data-ready clears) and hands each driver its result as served
(``PeriodicRead.deliver``, the driver's ``add_passes``: the totals when it declared its words'
format, else the bytes); the firmware's one ``spin`` then has nothing left to read
(tests/perf/test_pass_batch.py).

An engine frame stamps what it found true (:meth:`FrameBurst._stamp`); while the stamp holds
(one expression: the registry still at the version the fault state was quiet at, the sensor
side's epoch ``fcsim.sensors.sim_epoch.SENSOR_EPOCH`` (which a chip's new noise sigma also
moves, and ``Simulation`` when one of its parts is set or its hooks or PWM filters change), the
same simulation, the held chips, no shadowing attribute) the next frame goes straight to the
kernel and the bus's serve, without :meth:`FrameBurst.applies` and the engine plan
(tests/perf/test_pass_batch.py and test_guard11_stamp.py move each input once and check the
frame asks again).  On FIFO frames with more than one pass, no PWM filter and no recorder the
runner itself checks the stamp and calls the kernel (``Simulation.step_frame``'s straight frame,
tests/perf/test_guard11_straight.py).

On a stamped frame whose drivers adopted their bursts' FIFO slots (``SimPeriodicRead.fifo``,
``fifo_axes``: the drivers' sums and counts live in the bus's FIFO block, as a chip FIFO's
accumulator mapped for the driver) the kernel itself adds the passes' word totals and count
there and clears the data-ready flags as the frame's last read would; the frame counts itself in
one tally the bus folds into its transaction counters when they are read
(``SimI2cBus.count_frames``): no serve, delivery or ``spin`` in Python
(tests/perf/test_fifo9_fifo.py).  A noise block about to run out is extended by its next block
before the frame (:func:`_extend_noise`), so a refill does not fly the passes one by one.
"""
from __future__ import annotations

import numpy as np

from fcsim.burst import kernel as BK
from fcsim.clock import SimClock
from fcsim.hal_sim import SimHal
from fcsim.sensors.chip_signal import GaussianBlock
from fcsim.sensors.adxl345 import (DATA_READY_BIT, MEASURE_BIT, REG_DATAX0, REG_INT_SOURCE,
                                   REG_POWER_CTL, Adxl345Chip)
from fcsim.sensors.hmc5883l import Hmc5883lChip
from fcsim.sensors.i2c_bus import FrameTally, SimI2cBus
from fcsim.sensors.imu_board import SparkfunImuBoard
from fcsim.sensors.sim_epoch import SENSOR_EPOCH as _EPOCH
from fcsim.sensors.itg3200 import (RAW_DATA_RDY_BIT, REG_GYRO_XOUT_H, REG_INT_STATUS,
                                   REG_PWR_MGM, SLEEP_BIT, Itg3200Chip, LSB_PER_RAD_S)
from firmware_model.firmware import Firmware

_A0, _G0, _COLS = REG_DATAX0, REG_GYRO_XOUT_H, BK.OUT_COLS
#: the kernel's row and column indices the per-frame code uses (module constants: no lookup)
_C_DONE, _C_HEAD, _C_LAY, _C_NOISE_OK, _C_PLANT_US, _C_START_US, _C_STOP, _STOP_NONE = (
    BK.C_DONE, BK.C_HEAD, BK.C_LAY, BK.C_NOISE_OK, BK.C_PLANT_US, BK.C_START_US, BK.C_STOP,
    BK.STOP_NONE)
_C_SUM_A, _C_SUM_G = BK.C_SUM_A, BK.C_SUM_G
_C_FIFO_A, _C_FIFO_G, _C_CLEAR_A, _C_CLEAR_G = BK.C_FIFO_A, BK.C_FIFO_G, BK.C_CLEAR_A, BK.C_CLEAR_G
_F_ALPHA, _F_SIGMA, _F_Y0, _F_Y1, _F_Y2 = BK.F_ALPHA, BK.F_SIGMA, BK.F_Y0, BK.F_Y1, BK.F_Y2
_I_LPF_DT_US, _I_LPF_T_SET, _I_LPF_T_US, _I_NEXT_SET, _I_NEXT_US, _I_NOISE_I = (
    BK.I_LPF_DT_US, BK.I_LPF_T_SET, BK.I_LPF_T_US, BK.I_NEXT_SET, BK.I_NEXT_US, BK.I_NOISE_I)
#: methods a test or a benchmark may shadow on an instance; the burst then stands aside:
#: per object of (plant, HAL, board, accel, gyro), the names (the stamped check in
#: :meth:`FrameBurst.run` spells them out; tests/perf/test_guard11_stamp.py shadows each)
_PLANT_METHODS = ("advance", "imu_view")
_CHIP_METHODS = ("sample", "set_input", "read_registers")
_SHADOWABLE = (_PLANT_METHODS, ("update_sensors",), ("update",), _CHIP_METHODS, _CHIP_METHODS)


#: :meth:`FrameBurst.run`'s answer for an engine frame (stamped or stamping) whose kernel vouched for the plant's state
#: (``frame_burst`` answered 1: every element below ``STATE_SURE_BELOW`` in magnitude after the last
#: pass) and whose firmware tick is ``Firmware.tick`` (no instance or subclass shadow): the state
#: then stays what the kernel left until the runner's question, since between the two only the
#: firmware's tick and the sim's slow devices run and neither writes the plant's state (the
#: firmware sees only the HAL; the bridge's tasks speak to the firmware's API; a reboot, which
#: resets the state, skips the question) -- so ``Plant.state_finite()`` is True and the runner
#: asks only the crash flag.  Code that writes the state mid-frame is a physics hook, which keeps
#: the frame off the burst (tests/perf/test_tail10_finite.py)
SURE_FINITE = 2


def _extend_noise(g, draws: int) -> bool:
    """A chip's noise block about to run out: its usable rest (the whole triples
    ``GaussianBlock.next3`` would still hand out) followed by the next block drawn now from the
    chip's own generator, the cursor at 0 -- the same deviates in the same order as a refill
    when the rest runs out (the generator serves only this block: drawn earlier, it draws the
    same numbers).  True when ``draws`` deviates now fit."""
    if type(g) is not GaussianBlock:
        return False
    buf, i = g._buf, g._i
    rest = (len(buf) - i) // 3 * 3
    g._buf = buf[i:i + rest] + g._rng.standard_normal(g._block).tolist()
    g._i = 0
    return draws <= len(g._buf)


def compiled() -> bool:
    """True when the burst kernel is numba-compiled (the plant's kernels are selected)."""
    return BK.frame_burst is not getattr(BK.frame_burst, "py_func", None)


#: ``frame_burst``'s arguments as the plant and :class:`FrameBurst` allocate them: (name, dtype,
#: ndim), each a writable, aligned, C-contiguous array in native byte order
KERNEL_ARGS = (("b", "float64", 1), ("delay", "float64", 2), ("ist", "int64", 2), ("fst", "float64", 2),
               ("noise", "float64", 1), ("out", "uint8", 2), ("aregs", "uint8", 1), ("gregs", "uint8", 1),
               ("held", "uint8", 2), ("fifo", "int64", 1))


def kernel_entry(kargs: tuple):
    """The callable a stamped frame calls ``frame_burst`` through, for the arrays ``kargs``: the
    compiled overload's entry point for their one signature (numba's ``Dispatcher.compile``, as
    ``fcsim.firmware_jit.njit_law`` does for the firmware's laws), which skips the dispatcher's
    type resolution of ten arguments at every call -- the same machine code the dispatcher
    runs for them (the stamping frame's dispatcher call has compiled or loaded it), so the same
    results.  The entry point converts nothing and checks nothing (an array of another dtype
    or layout would be read as raw memory), so every array is checked here, once per stamp,
    against :data:`KERNEL_ARGS`: anything else is refused with a ``TypeError`` naming the
    argument.  The Python kernel (``FCSIM_JIT=0``) is returned as it is."""
    fn = BK.frame_burst
    if len(kargs) != len(KERNEL_ARGS):
        raise TypeError(f"frame burst: the kernel takes {len(KERNEL_ARGS)} arrays, got {len(kargs)}")
    for a, (name, dtype, ndim) in zip(kargs, KERNEL_ARGS):
        if type(a) is not np.ndarray or a.dtype != np.dtype(dtype) or not a.dtype.isnative \
                or a.ndim != ndim or not a.flags.c_contiguous or not a.flags.writeable \
                or not a.flags.aligned:
            got = (f"{a.ndim}-d {a.dtype} array (C-contiguous {a.flags.c_contiguous}, writable "
                   f"{a.flags.writeable}, aligned {a.flags.aligned})") if isinstance(a, np.ndarray) \
                else type(a).__name__
            raise TypeError(f"frame burst: kernel argument {name!r} must be a writable, aligned, "
                            f"C-contiguous {ndim}-d {dtype} array, got a {got}")
    if not compiled():
        return fn
    from numba import types
    return fn.compile(tuple(types.Array(getattr(types, dtype), ndim, "C")
                            for _, dtype, ndim in KERNEL_ARGS))


class FrameBurst:
    """The burst path of one simulation's frames (built by ``Simulation``; see the module doc)."""

    def __init__(self, spins_per_frame: int) -> None:
        self.passes = int(spins_per_frame)
        self._ist = np.zeros((3, BK.IST_WIDTH), dtype=np.int64)
        self._fst = np.zeros((BK.MAG_ROW + self.passes, BK.F_LEN))
        self._ctl = self._ist[BK.CTL_ROW]
        self._ctl[_C_FIFO_A:_C_CLEAR_G + 1] = -1     # (no FIFO: see _stamp)
        #: the bus's FIFO block the kernel's ``fifo`` argument views, and the view (a
        #: placeholder before the first stamp: the kernel touches it only at FIFO offsets)
        self._fifo_bus = None
        self._fifo = np.zeros(BK.C_LEN, dtype=np.int64)
        #: the same slots through the buffer protocol (``_ist`` is never reallocated): an item
        #: set and ``tolist`` there cost less than numpy's scalar path (the stamped frames)
        self._ctl_mv = memoryview(self._ctl)
        self._out = np.zeros((self.passes, BK.OUT_COLS), dtype=np.uint8)
        self._held_bytes = np.zeros((2, 6 * self.passes), dtype=np.uint8)
        self._noise_lists: list = [None, None]
        self._noise_arrays = [np.zeros(0), np.zeros(0)]
        self._noise = np.zeros(0)          # both blocks end to end (the kernel's argument)
        #: per chip, what the arrays were last synchronised with: (the chip's register-write
        #: count, the low-pass time object written back, the noise sigma); None: reload.  A
        #: register write or a per-pass frame (which sets a new time object) means a reload
        self._synced: list = [None, None]
        self._bound = None
        self._regs: tuple = (None, None)     # the chips' register bytearrays and their views
        self._engine = self._engine_key = None
        self._checks: tuple = ()
        self._compiled = compiled()
        #: frames flown on the per-pass path (since construction); :attr:`frames_burst` and
        #: :attr:`frames_engine` count the others
        self.frames_per_pass = 0
        self._frames_burst = self._frames_engine = 0   # (without the stamped frames)
        self._frames_stamped = 0             # stamped frames: burst and engine frames both
        #: the stamped frames served into the drivers' FIFOs (the bus reads this tally, see
        #: _fifo_plan), and the bus that reads it
        self._tally = FrameTally()
        self._tally_bus = None
        self._engine_on = True
        #: the chips whose signal state the kernel's arrays hold since the last burst frame
        #: (their ``held_by`` is :meth:`_release`), or None: the chip objects hold it
        self._held: tuple | None = None
        self._release_cb = self._release
        self._noise_ok = False               # the held chips' noise blocks last another frame
        self._quiet = None                   # this frame's SimFaults.quiet_version (applies)
        #: what the last engine frame found true, for :meth:`run`'s fast check (see
        #: :meth:`_stamp`), or None: the next frame asks :meth:`applies`
        self._fast: tuple | None = None

    @property
    def frames_burst(self) -> int:
        """Frames flown on the burst path (since construction)."""
        return self._frames_burst + self._frames_stamped + self._tally.frames

    @property
    def frames_engine(self) -> int:
        """Of the burst frames, those whose passes' reads the bus engine served."""
        return self._frames_engine + self._frames_stamped + self._tally.frames

    @property
    def engine(self) -> bool:
        """False: the firmware's passes always read the bus themselves (the burst's per-pass loop)."""
        return self._engine_on

    @engine.setter
    def engine(self, on: bool) -> None:
        self._engine_on = on
        self._fast = None

    # -- when it applies ----------------------------------------------------------------
    def _bind(self, sim) -> None:
        """The structural conditions and per-simulation constants (kept until the plant, HAL,
        board or firmware object changes: a reboot builds a new firmware)."""
        self._release()
        self._fast = None
        pl, hal = sim.plant, sim.hal
        board = hal.board
        self._bound = (pl, hal, board, sim.firmware, sim.clock)
        self._synced = [None, None]
        # the clock is a SimClock: the passes store its instant directly (forward only)
        self._structural = self._compiled and type(board) is SparkfunImuBoard and not pl.thesis and \
            type(board.accel) is Adxl345Chip and type(board.gyro) is Itg3200Chip and \
            type(board.mag) is Hmc5883lChip and type(sim.clock) is SimClock
        # instance attributes that would shadow a method (a reference view, a truth hook)
        # (per object: its live attribute names and the method names they must not hold)
        self._shadow_dicts = tuple(vars(obj) for obj in (pl, hal, board, board.accel, board.gyro))
        self._shadows = tuple((d.keys(), frozenset(names)) for d, names in zip(self._shadow_dicts,
                                                                               _SHADOWABLE))
        frame_us, passes = sim.frame_us, self.passes
        offsets = [frame_us * k // passes for k in range(passes + 1)]
        self._offsets = offsets[1:]
        self._steps = [b - a for a, b in zip(offsets, offsets[1:])]
        ctl = self._ctl
        ctl[BK.C_DT_US], ctl[BK.C_FRAME_US], ctl[BK.C_PASSES] = pl.dt_us, frame_us, passes
        self._load_mounts(board)
        self._draws = 3 * passes
        # Firmware.spin is the IMU module's spin: called directly (one call less per pass)
        # unless a subclass or an instance attribute replaced it
        fw = sim.firmware
        self._spin_is_imu = type(fw).spin is Firmware.spin and "spin" not in vars(fw)
        self._engine_key = None
        self._split = 6 * passes             # the accel's bytes of all passes, then the gyro's
        self._pass_us = offsets[1:]          # each pass's instant after the frame start
        self._frame_us = offsets[-1]

    def _engine_plan(self, bus, board):
        """The bus engine's part of a frame (the firmware's periodic bursts served here instead
        of read by ``spin`` at each pass), or None when the passes must read: (the gyro's and
        the accel's handles, and how the bus serves each: :meth:`SimI2cBus.periodic_slice`).
        Kept while the bus's registration and reader versions stay and both are served."""
        key = (bus.periodic_version, bus.readers_version)
        if key == self._engine_key:
            return self._engine
        plan = None
        hs = bus.periodic_reads()
        if self._spin_is_imu and len(hs) == 2 and type(bus) is SimI2cBus:
            hg, ha = hs
            gyro, accel = board.gyro, board.accel
            if (hg.address, hg.register, hg.count) == (gyro.address, _G0, 6) and \
                    (ha.address, ha.register, ha.count) == (accel.address, _A0, 6):
                sg, sa = bus.periodic_slice(hg), bus.periodic_slice(ha)
                if sg is not False and sa is not False and \
                        (sg is None or sg[0] is gyro._regs) and (sa is None or sa[0] is accel._regs):
                    plan = (hg, ha, sg, sa)
        self._engine = plan
        # (a burst not yet read once is not a slice yet: asked again next frame)
        self._engine_key = key if plan is not None else None
        return plan

    def applies(self, sim) -> bool:
        """Whether this frame may run on the burst (asked after the frame's first fault update)."""
        hal = sim.hal
        board = hal.board
        bound = self._bound
        if bound is None or bound[0] is not sim.plant or bound[1] is not hal or bound[2] is not board \
                or bound[3] is not sim.firmware or bound[4] is not sim.clock:
            self._bind(sim)
        if not self._structural:
            return False
        faults = sim.faults
        # (turbulence or a gust left to clear means no quiet version: asked once, kept for run)
        quiet = self._quiet = faults.quiet_version()
        if sim.physics_hooks or faults.imu_active or (quiet is None and faults.turbulent) \
                or board._reference:
            return False
        for keys, names in self._shadows:
            if not keys.isdisjoint(names):
                return False
        # a noise block that would run out inside the frame is extended by its next block first
        # (_extend_noise); one that still would not last falls on the per-pass path
        accel, gyro = board.accel, board.gyro
        held = self._held
        if held is not None:                 # the kernel said whether the held cursors have room
            if self._noise_ok and held[0] is accel and held[1] is gyro \
                    and self._synced[0][2] == accel.noise_m_s2 and self._synced[1][2] == gyro.noise_rad_s:
                return True
            self._release()
        draws = self._draws
        g = accel._noise
        if accel.noise_m_s2 > 0.0 and g._i + draws > len(g._buf):
            self._synced[0] = None           # (the kernel's arrays reload the new block)
            if not _extend_noise(g, draws):
                return False
        g = gyro._noise
        if gyro.noise_rad_s > 0.0 and g._i + draws > len(g._buf):
            self._synced[1] = None
            return _extend_noise(g, draws)
        return True

    # -- one frame --------------------------------------------------------------------------
    def run(self, sim, start_us: int) -> bool | int:
        """The frame's passes from ``start_us`` (its first fault update done) when the burst
        :meth:`applies`; False (nothing done) when it does not; :data:`SURE_FINITE` when an
        engine frame's kernel found the plant's state surely finite after its last pass and
        the firmware's tick is Firmware's own, else True."""
        fast = self._fast
        if fast is not None:
            (_, owner, registry, version, e0, pl, fault_epoch, dg, da, kernel, kargs, clock, mag, note,
             note_off, tally, tick_keys, pd, hd, bd, ad, gd) = fast
            # everything applies() and the engine plan depend on, as the engine frame that stamped
            # it found it: the registry at the version the fault state was quiet at (so no IMU
            # fault, turbulence, NACK or plant-fault change since), the sensor side's epoch (the
            # bus's registrations and answers, the bursts' activity, the board's reference mode,
            # the simulation's parts and its hooks: Simulation's properties), the held chips (a
            # chip's own code releases them, which drops the stamp; a new noise sigma moves the
            # epoch), the same simulation, healthy drivers and no shadowing attribute (the names
            # of _PLANT_METHODS, the HAL's and the board's, _CHIP_METHODS, written out: a
            # membership test in each instance dict costs a third of a keys view's isdisjoint call)
            if registry.version == version and self._noise_ok and _EPOCH.value == e0 and sim is owner \
                    and pl._fault_epoch == fault_epoch and dg.healthy and da.healthy \
                    and "advance" not in pd and "imu_view" not in pd and "update_sensors" not in hd \
                    and "update" not in bd and "sample" not in ad and "set_input" not in ad \
                    and "read_registers" not in ad and "sample" not in gd and "set_input" not in gd \
                    and "read_registers" not in gd:
                ctl = self._ctl_mv
                ctl[_C_PLANT_US], ctl[_C_START_US], ctl[_C_HEAD] = pl.time_us, start_us, pl._delay_head
                sure = kernel(*kargs)        # (kernel_entry's; C_LAY still set by the stamping frame)
                # (four item reads through the memoryview cost less than a tolist of the row)
                pl.time_us = ctl[_C_PLANT_US]
                pl._delay_head = ctl[_C_HEAD]
                self._noise_ok = ctl[_C_NOISE_OK]
                end_us = start_us + self._frame_us
                stop = ctl[_C_STOP]
                if stop != _STOP_NONE:
                    self._fast = None
                    faults = sim.faults
                    return self._pass_tail(sim, start_us, end_us, ctl[_C_DONE], stop, version, registry,
                                           faults.plant_epoch, faults.nack_epoch)
                clock._now_us = end_us       # SimClock.advance over the passes (forward only)
                due = mag._due_us
                if due is not None and due <= end_us:
                    self._mag_passes(mag, start_us)
                mag._t_us = end_us
                if note is not None:         # the last pass's fault update, which would only note it
                    note(start_us + note_off)
                if tally.__class__ is FrameTally:    # the kernel served both bursts into the drivers'
                    tally.frames += 1        # FIFOs (the bus folds the frame's transactions in when read)
                    return SURE_FINITE if sure and "tick" not in tick_keys else True
                serve, hg, ha, fw = tally    # (no FIFO: the bus's bound serve and the drivers' add)
                held = self._held_bytes.tobytes()
                k = self._split
                # (the kernel totalled each chip's words in its byte order: the drivers' formats)
                serve(held[k:], held[:k], ctl[_C_SUM_G:_C_SUM_G + 3].tolist() if hg.words == ">hhh" else None,
                      ctl[_C_SUM_A:_C_SUM_A + 3].tolist() if ha.words == "<hhh" else None)
                fw.imu.spin()                # (the firmware's spin is its IMU's: _spin_is_imu)
                self._frames_stamped += 1
                return SURE_FINITE if sure and "tick" not in tick_keys else True
            self._fast = None
        if not self.applies(sim):
            return False
        pl, fw, hal, faults = sim.plant, sim.firmware, sim.hal, sim.faults
        board = hal.board
        accel, gyro, mag = board.accel, board.gyro, board.mag
        if faults.nack_epoch != hal._nack_epoch:
            hal.sync_nacks()
        end_us = start_us + self._offsets[-1]
        if end_us > pl.time_us and faults.plant_epoch != pl._fault_epoch:
            pl._apply_faults(faults)         # as the frame's first plant advance does
        plant_epoch, nack_epoch = faults.plant_epoch, faults.nack_epoch
        engine = self._engine_plan(hal.i2c, board) if self.engine else None
        if engine is not None and not (engine[0].active and engine[1].active):
            engine = None
        ctl = self._ctl
        ctl[_C_PLANT_US], ctl[_C_START_US], ctl[_C_HEAD] = pl.time_us, start_us, pl._delay_head
        # (applies kept the held state only for these chips, their noise sigmas unchanged)
        held = self._held
        if held is None:                     # the chip objects hold the state: (re)load if changed
            sa, sg = self._synced
            if sa is None or sa[0] != accel.writes or sa[1] is not accel._lpf._t_us \
                    or sa[2] != accel.noise_m_s2:
                self._load_chip(0, accel, BK.KIND_ADXL345)
            if sg is None or sg[0] != gyro.writes or sg[1] is not gyro._lpf._t_us \
                    or sg[2] != gyro.noise_rad_s:
                self._load_chip(1, gyro, BK.KIND_ITG3200)
        regs = self._regs
        if regs[0] is not accel._regs or regs[1] is not gyro._regs:
            regs = self._regs = (accel._regs, gyro._regs, np.frombuffer(accel._regs, dtype=np.uint8),
                                 np.frombuffer(gyro._regs, dtype=np.uint8))
        # with the engine serving the passes' reads (and nothing else running between them) the
        # kernel leaves the registers as the last pass would and hands back every pass's bytes
        quiet, registry = self._quiet, faults.registry       # (applies asked for this frame)
        lay = engine is not None and quiet is not None and registry.version == quiet
        ctl[_C_LAY] = lay
        ctl[_C_FIFO_A] = ctl[_C_FIFO_G] = ctl[_C_CLEAR_A] = ctl[_C_CLEAR_G] = -1   # (only stamped frames)
        sure = BK.frame_burst(pl._buf, pl._delay, self._ist, self._fst, self._noise, self._out, regs[2],
                              regs[3], self._held_bytes, self._fifo)
        ctl_l = ctl.tolist()
        pl.time_us = ctl_l[_C_PLANT_US]
        pl._delay_head = ctl_l[_C_HEAD]
        # the chips' signal state stays in the arrays until a chip's own code needs it
        self._noise_ok = ctl_l[_C_NOISE_OK]
        if held is None:
            self._held = (accel, gyro)
            accel.held_by = gyro.held_by = self._release_cb
        done, stop = ctl_l[_C_DONE], ctl_l[_C_STOP]
        if lay and stop == _STOP_NONE:
            self._engine_frame(sim, engine, start_us, end_us)
            self._frames_burst += 1
            self._frames_engine += 1
            self._stamp(sim, engine, quiet, plant_epoch, nack_epoch)
            return SURE_FINITE if sure and type(fw).tick is Firmware.tick and "tick" not in vars(fw) \
                else True
        return self._pass_tail(sim, start_us, end_us, done, stop, quiet, registry, plant_epoch, nack_epoch)

    def _pass_tail(self, sim, start_us: int, end_us: int, done: int, stop: int, quiet, registry,
                   plant_epoch: int, nack_epoch: int) -> bool:
        """After the kernel, on a frame whose passes read the bus themselves (or that stopped at
        pass ``done``): per pass, the fault update, the clock, the pass's bytes laid into the
        chips' registers, the magnetometer and the firmware's spin."""
        fw, faults = sim.firmware, sim.faults
        board = sim.hal.board
        accel, gyro, mag = board.accel, board.gyro, board.mag
        raw = self._out.tobytes()
        aregs, gregs = accel._regs, gyro._regs
        writes = accel.writes, gyro.writes
        update, clock, steps = faults.update, sim.clock, self._steps
        spin = fw.imu.spin if self._spin_is_imu else fw.spin
        # the fault update of each later pass, skipped while it would only note its time
        noted = None
        t = start_us
        o = 0
        for k in range(done if stop == _STOP_NONE else done + 1):
            if k:                            # at the previous pass's instant, as the loop does
                if quiet is not None and registry.version == quiet:
                    noted = t
                else:
                    update(t)
                    quiet = noted = None     # (for the rest of the frame: it may have work now)
            t += steps[k]
            clock._now_us = t                # SimClock.advance(steps[k]) (steps are >= 0)
            if raw[o]:
                aregs[_A0:_A0 + 6] = raw[o + 1:o + 7]
                aregs[REG_INT_SOURCE] |= DATA_READY_BIT
            if k == done:                    # the pass where a sample could not be quantised
                if noted is not None:
                    faults.note_update(noted)
                self._stop(stop)
            if raw[o + 7]:
                gregs[_G0:_G0 + 6] = raw[o + 8:o + 14]
                gregs[REG_INT_STATUS] |= RAW_DATA_RDY_BIT
            due = mag._due_us                # a conversion lands: the chip measures this pass's view
            if due is not None and t >= due:
                u = self._fst[BK.MAG_ROW + k, :3].tolist()
                mag.sample(u[0], u[1], u[2], t)
            spin()
            o += _COLS
        if noted is not None:
            faults.note_update(noted)
        mag._t_us = end_us
        if faults.plant_epoch != plant_epoch or faults.nack_epoch != nack_epoch or faults.imu_active \
                or writes != (accel.writes, gyro.writes):
            raise RuntimeError("frame burst: the fault state or an IMU chip's configuration changed "
                               "inside a frame (a parameter set or a register write during a pass?)")
        self._frames_burst += 1
        return True

    def _engine_frame(self, sim, engine, start_us: int, end_us: int) -> None:
        """The frame's passes with the bus engine serving the firmware's periodic bursts: what
        the per-pass loop leaves behind, without a pass of Python.  The firmware's reads only
        see register bytes and nothing else runs between the passes (no hook, no fault update
        with work: :meth:`run`'s conditions), so pass k's read would have returned the data
        registers as the last sample up to pass k left them (the kernel hands these back); the
        registers end as the last pass leaves them (the kernel laid the last sample's bytes and
        set the data-ready flag; the bus clears it as the last read would); the bus counts every
        pass's transaction or NACK; the firmware's one ``spin`` takes the passes' results (the
        same sums as a read per pass)."""
        hg, ha, sg, sa = engine
        board = sim.hal.board
        held = self._held_bytes.tobytes()    # every pass's register bytes: one chunk per chip
        k = self._split
        ra, rg = held[:k], held[k:]
        sim.clock._now_us = end_us           # SimClock.advance over the passes (forward only)
        mag = board.mag
        due = mag._due_us                    # a conversion lands: the chip measures that pass's view
        if due is not None and due <= end_us:
            self._mag_passes(mag, start_us)
        mag._t_us = end_us
        if self.passes > 1:                  # the last pass's fault update, which would only note it
            sim.faults.note_update(start_us + self._pass_us[-2])
        bus = sim.hal.i2c                    # the passes' reads: gyro, then accel, at every pass
        bus.serve_periodic(hg, rg, self.passes, sg)
        bus.serve_periodic(ha, ra, self.passes, sa)
        spin = sim.firmware.imu.spin         # (the firmware's spin is its IMU's: _spin_is_imu)
        spin()

    def _mag_passes(self, mag, start_us: int) -> None:
        """A conversion lands in this frame: the chip measures that pass's view (engine frames)."""
        fst = self._fst
        for k, t in enumerate(self._pass_us):
            t += start_us
            due = mag._due_us
            if due is not None and t >= due:
                u = fst[BK.MAG_ROW + k, :3].tolist()
                mag.sample(u[0], u[1], u[2], t)

    def _stamp(self, sim, engine, quiet: int, plant_epoch: int, nack_epoch: int) -> None:
        """After an engine frame: what it found true, so that the next frames' :meth:`run` checks
        it in one expression instead of asking :meth:`applies` and the engine plan again.  Every
        input of those verdicts is either in the stamp (compared by identity or value) or cannot
        move while the parameter registry stays at ``quiet`` (the fault state's IMU faults, NACK
        and plant epochs, turbulence and link outage move only on a registry change), or moves
        :data:`~fcsim.sensors.sim_epoch.SENSOR_EPOCH`, or is fixed for its object's life (the
        HAL's board and bus, the board's chips, a chip's register bytes, the plant's buffers),
        or drops the stamp itself (a chip's release, a reload, :attr:`engine`, a rebind)."""
        pl, fw, hal, faults = sim.plant, sim.firmware, sim.hal, sim.faults
        board, bus, registry = hal.board, hal.i2c, faults.registry
        hg, ha = engine[0], engine[1]
        plan = bus.periodic_frame_plan((hg, ha), self.passes)
        # (only a simulation whose parts move the epoch when set: Simulation's properties)
        if plan is None or not getattr(type(sim), "parts_move_epoch", False) \
                or quiet != registry.version or faults.plant_epoch != plant_epoch \
                or faults.nack_epoch != nack_epoch or self._held is None:
            self._fast = None
            return
        accel, gyro = board.accel, board.gyro
        regs = self._regs
        note = faults.note_update if self.passes > 1 else None
        # the firmware's live attribute names while its class's tick is Firmware's (a tick
        # shadowed on the instance, or a subclass's, may run code between the kernel and the
        # runner's question: then the frame does not vouch for the state, see SURE_FINITE)
        tick_keys = vars(fw).keys() if type(fw).tick is Firmware.tick else ("tick",)
        # the kernel's arguments: the plant's buffers are its constructor's for life; the noise
        # array changes only in _load_chip, which drops the stamp; _fifo_plan has set the FIFO view
        tally = self._fifo_plan(bus, plan, accel, gyro, sim.firmware)
        kargs = (pl._buf, pl._delay, self._ist, self._fst, self._noise, self._out, regs[2], regs[3],
                 self._held_bytes, self._fifo)
        if tally is None:                    # the bus's bound serve and the drivers' add_passes
            tally = (bus.periodic_frame_server(plan), hg, ha, fw)
        # (the simulation's parts, hooks and filters are set through properties that move the
        # sensor epoch, so the stamp holds the epoch and the simulation instead of each part)
        # the first value says whether the runner may fly the next frames straight (Simulation.
        # step_frame's stamped frame: this check and the kernel written into the frame, no run
        # call): FIFO frames, more than one pass (the frame's first fault note is left out, see
        # step_frame), no PWM filter and no recorder (set later, they move the epoch), the
        # registry the runner asks the fault state's, the HAL's update_slow SimHal's and its clock
        # the simulation's (the runner writes update_slow out at the simulation clock's instant)
        straight = type(tally) is FrameTally and self.passes > 1 and not sim.pwm_filters \
            and sim.recorder is None and sim.params is registry \
            and type(hal).update_slow is SimHal.update_slow and hal.clock is sim.clock
        # (the first value is then the burst's instance dict: the runner calls a run shadowed there)
        self._fast = (vars(self) if straight else None, sim, registry, quiet, _EPOCH.value, pl,
                      plant_epoch, fw.imu.gyro, fw.imu.accel, kernel_entry(kargs), kargs,
                      sim.clock, board.mag, note,
                      self._pass_us[-2] if self.passes > 1 else 0, tally, tick_keys,
                      *self._shadow_dicts)     # (the live instance dicts run tests the names in)

    def _fifo_plan(self, bus, plan, accel, gyro, fw):
        """Whether the stamped frames may serve both bursts in the kernel (the drivers' FIFOs):
        both handles' drivers adopted their FIFO (``fifo_axes``, set after ``deliver``; setting
        either moves the sensor epoch), asked for their words' totals in the byte order the
        kernel totals them, both devices answer with the kernel's status register, and both
        drivers are healthy (a good burst changes nothing more in them; the fast check asks
        their health every frame).  Then the kernel's FIFO
        offsets and clear masks are set, and the answer is the tally the frames count themselves in
        (the bus folds each one's transactions in when a counter is read:
        :meth:`SimI2cBus.count_frames`); else the slots stay -1 and the answer is None (the bound
        serve and the drivers' ``add_passes``)."""
        ctl = self._ctl
        ctl[_C_FIFO_A] = ctl[_C_FIFO_G] = ctl[_C_CLEAR_A] = ctl[_C_CLEAR_G] = -1
        total, passes, rows = plan
        if len(rows) != 2 or not self._spin_is_imu:
            return None
        (hg, stg, rg, ig, mg, cg), (ha, sta, ra, ia, ma, ca) = rows
        imu = fw.imu
        if rg is None or ra is None or rg is not gyro._regs or ra is not accel._regs \
                or hg.fifo_axes is None or ha.fifo_axes is None or hg._deliver is None \
                or ha._deliver is None or hg.words != ">hhh" or ha.words != "<hhh" \
                or ig != self._ist[1, BK.I_REG_STATUS] or ia != self._ist[0, BK.I_REG_STATUS] \
                or not (imu.gyro.healthy and imu.accel.healthy) \
                or imu.gyro.periodic is not hg or imu.accel.periodic is not ha:
            return None
        block = hg.fifo.obj
        if ha.fifo.obj is not block:         # (slots of two blocks: a block filled in between)
            return None
        if self._fifo_bus is not block:
            self._fifo_bus = block
            self._fifo = np.frombuffer(block, dtype=np.int64)
        ctl[_C_FIFO_A], ctl[_C_FIFO_G] = ha.fifo_at, hg.fifo_at
        ctl[_C_CLEAR_A], ctl[_C_CLEAR_G] = (ma if ca else -1), (mg if cg else -1)
        tally = self._tally
        if self._tally_bus is not None and self._tally_bus is not bus:
            self._tally_bus.count_frames(None)       # (its frames folded in: the tally moves on)
        self._tally_bus = bus
        bus.count_frames(tally, total, ((hg.address, passes), (ha.address, passes)))
        return tally

    @staticmethod
    def _stop(stop: int) -> None:
        # what Python's math.floor says about the value the chip's quantise was handed
        if stop == BK.STOP_NAN:
            raise ValueError("cannot convert float NaN to integer")
        raise OverflowError("cannot convert float infinity to integer")

    # -- chip state in and out --------------------------------------------------------------
    def _load_mounts(self, board) -> None:
        self._fst[BK.MOUNT_ROW] = [float(v) for tbl in (board._a, board._g, board._m) for v in tbl]

    def _load_chip(self, c: int, chip, kind: int) -> None:
        self._fast = None
        f, g = chip._lpf, chip._noise
        regs = chip._file.regs
        t0, nxt = f._t_us, chip._next_sample_us
        if kind == BK.KIND_ADXL345:
            sigma, k = chip.noise_m_s2, chip._counts_per_m_s2
            lo, hi, shift = chip._lo, chip._hi, chip._justify_shift
            off = chip._offset_m_s2
            enabled, fs_ok = regs[REG_POWER_CTL] & MEASURE_BIT, 1
        else:
            sigma, k = chip.noise_rad_s, LSB_PER_RAD_S
            lo, hi, shift, off = -32768, 32767, 0, (0.0, 0.0, 0.0)
            enabled, fs_ok = not regs[REG_PWR_MGM] & SLEEP_BIT, chip._fs_ok
        if self._noise_lists[c] is not g._buf:
            self._noise_lists[c] = g._buf
            self._noise_arrays[c] = np.array(g._buf, dtype=np.float64)
            self._noise = np.concatenate(self._noise_arrays)
        gyro_base = len(self._noise_arrays[0])
        data, status, ready = (_A0, REG_INT_SOURCE, DATA_READY_BIT) if kind == BK.KIND_ADXL345 else \
            (_G0, REG_INT_STATUS, RAW_DATA_RDY_BIT)
        self._ist[c, :BK.I_LEN] = (t0 is not None, t0 or 0, f._dt_us, nxt is not None, nxt or 0, chip._period_us,
                        g._i, 0 if c == 0 else gyro_base, bool(enabled), bool(fs_ok),
                        f.cutoff_hz is not None, shift, lo, hi, kind, data, status, ready)
        self._ist[1, BK.I_NOISE_BASE] = gyro_base      # (a new accel block moves the gyro's)
        self._fst[c, :BK.F_OFF2 + 1] = (f.cutoff_hz or 0.0, f._y0, f._y1, f._y2, f._alpha, sigma, k,
                                        off[0], off[1], off[2])
        self._synced[c] = (chip.writes, t0, sigma)

    def _release(self) -> None:
        """The held chips' signal state written back into the chip objects (a chip calls this
        through its ``held_by`` before its own code touches that state; the burst before it
        binds to other objects or reloads)."""
        held = self._held
        if held is None:
            return
        self._held = None
        self._fast = None
        accel, gyro = held
        accel.held_by = gyro.held_by = None
        ia, ig = self._ist[:2].tolist()
        fa, fg = self._fst[:2].tolist()
        self._store_chip(0, accel, ia, fa)
        self._store_chip(1, gyro, ig, fg)

    def _store_chip(self, c: int, chip, i: list, y: list) -> None:
        """The kernel's state back into the chip object (which stays the truth)."""
        f = chip._lpf
        if i[_I_LPF_T_SET]:                  # (not on a frame stopped before the chip's first pass)
            f._t_us = i[_I_LPF_T_US]
        t = f._t_us
        f._dt_us = i[_I_LPF_DT_US]
        f._y0, f._y1, f._y2, f._alpha = y[_F_Y0], y[_F_Y1], y[_F_Y2], y[_F_ALPHA]
        chip._next_sample_us = i[_I_NEXT_US] if i[_I_NEXT_SET] else None
        chip._noise._i = i[_I_NOISE_I]
        self._synced[c] = (chip.writes, t, y[_F_SIGMA])
