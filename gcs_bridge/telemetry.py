"""Message builders: vehicle state → one MAVLink message (or ``None`` when the
source has nothing to say, e.g. no GPS fix for GLOBAL_POSITION_INT).

Each builder is ``fn(ctx: TelemetryContext) -> MAVLink_message | None`` and
is referenced from the streams table (:mod:`gcs_bridge.streams`), which is
also what REQUEST_MESSAGE looks up.  Units follow common.xml: mm, cm/s,
cdeg, degE7, mG, mrad/s, mgauss, mV, cA.  All times from ``api.now_us()`` (through
:meth:`TelemetryContext.now_us`).
One-shot identity messages (AUTOPILOT_VERSION, PROTOCOL_VERSION) live in
:mod:`gcs_bridge.identity`.
"""
from __future__ import annotations

import dataclasses
import math
from typing import TYPE_CHECKING, Callable

from pymavlink.dialects.v20 import common as mavlink

from firmware_model.messages import FlightMode, GpsFix, SensorHealth, VehicleStatus
from firmware_model.vehicle_api import VehicleApi
from gcs_bridge.codec import UINT32_MASK, time_boot_ms
from gcs_bridge.heartbeat import build_heartbeat

if TYPE_CHECKING:
    from gcs_bridge.wire_pack import FrameEncoder

G_M_S2 = 9.80665
EARTH_RADIUS_M = 6378137.0          # WGS-84 equatorial; flat-earth offsets near home
UINT16_MAX = 65535
INT16_MIN, INT16_MAX = -32768, 32767
RC_CHANNELS_MAX = 18

_S = mavlink  # MAV_SYS_STATUS_SENSOR_* live in the dialect module
SENSOR_BITS: tuple[tuple[str, int], ...] = (
    ("gyro", _S.MAV_SYS_STATUS_SENSOR_3D_GYRO),
    ("accel", _S.MAV_SYS_STATUS_SENSOR_3D_ACCEL),
    ("mag", _S.MAV_SYS_STATUS_SENSOR_3D_MAG),
    ("baro", _S.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE),
    ("gps", _S.MAV_SYS_STATUS_SENSOR_GPS),
    ("rangefinder", _S.MAV_SYS_STATUS_SENSOR_LASER_POSITION),
    ("rc", _S.MAV_SYS_STATUS_SENSOR_RC_RECEIVER),
    ("battery", _S.MAV_SYS_STATUS_SENSOR_BATTERY),
    ("motors", _S.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS),
)
# The controllers always exist and work; "enabled" while armed (PX4 does the same).
CONTROL_BITS = (_S.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
                | _S.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION)
PREARM_CHECK_BIT = _S.MAV_SYS_STATUS_PREARM_CHECK   # 0x10000000, QGC "Ready to fly"
# "No fence breach": MAVProxy's fence module reads this health bit alone and prints
# "fence breach" when it is clear, even though no fence is present.
NO_BREACH_BITS = _S.MAV_SYS_STATUS_GEOFENCE


