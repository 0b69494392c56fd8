"""Latest-only mailboxes: a producer overwrites, a consumer takes the newest, stale items are dropped.

A live camera publishes faster than a CPU pose network can look; queueing would make the robot
act on ever older images. Each :class:`Latest` holds one item, so a slow consumer always gets
the newest and the queue cannot grow. Arrival times are ``time.monotonic()`` seconds.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Generic, TypeVar

T = TypeVar("T")


@dataclass(frozen=True)
class Delivery(Generic[T]):
    """One item with its arrival time [s, monotonic] and sequence number (1 = the first put)."""

    item: T
    arrived: float
    seq: int


class Latest(Generic[T]):
    """A thread-safe one-item mailbox.

    ``put`` replaces the item (counting one dropped when the previous one was never taken);
    ``take`` returns the newest not yet taken, waiting up to ``timeout`` [s]; ``peek`` reads
    without taking. ``age`` is the time since the last put (inf before the first).
    """

    def __init__(self) -> None:
        self._cond = threading.Condition()
        self._last: Delivery[T] | None = None
        self._taken = 0
        self.dropped = 0
        self.received = 0

    def put(self, item: T, arrived: float | None = None) -> None:
        """Store ``item`` (arrived now unless given)."""
        now = time.monotonic() if arrived is None else arrived
        with self._cond:
            if self._last is not None and self._last.seq > self._taken:
                self.dropped += 1
            self.received += 1
            self._last = Delivery(item, now, self.received)
            self._cond.notify_all()

    def take(self, timeout: float | None = None) -> Delivery[T] | None:
        """The newest item not yet taken, or None after ``timeout`` [s] (None: wait for ever)."""
        with self._cond:
            if not self._cond.wait_for(lambda: self._last is not None and self._last.seq > self._taken, timeout):
                return None
            assert self._last is not None
            self._taken = self._last.seq
            return self._last

    def peek(self) -> Delivery[T] | None:
        """The newest item, taken or not (None before the first)."""
        with self._cond:
            return self._last

    def age(self, now: float | None = None) -> float:
        """Seconds since the last put [s] (inf before the first)."""
        last = self.peek()
        if last is None:
            return float("inf")
        return (time.monotonic() if now is None else now) - last.arrived

    def wake(self) -> None:
        """Wake every waiting ``take`` (it returns None if nothing new arrived): used at shutdown."""
        with self._cond:
            self._cond.notify_all()
