"""Typed messages that cross module boundaries inside the flight software.

Frozen, slotted dataclasses; every one carries ``timestamp_us`` (firmware
clock).  Vectors are plain float tuples in body FRD or world NED as the name
says; quaternions are ``q_ned_frd`` (Hamilton, w first) rotating body vectors
into NED.  Angles in radians unless the name says ``_deg``.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass, fields

Vec3 = tuple[float, float, float]
Quat = tuple[float, float, float, float]


# -- sensing and estimation -----------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ImuSample:
    """Evaluated IMU data for one 100 Hz frame (mean of the oversampled reads)."""
    timestamp_us: int
    gyro_rad_s: Vec3
    accel_m_s2: Vec3            # specific force: level at rest reads (0, 0, −g)
    accel_filtered_m_s2: Vec3   # after AeroQuad's 4th-order filter (what the estimator uses)
    gyro_raw: tuple[int, int, int]
    accel_raw: tuple[int, int, int]


@dataclass(frozen=True, slots=True)
class MagSample:
    timestamp_us: int
    field_gauss: Vec3           # body FRD
    raw: tuple[int, int, int]


@dataclass(frozen=True, slots=True)
class AttitudeEstimate:
    timestamp_us: int
    q_ned_frd: Quat
    euler_rad: Vec3             # roll, pitch, yaw (ZYX)
    rates_rad_s: Vec3           # body FRD, bias-corrected gyro


@dataclass(frozen=True, slots=True)
class AltitudeEstimate:
    timestamp_us: int
    height_m: float             # above the take-off point, up positive
    climb_m_s: float            # up positive
    source: str                 # "rangefinder", "baro", "none"
    valid: bool


@dataclass(frozen=True, slots=True)
class PositionEstimate:
    """Horizontal position and velocity, m and m/s north/east of the local origin (first fix)."""
    timestamp_us: int
    north_m: float
    east_m: float
    vn_m_s: float
    ve_m_s: float
    valid: bool


@dataclass(frozen=True, slots=True)
class GpsFix:
    timestamp_us: int
    fix_type: int               # MAVLink GPS_FIX_TYPE (0 none, 3 3D)
    latitude_deg: float
    longitude_deg: float
    altitude_msl_m: float
    velocity_ned_m_s: Vec3
    satellites: int
    eph_m: float
    epv_m: float


# -- control ---------------------------------------------------------------------------
class SetpointSource(enum.Enum):
    RC = "rc"
    OFFBOARD = "offboard"       # SET_ATTITUDE_TARGET over MAVLink
    MANUAL_CONTROL = "manual"   # MANUAL_CONTROL / RC_CHANNELS_OVERRIDE over MAVLink
    NAVIGATOR = "navigator"     # mission / take-off / land
    FAILSAFE = "failsafe"


@dataclass(frozen=True, slots=True)
class AttitudeTarget:
    """An external attitude or rate target (MAVLink SET_ATTITUDE_TARGET semantics)."""
    timestamp_us: int
    q_ned_frd: Quat | None      # None: ignore attitude (rates only)
    body_rates_rad_s: Vec3 | None  # None: ignore rates
    thrust_norm: float | None   # 0..1, None: ignore throttle


@dataclass(frozen=True, slots=True)
class ManualControl:
    """Joystick input from a ground station (MAVLink MANUAL_CONTROL, ±1000 / 0..1000)."""
    timestamp_us: int
    x: int                      # pitch, forward positive
    y: int                      # roll, right positive
    z: int                      # throttle 0..1000
    r: int                      # yaw, right positive
    buttons: int = 0


@dataclass(frozen=True, slots=True)
class PwmOutputs:
    """The hardware seam: pulse width per output channel, µs."""
    timestamp_us: int
    pulses_us: tuple[int, ...]


# -- status ----------------------------------------------------------------------------
class FlightMode(enum.Enum):
    """Flight modes and their MAVLink custom_mode (PX4 layout: main << 16 | sub << 24).

    Clients (MAVSDK, QGroundControl's generic plugin) decode custom_mode with the
    PX4 layout (PX4-Autopilot ``src/modules/commander/px4_custom_mode.h``).  MAVSDK's
    offboard plugin (``src/mavsdk/plugins/offboard/offboard_impl.cpp``) stops streaming
    setpoints when the HEARTBEAT's custom_mode does not decode to OFFBOARD a few seconds
    after ``start()``, so the vehicle reports the mode in that layout.
    """
    RATE = (5, 0)           # AeroQuad rate (acro)        → PX4 ACRO
    ATTITUDE = (7, 0)       # AeroQuad attitude (stable)  → PX4 STABILIZED
    ALT_HOLD = (2, 0)       # attitude + altitude hold    → PX4 ALTCTL
    POSITION = (3, 0)       # position hold with sticks       → PX4 POSCTL
    OFFBOARD = (6, 0)       # SET_ATTITUDE_TARGET         → PX4 OFFBOARD
    AUTO_TAKEOFF = (4, 2)
    AUTO_LOITER = (4, 3)    # hold altitude and heading
    AUTO_MISSION = (4, 4)
    AUTO_RTL = (4, 5)       # return to launch, land, disarm  → PX4 AUTO.RTL
    AUTO_LAND = (4, 6)

    @property
    def custom_mode(self) -> int:
        main, sub = self.value
        return (main << 16) | (sub << 24)

    @classmethod
    def from_custom_mode(cls, main: int, sub: int = 0) -> "FlightMode | None":
        for mode in cls:
            m, s = mode.value
            if m == main and (m != 4 or s == sub):  # only AUTO (4) has sub-modes
                return mode
        return None


class LandedState(enum.IntEnum):
    """MAVLink MAV_LANDED_STATE."""
    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


class SystemState(enum.IntEnum):
    """MAVLink MAV_STATE."""
    BOOT = 1
    CALIBRATING = 2
    STANDBY = 3
    ACTIVE = 4
    CRITICAL = 5
    EMERGENCY = 6


@dataclass(frozen=True, slots=True)
class SensorHealth:
    """Present / healthy flags the bridge maps onto SYS_STATUS sensor bits."""
    gyro: bool = False
    accel: bool = False
    mag: bool = False
    baro: bool = False
    rangefinder: bool = False
    gps: bool = False
    rc: bool = False
    battery: bool = False
    motors: bool = False


@dataclass(frozen=True, slots=True)
class VehicleStatus:
    timestamp_us: int
    armed: bool
    mode: FlightMode
    system_state: SystemState
    landed_state: LandedState
    in_flight: bool
    prearm_ok: bool
    prearm_failures: tuple[str, ...]   # human-readable reasons, empty when ready
    failsafe: str | None               # active failsafe, e.g. "rc_loss", "gcs_loss", "offboard_timeout"
    present: SensorHealth
    healthy: SensorHealth


@dataclass(frozen=True, slots=True)
class BatteryStatus:
    timestamp_us: int
    voltage_v: float
    current_a: float
    consumed_mah: float
    remaining_pct: int                 # 0..100, −1 unknown
    cells: int
    warning: bool
    critical: bool


@dataclass(frozen=True, slots=True)
class CommandOutcome:
    """Result of a request to the commander (arm, mode change, calibration...)."""
    accepted: bool
    reason: str = ""                   # why it was refused; empty when accepted
    temporarily: bool = False          # refused now, may succeed later (MAV_RESULT_TEMPORARILY_REJECTED)


@dataclass(frozen=True, slots=True)
class StatusText:
    timestamp_us: int
    severity: int                      # MAV_SEVERITY (0 emergency .. 7 debug)
    text: str


@dataclass(frozen=True, slots=True)
class MissionItem:
    """One mission item the navigator can fly (MAVLink MISSION_ITEM_INT subset).

    ``command`` is the MAV_CMD number (``firmware_model.modules.navigator.FLYABLE``
    lists those flown): 22 NAV_TAKEOFF (z = altitude m), 16 NAV_WAYPOINT
    (param1 hold s, param2 acceptance radius m), 19 NAV_LOITER_TIME (param1 s),
    17 NAV_LOITER_UNLIM, 21 NAV_LAND (at x/y), 20 NAV_RETURN_TO_LAUNCH,
    178 DO_CHANGE_SPEED (param2 m/s), 177 DO_JUMP (param1 seq, param2 repeats),
    115 CONDITION_YAW (param1 deg, param4 0 absolute / 1 relative).  x/y are
    degE7 in the global frames; 0/0 means "where the vehicle is".  Others are
    stored and reported but skipped.
    """
    seq: int
    command: int
    frame: int
    param1: float = 0.0
    param2: float = 0.0
    param3: float = 0.0
    param4: float = 0.0
    x: int = 0
    y: int = 0
    z: float = 0.0
    autocontinue: int = 1
    mission_type: int = 0


# -- fast construction for the every-frame messages ------------------------------------------
def positional_builder(cls):
    """A function ``build(*fields)`` equal to ``cls(*fields)`` for a frozen, slotted dataclass,
    about twice as fast: it fills the slots through their descriptors instead of the frozen
    ``__init__``'s ``object.__setattr__`` per field.  Only for classes without ``__post_init__``
    or defaults that matter (all fields are passed); the result is an ordinary instance (same
    type, equality, repr, immutability), so every reader is unchanged."""
    names = tuple(f.name for f in fields(cls))
    if getattr(cls, "__post_init__", None) is not None:
        raise TypeError(f"positional_builder: {cls.__name__} has __post_init__")
    args = ", ".join(names)
    body = "; ".join(f"_s{i}(o, {n})" for i, n in enumerate(names))
    src = f"def build({args}):\n    o = _new(_cls); {body}\n    return o\n"
    env = {"_new": object.__new__, "_cls": cls}
    env.update({f"_s{i}": getattr(cls, n).__set__ for i, n in enumerate(names)})
    exec(src, env)  # noqa: S102 - generated from the class's own slot names, as dataclasses does
    build = env["build"]
    build.__name__ = build.__qualname__ = f"build_{cls.__name__}"
    build.__doc__ = f"``{cls.__name__}(*fields)``, positional, fast."
    return build


new_imu_sample = positional_builder(ImuSample)
new_mag_sample = positional_builder(MagSample)
new_attitude_estimate = positional_builder(AttitudeEstimate)
new_altitude_estimate = positional_builder(AltitudeEstimate)
new_position_estimate = positional_builder(PositionEstimate)