class TelemetryContext:
    """What builders need: the vehicle, an encoder (the ``<name>_encode`` methods of a pymavlink
    ``MAVLink`` object, or the bridge's :class:`gcs_bridge.wire_pack.FrameEncoder`) and identity
    constants."""

    __slots__ = ("api", "mav", "sysid", "compid", "capabilities", "epoch_us", "_status",
                 "_memo", "_now", "_gps", "_boot_ms", "_state", "_state_reader")

    def __init__(self, api: VehicleApi, mav: "mavlink.MAVLink | FrameEncoder", *, sysid: int,
                 compid: int,
                 capabilities: int, epoch_us: int = 0,
                 state_reader: Callable[[], tuple] | None = None) -> None:
        self.api = api
        self.mav = mav
        self.sysid = sysid
        self.compid = compid
        self.capabilities = capabilities
        self.epoch_us = epoch_us
        #: the vehicle's ``sys_status_state`` (firmware_model/api.py) for :meth:`sys_state`, or
        #: None: derived from :meth:`status` (the readable way)
        self._state_reader = state_reader
        self.memo_status(False)

    def status(self):
        """``api.status()``, built once per telemetry tick while the bridge runs its due
        streams (SYS_STATUS and EXTENDED_SYS_STATE fall due together; nothing flies between
        two builders of one tick), fresh otherwise."""
        st = self._status
        if st is None:
            st = self.api.status()
            if self._memo:
                self._status = st
        return st

    def sys_state(self) -> tuple:
        """``(armed, prearm_ok, landed_state, present, healthy)`` (``present``/``healthy`` as
        tuples in :class:`SensorHealth`'s field order): what SYS_STATUS and EXTENDED_SYS_STATE
        say. From :meth:`status` (:func:`sys_status_state_of`), or, with a ``state_reader`` (the
        bridge's telemetry tick on a vehicle that has ``sys_status_state``), from that one
        call, which builds no status; kept like the status during a tick."""
        s = self._state
        if s is None:
            r = self._state_reader
            s = r() if r is not None else sys_status_state_of(self.status())
            if self._memo:
                self._state = s
        return s

    def now_us(self) -> int:
        """``api.now_us()``: the tick's time during a tick (the clock stands still in a task)."""
        n = self._now
        return self.api.now_us() if n is None else n

    def boot_ms(self) -> int:
        """``time_boot_ms(now_us())``: computed once per tick during a tick (most streams carry
        it), fresh otherwise."""
        b = self._boot_ms
        return time_boot_ms(self.api.now_us()) if b is None else b

    def gps(self):
        """``api.gps()``, read once per tick during a tick (LOCAL_POSITION_NED, GLOBAL_POSITION_INT,
        GPS_RAW_INT and VFR_HUD of one tick read the same fix)."""
        g = self._gps
        if g is _UNREAD:
            g = self.api.gps()
            if self._memo:
                self._gps = g
        return g

    def memo_status(self, on: bool, now_us: int | None = None) -> None:
        """Start (True, with the tick's ``now_us``) or end (False) the tick during which
        :meth:`status`, :meth:`gps` and :meth:`now_us` are kept (builders only read: nothing the
        vehicle publishes changes between two builders of one tick). The attitude and altitude are
        read directly: their getters are one call, a memo would cost as much."""
        self._memo = on
        self._status = None
        self._state = None
        self._now = now_us if on else None
        self._boot_ms = time_boot_ms(now_us) if on and now_us is not None else None
        self._gps = _UNREAD


_UNREAD = object()      # a memo slot not read yet this tick (None is a value: no fix)


#: 1.5 * 2**52. For a double ``v`` with ``|v| < 2**51``, ``v + ROUNDER - ROUNDER`` is ``v`` rounded
#: to the nearest integer, ties to even: the sum lies where doubles are one apart, so IEEE 754
#: round-to-nearest-even (the only mode Python runs in) rounds it, and the subtraction is exact.
#: That is what ``round(v)`` returns, without its call.
ROUNDER = 6755399441055744.0
#: what :data:`ROUNDER` is exact for (the clamps below keep every value within it)
ROUNDER_EXACT_BELOW = 2.0 ** 51


def clamp_reference(v: float, lo: int, hi: int) -> int:
    """The readable clamp: NaN → 0, else ``v`` clamped to ``lo .. hi`` and rounded (ties to even)."""
    if v != v:  # NaN
        return 0
    return lo if v < lo else hi if v > hi else int(round(v))


def _clamp(v: float, lo: int, hi: int) -> int:
    """:func:`clamp_reference`, for a Python float rounded by :data:`ROUNDER` (every caller's bounds
    are below 2**51 in magnitude) and for a Python int only clamped (its rounding is itself);
    anything else (a numpy scalar: float32 arithmetic would not round so) through the reference
    (tests/perf/test_link11_clamp.py)."""
    t = type(v)
    if t is float:
        if v != v:  # NaN
            return 0
        return lo if v < lo else hi if v > hi else int(v + 6755399441055744.0 - 6755399441055744.0)
    if t is int:
        return lo if v < lo else hi if v > hi else v
    return clamp_reference(v, lo, hi)


