"""Zero velocity on every fault: the one place that decides what goes out on ``cmd_vel``.

:class:`CommandOutput` owns the velocity publisher. The control loop offers each governed
command with :meth:`CommandOutput.command`; it is sent only while no fault is active, otherwise
zero goes out instead (one lock orders the two, so a command computed before a fault can never
be sent after the watchdog's zero). :class:`Watchdog` is a thread of its own that checks the
faults every ``period`` [s] -- camera or odometry older than their stale limits, a tick still
running past its overrun limit, a failure reported by the loop -- and, while any is active,
publishes zero every period. Nothing the control loop or the pose network does can delay it:
its period is set by a sleep, not by a frame.

Process exit paths (:func:`install_exit_stops`): SIGINT and SIGTERM raise
:class:`StopRequested` in the main thread after publishing zero; ``atexit`` publishes zero
once more, so a normal exit, a signal and an uncaught exception all leave the robot commanded
to stop.
"""

from __future__ import annotations

import atexit
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from types import FrameType
from typing import Any

Send = Callable[[float, float], None]  # publishes (v [m/s], w [rad/s]) on cmd_vel


@dataclass
class OutputStats:
    """What went out: commands passed, zeros forced by faults, the time [s, monotonic] of the last zero."""

    passed: int = 0
    zeros: int = 0
    last_zero: float | None = None
    last_sent: tuple[float, float] = (0.0, 0.0)
    first_zero_after: dict[str, float] = field(default_factory=dict)  # fault -> monotonic time of its first zero
    send_errors: int = 0  # zeros the transport refused (a closed session)
    last_error: str | None = None


class CommandOutput:
    """The velocity publisher behind a lock, gated by the active faults."""

    def __init__(self, send: Send) -> None:
        self._send = send
        self._lock = threading.Lock()
        self._faults: tuple[str, ...] = ()
        self.stats = OutputStats()
        self.closed = False

    @property
    def faults(self) -> tuple[str, ...]:
        """The faults active now (empty: commands pass)."""
        return self._faults

    def command(self, v: float, w: float) -> bool:
        """Send (v, w) unless a fault is active (then zero); True when (v, w) itself went out."""
        with self._lock:
            if self.closed:
                return False
            if self._faults:
                self._zero_locked()
                return False
            self._send(v, w)
            self.stats.passed += 1
            self.stats.last_sent = (v, w)
            return True

    def set_faults(self, faults: tuple[str, ...]) -> None:
        """Make ``faults`` the active ones; any fault sends zero at once (and on every call while active)."""
        with self._lock:
            self._faults = faults
            if faults and not self.closed:
                now = self._zero_locked()
                for f in faults:
                    self.stats.first_zero_after.setdefault(f, now)

    def zero(self) -> None:
        """Send zero now, whatever the faults."""
        with self._lock:
            if not self.closed:
                self._zero_locked()

    def close(self) -> None:
        """Send a last zero and refuse everything after (the publisher is about to go)."""
        with self._lock:
            if not self.closed:
                self._zero_locked()
                self.closed = True

    def _zero_locked(self) -> float:
        try:
            self._send(0.0, 0.0)
        except Exception as exc:  # a transport that is gone: keep trying every period, never die
            self.stats.send_errors += 1
            self.stats.last_error = f"{type(exc).__name__}: {exc}"
        now = time.monotonic()
        self.stats.zeros += 1
        self.stats.last_zero = now
        self.stats.last_sent = (0.0, 0.0)
        return now


Health = Callable[[float], tuple[str, ...]]  # monotonic now [s] -> the active faults


class Watchdog(threading.Thread):
    """Checks ``health`` every ``period`` [s] and gates ``output`` with what it finds.

    ``on_change(faults)`` is called (from this thread) whenever the set of faults changes, e.g.
    to log and publish the state; it must not block for long.
    """

    def __init__(self, output: CommandOutput, health: Health, period: float = 0.02,
                 on_change: Callable[[tuple[str, ...]], None] | None = None) -> None:  # fmt: skip
        super().__init__(name="agribot-watchdog", daemon=True)
        self.output, self.health, self.period, self.on_change = output, health, period, on_change
        self._stop_event = threading.Event()
        self.checks = 0
        self.error: BaseException | None = None

    def run(self) -> None:
        last: tuple[str, ...] | None = None
        while not self._stop_event.is_set():
            try:
                faults = self.health(time.monotonic())
            except Exception as exc:  # a broken health check is itself a fault
                self.error = exc
                faults = (f"watchdog health check raised {type(exc).__name__}: {exc}",)
            self.output.set_faults(faults)
            self.checks += 1
            if faults != last and self.on_change is not None:
                try:
                    self.on_change(faults)
                except Exception as exc:  # reporting must never stop the watchdog
                    self.error = exc
            last = faults
            self._stop_event.wait(self.period)

    def stop(self) -> None:
        """End the thread (the caller closes the output)."""
        self._stop_event.set()
        if self.is_alive() and threading.current_thread() is not self:
            self.join(timeout=2.0)


class StopRequested(BaseException):
    """SIGINT or SIGTERM arrived: the main loop unwinds (zero velocity has already been sent)."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def install_exit_stops(output: CommandOutput) -> Callable[[], None]:
    """Zero velocity on SIGINT, SIGTERM (then :class:`StopRequested` in the main thread) and at exit.

    Returns a function that restores the previous signal handlers and unregisters the atexit hook.
    Call from the main thread.
    """

    def on_signal(signum: int, _frame: FrameType | None) -> None:
        output.zero()
        raise StopRequested(signum)

    previous: dict[int, Any] = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        previous[sig] = signal.signal(sig, on_signal)
    atexit.register(output.close)

    def restore() -> None:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        atexit.unregister(output.close)

    return restore
