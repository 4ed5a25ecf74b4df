"""Fault and environment injection driven by the ``SIM_*`` parameters.

:class:`SimFaults` is the fault state of one simulated vehicle.  It changes
what the firmware *sees*, never the firmware, and it edits no other object:
the simulated devices and the plant were constructed with it and ask it, as
PX4's sensor simulators ask ``is_gyro_blocked()`` and ArduPilot's SITL
backends read the ``SIM_`` parameters themselves:

* the IMU board's truth goes through :meth:`SimFaults.filter_imu` (extra
  noise, bias, stuck values; the chips and their own noise stay untouched)
  and :meth:`SimFaults.chip_nacked` says which chip NACKs on the I2C bus;
* the analog pins ask :meth:`~SimFaults.battery_v` and
  :meth:`~SimFaults.filter_rangefinder_v` (a dead range finder reads 0 V,
  :meth:`~SimFaults.rangefinder_dead`);
* the GPS asks :meth:`~SimFaults.gps_dead` and passes every fix through
  :meth:`~SimFaults.gps_fix`;
* the receiver asks :meth:`~SimFaults.rc_fail_mode` (no pulses, or neutral);
* the plant re-reads :meth:`~SimFaults.motor_scale`,
  :meth:`~SimFaults.battery_capacity_as` and :meth:`~SimFaults.wind_ned_m_s`
  whenever :attr:`~SimFaults.plant_epoch` moved;
* every MAVLink transport sits behind a :class:`GatedTransport` whose
  :class:`LinkGate` asks :meth:`~SimFaults.link_open`.

The runner constructs it for every simulation and calls :meth:`SimFaults.update`
before each plant advance.  It reads typed parameter handles and re-derives its
state only when the registry's ``version`` changed (PX4 style), so a PARAM_SET
from a ground station, a scenario ``fault`` step and MAV_CMD_INJECT_FAILURE
all act the same way.  Without the ``SIM_`` set in the registry nothing is
ever active.  Random draws (extra noise, turbulence) come from the one
generator it was given, in the order the devices ask.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from fcsim.fault_params import FAIL_DEAD, FAIL_OK, FAIL_STUCK, I2C_NACK_BITS, SIM_PARAMS
from fcsim.hal_sim import EARTH_RADIUS_M
from fcsim.plant.wind import DrydenGust
from firmware_model.messages import GpsFix
from firmware_model.params import ParamRegistry

_SENSORS = ("GYR", "ACC", "MAG")
#: SIM_<sensor>_FAIL prefix of each chip of the SparkFun stick
_CHIP_SENSOR = {"accel": "ACC", "gyro": "GYR", "mag": "MAG"}
_ZERO3 = (0.0, 0.0, 0.0)


class LinkGate:
    """The switch every MAVLink transport of one vehicle sits behind, with drop counters.

    ``open`` asks the fault state (SIM_GCS_FAIL_S); while it is shut every byte in and
    out is dropped and counted.
    """

    __slots__ = ("_faults", "dropped_in", "dropped_out")

    def __init__(self, faults: "SimFaults") -> None:
        self._faults = faults
        self.dropped_in = 0
        self.dropped_out = 0

    @property
    def open(self) -> bool:
        """False during a SIM_GCS_FAIL_S outage."""
        return self._faults.link_open()


class GatedTransport:
    """A transport behind a :class:`LinkGate` (the wire cut while the gate is shut)."""

    __slots__ = ("_inner", "_gate", "description")

    def __init__(self, inner, gate: LinkGate) -> None:
        self._inner = inner
        self._gate = gate
        self.description = getattr(inner, "description", "gated")

    @property
    def dropped(self) -> int:
        """Datagrams the transport inside dropped itself."""
        return getattr(self._inner, "dropped", 0)

    @property
    def inner(self):
        """The transport behind the gate."""
        return self._inner

    @property
    def message_aligned(self) -> bool:
        """UDP-like (whole frames per datagram) as the transport inside."""
        return getattr(self._inner, "message_aligned", False)

    def __getattr__(self, name: str):
        # ``fileno`` only when the transport inside has one (the bridge then waits on it)
        if name == "fileno":
            return self._inner.fileno
        raise AttributeError(name)

    def poll(self) -> list[bytes]:
        """What arrived, or nothing (counted) while the gate is shut."""
        chunks = self._inner.poll()
        if self._gate.open:
            return chunks
        self._gate.dropped_in += len(chunks)
        return []

    def send(self, data: bytes) -> None:
        """Send, or drop (counted) while the gate is shut."""
        if self._gate.open:
            self._inner.send(data)
        else:
            self._gate.dropped_out += 1

    def close(self) -> None:
        """Close the transport inside."""
        self._inner.close()


class SimFaults:
    """The ``SIM_*`` fault state of one simulation, asked by its devices and plant.

    Parameters
    ----------
    params : ParamRegistry
        The registry the firmware and MAVLink share; the ``SIM_`` parameters it holds
        (:data:`fcsim.fault_params.SIM_PARAMS`) configure the faults.
    rng : numpy.random.Generator
        Extra sensor noise and turbulence (seeded by the simulation).
    """

    def __init__(self, params: ParamRegistry, rng: np.random.Generator) -> None:
        self._params = params
        self._h = {d.name: params.handle(d.name) for d in SIM_PARAMS if d.name in params}
        self._default = {d.name: float(d.default) for d in SIM_PARAMS}
        self._rng = rng
        self._gust = DrydenGust(rng)
        self._version = -1
        self._last_update_us: int | None = None
        self._link_until_us: int | None = None
        self._applied: dict[tuple, tuple] = {}
        self._imu = {s: _SensorFault() for s in _SENSORS}
        #: True while any IMU/magnetometer noise, bias or stuck value is configured
        self.imu_active = False
        self._nacked = {chip: False for chip in I2C_NACK_BITS}
        #: moves whenever a chip starts or stops NACKing (the HAL re-asks :meth:`chip_nacked`)
        self.nack_epoch = 0
        self._rngf = _SensorFault()
        self._rngf_held_v: float | None = None
        self._rngf_dead = False
        self._rngf_active = False
        self._rngf_state = (False, False)
        #: moves whenever rangefinder_filtered or rangefinder_dead changes its answer (the
        #: analog pins re-ask them then)
        self.rangefinder_epoch = 0
        self._gps_fail = FAIL_OK
        self._gps_dead = False
        #: moves whenever gps_dead changes its answer (the HAL's slow devices re-plan then)
        self.gps_epoch = 0
        self._gps_held: GpsFix | None = None
        self._gps_seen: GpsFix | None = None      # the last fix the firmware was given
        self._gps_cache: tuple = (None, None)
        self._gps_active = False
        self._rc_mode = 0
        self._batt_v = 0.0
        #: moves whenever a plant-side output (motor scale, capacity, wind) changed
        self.plant_epoch = 0
        self._motor_scale: list[float] = []
        self._capacity_as: float | None = None
        self._wind = _ZERO3
        self._wind_out: tuple[float, float, float] | None = None
        self._wind_heading_rad = 0.0
        self._wind_speed = 0.0
        self._turb = (0.0, 30.0)
        # what quiet_version and turbulent ask (the link outage, the turbulence, a gust left
        # to clear), derived at the end of every update: nothing else changes them
        self._turbulent = False
        self._quiet = True

    # -- configuration -----------------------------------------------------------------
    def _v(self, name: str) -> float:
        h = self._h.get(name)
        return h.value if h is not None else self._default[name]

    def _changed(self, *names: str) -> bool:
        """True once per change of these parameters' values (edges, not levels)."""
        v = tuple(self._v(n) for n in names)
        if self._applied.get(names) == v:
            return False
        self._applied[names] = v
        return True

    def _reconfigure(self, now_us: int) -> None:
        v = self._v
        plant_moved = False
        if self._changed("SIM_ENGINE_FAIL", "SIM_ENGINE_MUL"):
            mask, mul = int(v("SIM_ENGINE_FAIL")), float(v("SIM_ENGINE_MUL"))
            self._motor_scale = [mul if mask >> i & 1 else 1.0 for i in range(8)]
            plant_moved = True
        spd, frm = v("SIM_WIND_SPD"), math.radians(v("SIM_WIND_DIR"))
        elev = math.radians(v("SIM_WIND_DIR_Z"))
        towards = frm + math.pi                        # "from" north → blows towards south
        h = spd * math.cos(elev)
        self._wind = (h * math.cos(towards), h * math.sin(towards), -spd * math.sin(elev))
        self._wind_heading_rad, self._wind_speed = towards, spd
        self._turb = (v("SIM_WIND_TURB"), v("SIM_WIND_TURB_L"))
        if self._changed("SIM_WIND_SPD", "SIM_WIND_DIR", "SIM_WIND_DIR_Z"):
            self._wind_out = self._wind
            plant_moved = True
        nack = int(v("SIM_I2C_NACK"))
        for s in _SENSORS:
            f = self._imu[s]
            f.noise, f.bias = v(f"SIM_{s}_RND"), (v(f"SIM_{s}_BIAS_X"), v(f"SIM_{s}_BIAS_Y"),
                                                    v(f"SIM_{s}_BIAS_Z"))
            mode = int(v(f"SIM_{s}_FAIL"))
            if mode != FAIL_STUCK:
                f.held = None
            f.mode = mode
        for chip, sensor in _CHIP_SENSOR.items():
            want = self._imu[sensor].mode == FAIL_DEAD or bool(nack & I2C_NACK_BITS[chip])
            if self._nacked[chip] != want:
                self._nacked[chip] = want
                self.nack_epoch += 1
        self.imu_active = any(f.active for f in self._imu.values())
        r = self._rngf
        r.noise, r.bias, r.mode = v("SIM_RNGF_RND"), (v("SIM_RNGF_BIAS"),), int(v("SIM_RNGF_FAIL"))
        if r.mode != FAIL_STUCK:
            self._rngf_held_v = None
        self._rngf_dead = r.mode == FAIL_DEAD
        self._rngf_active = r.active          # asked on every frame: derived here, with the rest
        if (self._rngf_active, self._rngf_dead) != self._rngf_state:
            self._rngf_state = (self._rngf_active, self._rngf_dead)
            self.rangefinder_epoch += 1
        self._gps_fail = int(v("SIM_GPS_FAIL"))
        if self._changed("SIM_GPS_FAIL"):
            dead = self._gps_fail == FAIL_DEAD
            if dead != self._gps_dead:
                self._gps_dead = dead
                self.gps_epoch += 1
            self._gps_held = None              # stuck: the next read holds the last fix given
        self._gps_cache = (None, None)
        self._gps_active = (v("SIM_GPS_RND") > 0
                            or v("SIM_GPS_BIAS_N") != 0 or v("SIM_GPS_BIAS_E") != 0)
        self._rc_mode = int(v("SIM_RC_FAIL"))
        if self._changed("SIM_GCS_FAIL_S"):
            dur = v("SIM_GCS_FAIL_S")
            if dur > 0 and self._version < 0:
                # a value stored by a run stopped mid-outage: no outage at boot
                self._params.set("SIM_GCS_FAIL_S", 0.0)
                dur = 0.0
            self._link_until_us = now_us + int(dur * 1e6) if dur > 0 else None
        self._batt_v = float(v("SIM_BATT_VOLTAGE"))
        if self._changed("SIM_BATT_CAP_AH"):
            cap = v("SIM_BATT_CAP_AH")
            self._capacity_as = cap * 3600.0 if cap > 0 else None
            plant_moved = True
        if plant_moved:
            self.plant_epoch += 1
        self._version = self._params.version

    # -- every loop pass ---------------------------------------------------------------
    def update(self, now_us: int) -> None:
        """Before every plant advance: re-read changed parameters, step the turbulence,
        end a link outage that is over (the runner calls it)."""
        if not self._h:
            return
        if self._params.version != self._version:
            self._reconfigure(now_us)
        last, self._last_update_us = self._last_update_us, now_us
        sigma, length = self._turb
        if sigma > 0.0 and last is not None and now_us > last:
            g = self._gust.step((now_us - last) * 1e-6, sigma, length, self._wind_speed,
                                self._wind_heading_rad)
            w = self._wind
            self._wind_out = (w[0] + g[0], w[1] + g[1], w[2] + g[2])
            self.plant_epoch += 1
        elif sigma <= 0.0 and self._gust.gust_ned_m_s != _ZERO3:
            self._gust.reset()
            self._wind_out = self._wind
            self.plant_epoch += 1
        if self._link_until_us is not None and now_us >= self._link_until_us:
            self._link_until_us = None
            self._params.set("SIM_GCS_FAIL_S", 0.0)   # the outage is over; a GCS sees it end
        self._turbulent = turbulent = self._turb[0] > 0.0 or self._gust.gust_ned_m_s != _ZERO3
        self._quiet = self._link_until_us is None and not turbulent

    @property
    def registry(self) -> ParamRegistry:
        """The parameter registry the fault state reads."""
        return self._params

    def quiet_version(self) -> int | None:
        """The registry version at which :meth:`update` does nothing but note its time (no
        turbulence, no gust to clear, no link outage to end); None when it has work to do.
        While the registry stays at that version a caller may skip :meth:`update` and
        :meth:`note_update` the last skipped instant instead (the frame burst does)."""
        if not self._h:                   # no SIM_ parameters: update never does anything
            return self._params.version
        return self._version if self._quiet else None

    def note_update(self, now_us: int) -> None:
        """What :meth:`update` at ``now_us`` does while :meth:`quiet_version` holds."""
        if self._h:
            self._last_update_us = now_us

    @property
    def turbulent(self) -> bool:
        """True while :meth:`update` moves :attr:`plant_epoch` on every call: SIM_WIND_TURB is
        set, or a gust is left to be cleared (the runner's frame burst stands aside then)."""
        return self._turbulent

    # -- queries of the plant ----------------------------------------------------------
    def motor_scale(self, motor_index: int) -> float:
        """Thrust and torque factor of motor ``motor_index`` (0-based): SIM_ENGINE_MUL
        for the motors in SIM_ENGINE_FAIL, else 1."""
        s = self._motor_scale
        return s[motor_index] if motor_index < len(s) else 1.0

    def battery_capacity_as(self) -> float | None:
        """Pack capacity (A·s) from SIM_BATT_CAP_AH; None: the vehicle file's."""
        return self._capacity_as

    def wind_ned_m_s(self) -> tuple[float, float, float] | None:
        """SIM_WIND_* mean wind plus turbulence, NED m/s; a new tuple each time it changed
        (the plant applies it then, as the latest wind), None before any SIM_ wind."""
        return self._wind_out

    # -- queries and filters of the devices --------------------------------------------
    def filter_imu(self, sf, rate, mag):
        """Specific force, body rate and field the IMU chips are shown, after the
        configured noise, bias and stuck values (call only while :attr:`imu_active`)."""
        f = self._imu
        return f["ACC"].apply(sf, self._rng), f["GYR"].apply(rate, self._rng), \
            f["MAG"].apply(mag, self._rng)

    def chip_nacked(self, chip: str) -> bool:
        """True while chip ``"accel"``, ``"gyro"`` or ``"mag"`` is dead or forced to NACK."""
        return self._nacked[chip]

    def battery_v(self, model_v: float) -> float:
        """The measured pack voltage: SIM_BATT_VOLTAGE when set, else the model's."""
        return self._batt_v if self._batt_v > 0.0 else model_v

    def rangefinder_dead(self) -> bool:
        """SIM_RNGF_FAIL 2: the range finder's pin reads 0 V."""
        return self._rngf_dead

    def rangefinder_filtered(self) -> bool:
        """True while :meth:`filter_rangefinder_v` changes or holds the voltage (bias, noise
        or a stuck value configured); otherwise it returns its input and draws nothing."""
        return self._rngf_active

    def filter_rangefinder_v(self, volts: float, volts_per_m: float) -> float:
        """The range finder's output voltage after bias, noise or a stuck value."""
        if not self._rngf_active:
            return volts
        r = self._rngf
        if r.mode == FAIL_STUCK:
            if self._rngf_held_v is None:
                self._rngf_held_v = volts
            return self._rngf_held_v
        d = volts / volts_per_m + r.bias[0]
        if r.noise > 0.0:
            d += r.noise * self._rng.standard_normal()
        return max(1e-4, d * volts_per_m)

    def gps_dead(self) -> bool:
        """SIM_GPS_FAIL 2: the module has no fix."""
        return self._gps_dead

    def gps_fix(self, fix: GpsFix | None) -> GpsFix | None:
        """The fix the firmware is given for the module's ``fix``: biased and noisy,
        or the last one given while SIM_GPS_FAIL is 1 (stuck)."""
        if self._gps_fail == FAIL_STUCK:
            if self._gps_held is None:
                self._gps_held = self._gps_seen
            return self._gps_held
        if not self._gps_active or fix is None:
            self._gps_seen = fix
            return fix
        seen, out = self._gps_cache
        if fix is seen:
            self._gps_seen = out
            return out
        v, rng = self._v, self._rng
        sd = v("SIM_GPS_RND")
        dn = v("SIM_GPS_BIAS_N") + (sd * rng.standard_normal() if sd > 0 else 0.0)
        de = v("SIM_GPS_BIAS_E") + (sd * rng.standard_normal() if sd > 0 else 0.0)
        lat = fix.latitude_deg + math.degrees(dn / EARTH_RADIUS_M)
        lon = fix.longitude_deg + math.degrees(de / (EARTH_RADIUS_M * math.cos(math.radians(fix.latitude_deg))))
        out = dataclasses.replace(fix, latitude_deg=lat, longitude_deg=lon)
        self._gps_cache = (fix, out)
        self._gps_seen = out
        return out

    def rc_fail_mode(self) -> int:
        """SIM_RC_FAIL: 0 healthy, 1 no pulses, 2 neutral with the failsafe throttle."""
        return self._rc_mode

    def link_open(self) -> bool:
        """False during a SIM_GCS_FAIL_S outage (as of the last :meth:`update`)."""
        return self._link_until_us is None