def _i16(v: float) -> int:
    """``_clamp(v, INT16_MIN, INT16_MAX)`` in one call (the IMU and velocity fields)."""
    t = type(v)
    if t is float:
        if v != v:  # NaN
            return 0
        return (INT16_MIN if v < INT16_MIN else INT16_MAX if v > INT16_MAX
                else int(v + 6755399441055744.0 - 6755399441055744.0))
    if t is int:
        return INT16_MIN if v < INT16_MIN else INT16_MAX if v > INT16_MAX else v
    return clamp_reference(v, INT16_MIN, INT16_MAX)


def heartbeat(ctx: TelemetryContext):
    """HEARTBEAT for the vehicle's current status."""
    return build_heartbeat(ctx.mav, ctx.api.status())


#: :class:`SensorHealth`'s fields in order (the order of ``sys_status_state``'s tuples)
SENSOR_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(SensorHealth))
#: the SYS_STATUS bit of each of :data:`SENSOR_FIELDS` (0: a field without a bit)
_FIELD_BITS: tuple[int, ...] = tuple(dict(SENSOR_BITS).get(n, 0) for n in SENSOR_FIELDS)
#: (armed, prearm_ok, present, healthy) -> :func:`sensor_bits`' masks (a handful of states
#: ever occur in a flight; bounded all the same)
_MASKS: dict[tuple, tuple[int, int, int]] = {}
_MASKS_MAX = 256


def sys_status_state_of(st: VehicleStatus) -> tuple:
    """:meth:`TelemetryContext.sys_state` of a status (the readable derivation)."""
    return (st.armed, st.prearm_ok, st.landed_state,
            tuple(getattr(st.present, n) for n in SENSOR_FIELDS),
            tuple(getattr(st.healthy, n) for n in SENSOR_FIELDS))


def sensor_masks(armed, prearm_ok, present_flags, healthy_flags) -> tuple[int, int, int]:
    """``(present, enabled, health)`` SYS_STATUS masks of the sensor flags (in
    :data:`SENSOR_FIELDS` order), the arming state and the pre-arm verdict."""
    present = health = 0
    for bit, p, h in zip(_FIELD_BITS, present_flags, healthy_flags):
        if p:
            present |= bit
        if h:
            health |= bit
    health &= present
    enabled = present | PREARM_CHECK_BIT
    present |= CONTROL_BITS | PREARM_CHECK_BIT
    health |= CONTROL_BITS | NO_BREACH_BITS
    if armed:
        enabled |= CONTROL_BITS
    if prearm_ok:
        health |= PREARM_CHECK_BIT
    return present, enabled, health


def sensor_bits(ctx: TelemetryContext) -> tuple[int, int, int]:
    """``(present, enabled, health)`` SYS_STATUS masks from the status' sensor flags
    (:func:`sensor_masks`, remembered per state)."""
    armed, prearm_ok, _, present, healthy = ctx.sys_state()
    key = (armed, prearm_ok, present, healthy)
    m = _MASKS.get(key)
    if m is None:
        m = sensor_masks(armed, prearm_ok, present, healthy)
        if len(_MASKS) < _MASKS_MAX:
            _MASKS[key] = m
    return m


def sys_status(ctx: TelemetryContext):
    """SYS_STATUS: sensor present/enabled/health masks, battery voltage, current and remaining charge."""
    present, enabled, health = sensor_bits(ctx)
    b = ctx.api.battery()
    mv = _clamp(b.voltage_v * 1000.0, 0, UINT16_MAX - 1) if b.voltage_v > 0 else UINT16_MAX
    ca = _clamp(b.current_a * 100.0, -1, INT16_MAX) if b.current_a == b.current_a else -1
    return ctx.mav.sys_status_encode(present, enabled, health, 0, mv, ca,
                                     _clamp(b.remaining_pct, -1, 100), 0, 0, 0, 0, 0, 0)


