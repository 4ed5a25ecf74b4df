"""The effect vocabulary of ``../shared/spec/identify.md`` as typed config sections.

Each effect is an optional ``[effects.<name>]`` table of the vehicle file with
exactly the parameter keys of the spec (units in the key).  A section that is
present is on; absent means off.  The plant implements every effect
(``fcsim/plant_kernel.py``), so an extended vehicle written by ``fcsim
identify`` runs in ``fcsim sitl`` as it is.

Sign conventions (spec): body FRD, world NED, forces on the vehicle.
"""
from __future__ import annotations

from dataclasses import dataclass, fields

from fcsim.config_schema import spec


@dataclass(frozen=True, slots=True)
class RotorDrag:
    """Body force −diag(k_xy, k_xy, k_z)·v_air,body (blade flapping / induced drag)."""
    k_xy_n_s_m: float = spec(0.0, check="finite")
    k_z_n_s_m: float = spec(0.0, check="finite")


@dataclass(frozen=True, slots=True)
class FlappingMoment:
    """Body moment k·(e_z × v_air,body) in FRD."""
    k_nm_s_m: float = spec(0.0, check="finite")


@dataclass(frozen=True, slots=True)
class QuadraticDrag:
    """Body force −diag(c_xy, c_xy, c_z)·‖v‖·v_air,body (parasitic drag)."""
    c_xy_n_s2_m2: float = spec(0.0, check="finite")
    c_z_n_s2_m2: float = spec(0.0, check="finite")


@dataclass(frozen=True, slots=True)
class Wind:
    """Constant wind in NED, m/s (the air moves with this velocity)."""
    wn_m_s: float = spec(0.0, check="finite")
    we_m_s: float = spec(0.0, check="finite")
    wd_m_s: float = spec(0.0, check="finite")


@dataclass(frozen=True, slots=True)
class MotorLag:
    """First-order lag from commanded to actual rotor speed."""
    tau_s: float = spec(0.02, check="positive")


@dataclass(frozen=True, slots=True)
class ActuatorDelay:
    """Pure transport delay from command to rotor."""
    delay_s: float = spec(0.0, check="nonneg")


@dataclass(frozen=True, slots=True)
class ThrustScale:
    """All rotors' thrust multiplied by ``scale``."""
    scale: float = spec(1.0, check="positive")


@dataclass(frozen=True, slots=True)
class WeakMotor:
    """Motor ``motor`` (1-based, vehicle numbering): thrust and torque × efficiency."""
    motor: int = spec(1)
    efficiency: float = spec(1.0, check="positive")


@dataclass(frozen=True, slots=True)
class ComOffset:
    """Centre of mass displaced from the geometric centre, body FRD."""
    dx_m: float = spec(0.0, check="finite")
    dy_m: float = spec(0.0, check="finite")


@dataclass(frozen=True, slots=True)
class GroundEffect:
    """Thrust × 1/(1 − (R/4h)²) at height h above ground (Cheeseman–Bennett)."""
    rotor_radius_m: float = spec(0.0635, check="positive")


@dataclass(frozen=True, slots=True)
class BatterySag:
    """Rotor speed scales with the loaded battery voltage (internal resistance)."""
    r_int_ohm: float = spec(0.0, check="nonneg")


@dataclass(frozen=True, slots=True)
class GyroBias:
    bx_rad_s: float = spec(0.0, check="finite")
    by_rad_s: float = spec(0.0, check="finite")
    bz_rad_s: float = spec(0.0, check="finite")


@dataclass(frozen=True, slots=True)
class AccelBias:
    bx_m_s2: float = spec(0.0, check="finite")
    by_m_s2: float = spec(0.0, check="finite")
    bz_m_s2: float = spec(0.0, check="finite")


@dataclass(frozen=True, slots=True)
class ImuMisalignment:
    """IMU axes rotated from body axes (ZYX Euler, rad)."""
    roll_rad: float = spec(0.0, check="finite")
    pitch_rad: float = spec(0.0, check="finite")
    yaw_rad: float = spec(0.0, check="finite")


@dataclass(frozen=True, slots=True)
class InertiaError:
    """True inertia = baseline × s per axis."""
    sx: float = spec(1.0, check="positive")
    sy: float = spec(1.0, check="positive")
    sz: float = spec(1.0, check="positive")


@dataclass(frozen=True, slots=True)
class YawTorqueScale:
    """Kt multiplied by ``scale``."""
    scale: float = spec(1.0, check="positive")


#: effect name (spec vocabulary) → its parameter dataclass
EFFECTS: dict[str, type] = {
    "rotor_drag": RotorDrag,
    "flapping_moment": FlappingMoment,
    "quadratic_drag": QuadraticDrag,
    "wind": Wind,
    "motor_lag": MotorLag,
    "actuator_delay": ActuatorDelay,
    "thrust_scale": ThrustScale,
    "weak_motor": WeakMotor,
    "com_offset": ComOffset,
    "ground_effect": GroundEffect,
    "battery_sag": BatterySag,
    "gyro_bias": GyroBias,
    "accel_bias": AccelBias,
    "imu_misalignment": ImuMisalignment,
    "inertia_error": InertiaError,
    "yaw_torque_scale": YawTorqueScale,
}


def effect_params(effect: object) -> dict[str, float]:
    """The parameter keys and values of an effect section, in spec order."""
    return {f.name: getattr(effect, f.name) for f in fields(effect)}
