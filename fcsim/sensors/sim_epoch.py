"""One process-wide counter the simulated sensor side moves when a fast path's verdict may change.

The runner's frame burst (``fcsim.burst.frame``) decides on an engine frame that the next
frames may take the same shortcut, and keeps that verdict while nothing it rests on moved.
Rather than asking each object on every frame, the objects on the sensor side move
:data:`SENSOR_EPOCH` whenever such an input changes: the bus when who answers or what is
registered changes (``SimI2cBus``), a periodic burst when its driver hands it back to the
passes (``SimPeriodicRead.active``), the IMU board when its reference mode is switched.  A
holder compares one integer per frame.  Moves in another simulation of the same process only
cost a fresh verdict.
"""
from __future__ import annotations

from operator import attrgetter


class SensorEpoch:
    """A counter that only moves forward (:meth:`bump`)."""

    __slots__ = ("value",)

    def __init__(self) -> None:
        self.value = 0

    def bump(self) -> None:
        """Move the counter on (a holder of an older value asks again)."""
        self.value += 1


#: the process's counter
SENSOR_EPOCH = SensorEpoch()


def epoch_moving(slot: str, doc: str) -> property:
    """A property over the instance attribute ``slot`` whose setter moves :data:`SENSOR_EPOCH`
    (for a chip setting a holder's verdict rests on, such as its noise sigma)."""
    def set_value(self, value) -> None:
        setattr(self, slot, value)
        SENSOR_EPOCH.bump()
    return property(attrgetter(slot), set_value, doc=doc)
