"""Tiny synchronous message topics (uORB-like, without callbacks).

A :class:`Topic` holds the latest message of one type.  Publishers call
``publish``; readers poll ``latest`` (and ``seq`` to see whether something
new arrived since they last looked).  Nothing is queued and nothing is
called back, so a tick's data flow is exactly the task order in the
scheduler table.  Topics are created by the composition root, never at
module level.
"""
from __future__ import annotations

from typing import Generic, TypeVar

T = TypeVar("T")


class Topic(Generic[T]):
    """Latest-value slot for messages of one type.

    Parameters
    ----------
    name : str
        For messages and logs.

    Attributes
    ----------
    seq : int
        Number of publishes so far (0 = never published).
    timestamp_us : int or None
        Timestamp of the last publish (``None`` before the first).
    """

    __slots__ = ("name", "_latest", "seq", "timestamp_us")

    def __init__(self, name: str) -> None:
        self.name = name
        self._latest: T | None = None
        self.seq = 0
        self.timestamp_us: int | None = None

    def publish(self, msg: T, timestamp_us: int | None = None) -> None:
        """Replace the latest message.

        ``timestamp_us`` defaults to ``msg.timestamp_us`` (every fcsim message
        carries one); a message without it needs the argument.
        """
        if timestamp_us is None:
            try:
                timestamp_us = msg.timestamp_us  # type: ignore[attr-defined]
            except AttributeError:
                raise TypeError(f"Topic {self.name!r}: {type(msg).__name__} has no "
                                f"timestamp_us; pass timestamp_us=") from None
        self._latest = msg
        self.timestamp_us = timestamp_us
        self.seq += 1

    @property
    def latest(self) -> T | None:
        """The last published message, or ``None`` if none yet."""
        return self._latest

    def updated_since(self, seq: int) -> bool:
        """``True`` if something was published after the reader saw ``seq``."""
        return self.seq != seq

    def __repr__(self) -> str:
        return f"Topic({self.name!r}, seq={self.seq}, timestamp_us={self.timestamp_us})"