class _SensorFault:
    """Noise σ, bias and failure mode of one vector sensor (body axes)."""

    __slots__ = ("noise", "bias", "mode", "held")

    def __init__(self) -> None:
        self.noise = 0.0
        self.bias: tuple[float, ...] = (0.0, 0.0, 0.0)
        self.mode = FAIL_OK
        self.held: tuple[float, float, float] | None = None

    @property
    def active(self) -> bool:
        """Noise, bias or a stuck value configured."""
        return self.noise > 0.0 or any(self.bias) or self.mode == FAIL_STUCK

    def apply(self, x, rng: np.random.Generator):
        """``x`` as the faulty sensor shows it."""
        if self.mode == FAIL_STUCK:
            if self.held is None:
                self.held = (float(x[0]), float(x[1]), float(x[2]))
            return self.held
        b, s = self.bias, self.noise
        if s > 0.0:
            return (x[0] + b[0] + s * rng.standard_normal(), x[1] + b[1] + s * rng.standard_normal(),
                    x[2] + b[2] + s * rng.standard_normal())
        return (x[0] + b[0], x[1] + b[1], x[2] + b[2])


# -- MAV_CMD_INJECT_FAILURE (420), PX4's failure-injection command -------------------------
#: FAILURE_UNIT → the SIM_ parameter of a sensor's failure mode
_UNIT_SENSOR = {0: "SIM_GYR_FAIL", 1: "SIM_ACC_FAIL", 2: "SIM_MAG_FAIL", 4: "SIM_GPS_FAIL",
                7: "SIM_RNGF_FAIL"}