def battery_status(ctx: TelemetryContext):
    """BATTERY_STATUS: voltage, current, charge used and remaining."""
    b = ctx.api.battery()
    # Whole-pack voltage in cell 0 (MAVSDK sums cells until UINT16_MAX).
    cells = [UINT16_MAX] * 10
    cells[0] = _clamp(b.voltage_v * 1000.0, 0, UINT16_MAX - 1)
    ca = _clamp(b.current_a * 100.0, -1, INT16_MAX) if b.current_a == b.current_a else -1
    charge = (mavlink.MAV_BATTERY_CHARGE_STATE_CRITICAL if b.critical
              else mavlink.MAV_BATTERY_CHARGE_STATE_LOW if b.warning
              else mavlink.MAV_BATTERY_CHARGE_STATE_OK)
    return ctx.mav.battery_status_encode(
        0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, INT16_MAX, cells, ca,
        _clamp(b.consumed_mah, -1, 2**31 - 1), -1, _clamp(b.remaining_pct, -1, 100), 0, charge)


def extended_sys_state(ctx: TelemetryContext):
    """EXTENDED_SYS_STATE: VTOL state (none) and the landed state."""
    return ctx.mav.extended_sys_state_encode(mavlink.MAV_VTOL_STATE_UNDEFINED,
                                             int(ctx.sys_state()[2]))


def attitude(ctx: TelemetryContext):
    """ATTITUDE: roll, pitch, yaw and body rates from the estimator."""
    a = ctx.api.attitude()
    r, p, y = a.euler_rad
    wr, wp, wy = a.rates_rad_s
    return ctx.mav.attitude_encode(ctx.boot_ms(), r, p, y, wr, wp, wy)


def attitude_quaternion(ctx: TelemetryContext):
    """ATTITUDE_QUATERNION: the estimator's attitude as a quaternion, with body rates."""
    a = ctx.api.attitude()
    w, x, y, z = a.q_ned_frd
    wr, wp, wy = a.rates_rad_s
    return ctx.mav.attitude_quaternion_encode(ctx.boot_ms(), w, x, y, z,
                                              wr, wp, wy)


def attitude_target(ctx: TelemetryContext):
    """ATTITUDE_TARGET: the attitude and thrust the controllers aim at (None when there is none)."""
    t = ctx.api.attitude_target()
    if t is None:
        return None
    mask = 0
    q = t.q_ned_frd
    if q is None:
        mask |= mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
        q = (1.0, 0.0, 0.0, 0.0)
    rates = t.body_rates_rad_s
    if rates is None:
        mask |= 7
        rates = (0.0, 0.0, 0.0)
    thrust = t.thrust_norm
    if thrust is None:
        mask |= mavlink.ATTITUDE_TARGET_TYPEMASK_THROTTLE_IGNORE
        thrust = 0.0
    return ctx.mav.attitude_target_encode(ctx.boot_ms(), mask, list(q),
                                          rates[0], rates[1], rates[2], thrust)


def highres_imu(ctx: TelemetryContext):
    """HIGHRES_IMU: the frame's accelerations, rates and field in SI units."""
    imu = ctx.api.imu()
    if imu is None:
        return None
    ax, ay, az = imu.accel_m_s2
    gx, gy, gz = imu.gyro_rad_s
    mag = ctx.api.mag()
    mx, my, mz = mag.field_gauss if mag is not None else (0.0, 0.0, 0.0)
    fields = 0x3F | (0x1C0 if mag is not None else 0)   # HIGHRES_IMU_UPDATED_* acc, gyro, mag
    return ctx.mav.highres_imu_encode(ctx.now_us(), ax, ay, az, gx, gy, gz, mx, my, mz,
                                      0.0, 0.0, 0.0, 0.0, fields)


def raw_imu(ctx: TelemetryContext):
    """RAW_IMU: the frame's mean raw counts as the drivers read them."""
    imu = ctx.api.imu()
    if imu is None:
        return None
    a, g = imu.accel_raw, imu.gyro_raw
    mag = ctx.api.mag()
    m = mag.raw if mag is not None else (0, 0, 0)
    c = _i16
    return ctx.mav.raw_imu_encode(ctx.now_us(), c(a[0]), c(a[1]), c(a[2]),
                                  c(g[0]), c(g[1]), c(g[2]), c(m[0]), c(m[1]), c(m[2]))


