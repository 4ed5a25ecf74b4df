"""One process-wide counter the simulated sensor side moves when a fast path's verdict may change.

The runner's frame burst (``fcsim.burst.frame``) decides on an engine frame that the next
frames may take the same shortcut, and keeps that verdict while nothing it rests on moved.
Rather than asking each object on every frame, the objects on the sensor side move
:data:`SENSOR_EPOCH` whenever such an input changes: the bus when who answers or what is
registered changes (``SimI2cBus``), a periodic burst when its driver hands it back to the
passes (``SimPeriodicRead.active``), the IMU board when its reference mode is switched, the
simulation when one of its parts is replaced or its physics hooks or PWM filters change
(``Simulation``'s properties over them, :class:`EpochList`).  A holder compares one integer per
frame.  Moves in another simulation of the same process only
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


def _epoch_moving_method(name: str):
    base = getattr(list, name)

    def method(self, *args, **kwargs):
        out = base(self, *args, **kwargs)
        SENSOR_EPOCH.bump()
        return out
    method.__name__ = name
    method.__doc__ = f"``list.{name}``, then :data:`SENSOR_EPOCH` moves on."
    return method


class EpochList(list):
    """A list whose every change in place (``append``, ``clear``, an item set, ``+=`` ...) moves
    :data:`SENSOR_EPOCH`: for a holder whose verdict rests on the list's contents (the runner's
    physics hooks and PWM filters: an empty list lets the frame burst stand in)."""

    __slots__ = ()


for _name in ("append", "extend", "insert", "remove", "pop", "clear", "sort", "reverse",
              "__setitem__", "__delitem__", "__iadd__", "__imul__"):
    setattr(EpochList, _name, _epoch_moving_method(_name))
del _name


def epoch_moving_list(slot: str, doc: str) -> property:
    """A property over the instance attribute ``slot`` holding an :class:`EpochList`: a list set
    there is copied into one, and the set moves :data:`SENSOR_EPOCH`."""
    def set_value(self, value) -> None:
        setattr(self, slot, EpochList(value))
        SENSOR_EPOCH.bump()
    return property(attrgetter(slot), set_value, doc=doc)