#: FAILURE_TYPE → SIM_*_FAIL value (OK 0, OFF 1, STUCK 2); GARBAGE, WRONG, SLOW, DELAYED,
#: INTERMITTENT are not modelled
_TYPE_MODE = {0: FAIL_OK, 1: FAIL_DEAD, 2: FAIL_STUCK}
UNIT_MOTOR, UNIT_RC = 101, 104


def inject_failure(params: ParamRegistry, unit: int, failure_type: int, instance: int) -> bool:
    """Map one MAV_CMD_INJECT_FAILURE onto the SIM_ parameters.

    Parameters
    ----------
    unit, failure_type : int
        MAVLink FAILURE_UNIT / FAILURE_TYPE (common.xml).
    instance : int
        0 = all instances, else 1-based (there is one of each sensor; motors 1..8).

    Returns
    -------
    bool
        False for a combination that is not supported (the bridge ACKs UNSUPPORTED).
    """
    if failure_type not in _TYPE_MODE or not 0 <= instance <= 8:
        return False
    mode = _TYPE_MODE[failure_type]
    name = _UNIT_SENSOR.get(unit)
    if name is not None:
        if instance > 1:
            return False
        return params.set(name, mode).name == "OK"
    if unit == UNIT_MOTOR and mode != FAIL_STUCK:
        bits = 0xFF if instance == 0 else 1 << (instance - 1)
        mask = int(params.get("SIM_ENGINE_FAIL"))
        mask = mask | bits if mode == FAIL_DEAD else mask & ~bits & 0xFF
        ok = params.set("SIM_ENGINE_FAIL", mask).name == "OK"
        if mode == FAIL_DEAD:
            ok = ok and params.set("SIM_ENGINE_MUL", 0.0).name == "OK"
        return ok
    if unit == UNIT_RC and mode != FAIL_STUCK and instance <= 1:
        return params.set("SIM_RC_FAIL", 1 if mode == FAIL_DEAD else 0).name == "OK"
    return False