def scaled_imu(ctx: TelemetryContext):
    """SCALED_IMU: accelerations in mG, rates in mrad/s, field in mgauss."""
    imu = ctx.api.imu()
    if imu is None:
        return None
    mg = 1000.0 / G_M_S2
    c = _i16
    ax, ay, az = imu.accel_m_s2
    gx, gy, gz = imu.gyro_rad_s
    mag = ctx.api.mag()
    mx, my, mz = mag.field_gauss if mag is not None else (0.0, 0.0, 0.0)
    return ctx.mav.scaled_imu_encode(ctx.boot_ms(), c(ax * mg), c(ay * mg),
                                     c(az * mg), c(gx * 1e3), c(gy * 1e3), c(gz * 1e3),
                                     c(mx * 1e3), c(my * 1e3), c(mz * 1e3))


def ned_offset_m(fix: GpsFix, home: GpsFix) -> tuple[float, float]:
    """North/east of ``fix`` from ``home`` (flat earth; fine within a few km)."""
    north = math.radians(fix.latitude_deg - home.latitude_deg) * EARTH_RADIUS_M
    east = (math.radians(fix.longitude_deg - home.longitude_deg) * EARTH_RADIUS_M
            * math.cos(math.radians(home.latitude_deg)))
    return north, east


def _height_m(ctx: TelemetryContext, fix: GpsFix, home: GpsFix | None) -> float:
    """The estimated height above home (a Python float: the estimators and the GPS model may
    hand numpy scalars, whose arithmetic and ``round`` cost several times a float's for the
    same IEEE result)."""
    alt = ctx.api.altitude()
    if alt.valid:
        return float(alt.height_m)
    return float(fix.altitude_msl_m) - float(home.altitude_msl_m) if home is not None else 0.0


def local_position_ned(ctx: TelemetryContext):
    """LOCAL_POSITION_NED: position and velocity about home (None without a 2-D fix or a home)."""
    fix, home = ctx.gps(), ctx.api.home()
    if fix is None or home is None or fix.fix_type < 2:
        return None
    n, e = ned_offset_m(fix, home)
    vn, ve, vd = fix.velocity_ned_m_s
    return ctx.mav.local_position_ned_encode(ctx.boot_ms(), n, e,
                                             -_height_m(ctx, fix, home), vn, ve, vd)


def _heading_cdeg(ctx: TelemetryContext) -> int:
    yaw = ctx.api.attitude().euler_rad[2]
    return int(round(math.degrees(yaw) * 100.0)) % 36000


def global_position_int(ctx: TelemetryContext):
    """GLOBAL_POSITION_INT: latitude, longitude, altitudes, velocity, heading (None without a fix)."""
    fix = ctx.gps()
    if fix is None or fix.fix_type < 2:
        return None
    home = ctx.api.home()
    vn, ve, vd = fix.velocity_ned_m_s
    height = _height_m(ctx, fix, home)
    # AMSL = home + the estimated height, as PX4 reports its estimate: a GCS that adds a
    # height to this altitude (QGC's take-off, go-to) gets no GPS vertical noise in it
    amsl = float(home.altitude_msl_m) + height if home is not None else float(fix.altitude_msl_m)
    return ctx.mav.global_position_int_encode(
        ctx.boot_ms(), int(round(fix.latitude_deg * 1e7)),
        int(round(fix.longitude_deg * 1e7)), int(round(amsl * 1000.0)),
        int(round(height * 1000.0)), _i16(vn * 100.0), _i16(ve * 100.0), _i16(vd * 100.0),
        _heading_cdeg(ctx))


