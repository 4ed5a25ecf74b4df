"""The hardware-shaped seam between the flight software and whatever runs it.

The firmware sees only what an Arduino/AeroQuad board would see: a microsecond
clock, an I2C bus, PWM outputs, receiver channels, a serial port and a small
parameter store.  ``fcsim.hal_sim.SimHal`` implements these protocols against
the plant; a real backend (a serial IMU stream through pyserial, say) can
implement the same ones.  Nothing in ``firmware_model`` may import ``fcsim`` or
``gcs_bridge`` (``tests/test_layering.py`` enforces it).

Conventions
-----------
* Time is an integer count of microseconds since boot (``micros()``), never a
  float and never the wall clock.
* I2C addresses are 7-bit.  A transaction to an absent device or an unknown
  register behaves like a real bus: ``write`` returns ``False`` (NACK) and
  ``read`` returns ``None``; neither raises.
* PWM is a pulse width in microseconds per motor channel (1000 = stop,
  2000 = full), exactly what an ESC receives.
* Receiver channels are pulse widths in microseconds, AeroQuad order:
  0 roll, 1 pitch, 2 yaw, 3 throttle, 4 mode, 5.. AUX1...  A channel that has
  not seen a pulse reads 0 (AeroQuad's capture buffers start at 0).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Protocol, Sequence, runtime_checkable

if TYPE_CHECKING:
    from firmware_model.messages import GpsFix


@runtime_checkable
class Clock(Protocol):
    """Monotonic microsecond clock (AeroQuad ``micros()``)."""

    def now_us(self) -> int:
        """Microseconds since boot."""
        ...


@runtime_checkable
class I2cBus(Protocol):
    """A two-wire bus master as the Arduino ``Wire`` library exposes it."""

    def write(self, address: int, register: int, data: bytes) -> bool:
        """Write ``data`` starting at ``register``; ``False`` on NACK."""
        ...

    def read(self, address: int, register: int, count: int) -> bytes | None:
        """Burst-read ``count`` bytes starting at ``register``; ``None`` on NACK."""
        ...


@runtime_checkable
class PeriodicRead(Protocol):
    """One burst a bus engine runs at every main-loop pass for its driver (a handle of
    :class:`PeriodicI2c`), as ArduPilot's ``AP_HAL::Device::register_periodic_callback``: the
    backend's read runs at sensor rate on the bus side and the loop consumes what accumulated."""

    #: False while the driver reads the chip itself (a calibration taking raw samples):
    #: then the engine leaves this burst, and every burst of its bus, to the loop's passes
    active: bool
    #: None (the engine's results wait for :meth:`take`), or the driver's function the engine
    #: hands each result to as it serves it, as AP_HAL runs a backend's periodic callback on the
    #: bus side: ``deliver(data, passes, sums)`` with ``data`` the bytes of ``passes``
    #: consecutive bursts end to end, or None for ``passes`` NACKed passes; ``sums`` None, or
    #: (with :attr:`words` set and bytes delivered) the totals over the passes of each word of
    #: the burst in register order, as a FIFO's accumulator would hand them over
    deliver: "Callable[[bytes | None, int, Sequence[int] | None], None] | None"
    #: None, or the burst's words as a ``struct`` format (``">hhh"``: three big-endian int16),
    #: for an engine that may total them (:attr:`deliver`'s ``sums``)
    words: "str | None"
    # Optional, not part of the check (an engine may lack it): ``fifo``, None or a writable
    # buffer of 8 int64 slots the engine owns (a FIFO's accumulator mapped for the driver:
    # the three word totals in the driver's axis order, then the count), and ``fifo_axes``,
    # which the driver sets (slot i totals word ``fifo_axes[i]``) once it keeps its sums and
    # count in ``fifo``: from then on the engine may add its passes' totals and count there
    # itself instead of calling :attr:`deliver` (setting ``deliver`` again withdraws it).

    def take(self) -> "list[bytes | None]":
        """The engine's results since the last call, in pass order: ``None`` for a NACKed pass,
        or the bytes of one or more consecutive passes' bursts end to end (as a sensor FIFO
        read hands over several samples); empty when the engine did not run (the loop's
        passes read themselves)."""
        ...


@runtime_checkable
class PeriodicI2c(Protocol):
    """Optional capability of an :class:`I2cBus`: bursts the bus engine may run itself at each
    main-loop pass, with exactly the transactions, NACKs and side effects (a data-ready flag
    cleared) the pass's own :meth:`I2cBus.read` would have.  A firmware asks for it with
    ``getattr(bus, "register_periodic", None)``; without it the passes read."""

    def register_periodic(self, address: int, register: int, count: int) -> PeriodicRead:
        """Register the burst (a second registration of the same burst replaces the first:
        a rebooted firmware's driver)."""
        ...


@runtime_checkable
class PwmOutput(Protocol):
    """Motor outputs (ESC pulses)."""

    def write_us(self, pulses_us: Sequence[int]) -> None:
        """Set the pulse width of every motor channel, in microseconds."""
        ...


@runtime_checkable
class RcInput(Protocol):
    """Receiver pulse capture."""

    def channels_us(self) -> Sequence[int]:
        """Latest captured pulse width per channel in microseconds (0 = never seen)."""
        ...

    def last_frame_us(self) -> int:
        """Clock time of the last valid receiver frame (0 = never)."""
        ...


@runtime_checkable
class AnalogInput(Protocol):
    """ADC pins (battery voltage divider, current sensor)."""

    def read_volts(self, pin: int) -> float:
        """Voltage at the measured point (after the board's divider is undone)."""
        ...


@runtime_checkable
class SerialPort(Protocol):
    """A UART as ``Serial`` on the Arduino: non-blocking reads."""

    def write(self, data: bytes) -> int:
        ...

    def read_available(self) -> bytes:
        """Everything received so far; never blocks."""
        ...


@runtime_checkable
class ParamStorage(Protocol):
    """Non-volatile storage for the parameter registry (EEPROM stand-in).

    ``load`` returns ``None`` when nothing was ever stored.  ``save`` must be
    atomic: after a crash either the previous or the new content is found.
    """

    def load(self) -> bytes | None:
        ...

    def save(self, blob: bytes) -> None:
        ...


@runtime_checkable
class GpsReceiver(Protocol):
    """A GPS module's decoded navigation solution (what a UBX/NMEA driver yields)."""

    def latest(self) -> "GpsFix | None":
        """The most recent fix, or None before the first one."""
        ...


#: analog pins of the emulated board (AeroQuad battery monitor + MaxSonar range finder)
PIN_BATTERY_V = 0
PIN_BATTERY_A = 1
PIN_RANGEFINDER = 2


class Hal(Protocol):
    """Everything the firmware can touch, bundled for the composition root."""

    clock: Clock
    i2c: I2cBus
    pwm: PwmOutput
    rc: RcInput
    analog: AnalogInput
    storage: ParamStorage
    gps: GpsReceiver