def gps_raw_int(ctx: TelemetryContext):
    """GPS_RAW_INT: the GPS module's last fix as received (None before the first)."""
    fix = ctx.gps()
    if fix is None:
        return None
    vn, ve, _ = fix.velocity_ned_m_s
    speed = math.hypot(vn, ve)
    cog = int(round(math.degrees(math.atan2(ve, vn)) * 100.0)) % 36000 if speed > 0.1 \
        else UINT16_MAX
    # eph/epv are HDOP/VDOP ×100 on the wire; we only know accuracies, so send "unknown"
    return ctx.mav.gps_raw_int_encode(
        ctx.now_us(), int(fix.fix_type), int(round(fix.latitude_deg * 1e7)),
        int(round(fix.longitude_deg * 1e7)), int(round(float(fix.altitude_msl_m) * 1000.0)),
        UINT16_MAX, UINT16_MAX, _clamp(speed * 100.0, 0, UINT16_MAX - 1), cog,
        _clamp(fix.satellites, 0, 254), 0, _clamp(fix.eph_m * 1000.0, 0, 2**32 - 1),
        _clamp(fix.epv_m * 1000.0, 0, 2**32 - 1))


def home_position(ctx: TelemetryContext):
    """HOME_POSITION: the home position (None before one is set)."""
    h = ctx.api.home()
    if h is None:
        return None
    return ctx.mav.home_position_encode(
        int(round(h.latitude_deg * 1e7)), int(round(h.longitude_deg * 1e7)),
        int(round(float(h.altitude_msl_m) * 1000.0)), 0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0],
        0.0, 0.0, 0.0, ctx.now_us())


def vfr_hud(ctx: TelemetryContext):
    """VFR_HUD: speeds, heading, throttle, altitude and climb rate."""
    api = ctx.api
    fix = ctx.gps()
    speed = math.hypot(*fix.velocity_ned_m_s[:2]) if fix is not None else 0.0
    servos = api.servo_outputs_us()
    throttle = (_clamp((sum(servos) / len(servos) - 1000.0) / 10.0, 0, 100)
                if servos else 0)
    alt = ctx.api.altitude()
    alt_m = fix.altitude_msl_m if fix is not None else (alt.height_m if alt.valid else 0.0)
    return ctx.mav.vfr_hud_encode(speed, speed, _heading_cdeg(ctx) // 100, throttle, alt_m,
                                  alt.climb_m_s if alt.valid else 0.0)


def servo_output_raw(ctx: TelemetryContext):
    """SERVO_OUTPUT_RAW: the ESC pulses of the motors, µs."""
    out = [_clamp(v, 0, UINT16_MAX) for v in ctx.api.servo_outputs_us()[:16]]
    out += [0] * (16 - len(out))          # unused outputs: 0 (what clamping a 0 gives)
    return ctx.mav.servo_output_raw_encode(ctx.now_us() & UINT32_MASK, 0, *out)


def rc_channels(ctx: TelemetryContext):
    """RC_CHANNELS: the receiver's pulses, µs."""
    ch = list(ctx.api.rc_channels_us()[:RC_CHANNELS_MAX])
    n = len(ch)
    ch = [_clamp(v, 0, UINT16_MAX - 1) for v in ch] + [UINT16_MAX] * (RC_CHANNELS_MAX - n)
    return ctx.mav.rc_channels_encode(ctx.boot_ms(), n, *ch, 255)


def system_time(ctx: TelemetryContext):
    """SYSTEM_TIME: Unix time (the link's epoch plus sim time, 0 without an epoch) and time since boot."""
    now = ctx.now_us()
    unix_us = ctx.epoch_us + now if ctx.epoch_us else 0   # 0 = "no time" per common.xml
    return ctx.mav.system_time_encode(unix_us, time_boot_ms(now))


def mission_current(ctx: TelemetryContext):
    """MISSION_CURRENT: the current item, the item count and the mission state."""
    api = ctx.api
    total = len(api.mission_items())
    in_mission = api.heartbeat_state()[1] is FlightMode.AUTO_MISSION   # the status's mode
    state = (mavlink.MISSION_STATE_NO_MISSION if total == 0
             else mavlink.MISSION_STATE_ACTIVE if in_mission
             else mavlink.MISSION_STATE_NOT_STARTED)
    return ctx.mav.mission_current_encode(api.mission_current(), total, state,
                                          1 if in_mission else 2)
