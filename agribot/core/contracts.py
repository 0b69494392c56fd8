"""Typed values that cross the blackboard: commands, the per-tick snapshot, decisions, goals.

Frames: *robot* is X forward, Y left [m] from the robot's centre; *world* the local east-north
plane [m]. Written by the robot stack (:class:`agribot.stack.RobotStack`) and the tree only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from agribot.core.vocabulary import Mode


@dataclass(frozen=True)
class CommandEvent:
    """A gesture held long enough to count as a command, from one tracked person."""

    track_id: int
    gesture: str
    command: str
    t: float  # [s]
    confidence: float


@dataclass(frozen=True)
class Person:
    """A tracked person as the tree sees them: robot-frame position (X, Y) [m]."""

    track_id: int
    x: float
    y: float
    target_ok: bool  # a fresh following point exists (not coasting past the limit)
    radial_speed: float = 0.0  # [m/s] moving away from the robot (Kalman velocity)


@dataclass(frozen=True)
class Snapshot:
    """Everything the tree reads in one tick; written once per tick by the runtime."""

    t: float
    pose: tuple[float, float, float]  # estimated x, y [m], heading [rad]
    commands: tuple[CommandEvent, ...] = ()
    people: tuple[Person, ...] = ()
    locked_activity: str | None = None  # recognised activity of the locked person
    known_tracks: frozenset[int] = frozenset()  # ids the tracker still holds
    track_positions: dict[int, tuple[float, float]] = field(default_factory=dict)  # world [m]
    sites: dict[str, tuple[float, float]] = field(default_factory=dict)  # world [m]
    target_site: str | None = None
    operator_reset: bool = False  # the deliberate e-stop reset was pressed this tick
    perception_age: float = 0.0  # [s] since the last camera frame
    # robot-frame (X, Y) [m] of people only the safety side knows of: tracks lost in the last
    # few seconds (where last seen) and the 360-degree proximity ring's detections
    nearby: tuple[tuple[float, float], ...] = ()
    # identity evidence (agribot.perception.identity): why the locked track may no longer be the
    # worker who locked (None: no doubt), and tracks that look like the last lock owner
    identity_doubt: str | None = None
    owner_tracks: frozenset[int] = frozenset()
    owner_last_seen: tuple[float, float] | None = None  # world [m] where the lock owner was last tracked

    def person(self, track_id: int | None) -> Person | None:
        return next((p for p in self.people if p.track_id == track_id), None)


@dataclass(frozen=True)
class Decision:
    """What the mode machine did with one command: accepted, or ignored and why."""

    t: float
    track_id: int
    command: str
    gesture: str
    accepted: bool
    reason: str
    mode_before: Mode
    mode_after: Mode


@dataclass(frozen=True)
class Goal:
    """What the active mode asks the controller for.

    kinds: ``stop``; ``follow`` (target (X, Y) robot frame [m], ``d_goal`` [m]);
    ``navigate`` (``path`` world polyline (N, 2) [m]); ``velocity`` (v [m/s], w [rad/s]).
    """

    kind: str
    reason: str = ""
    target: tuple[float, float] | None = None
    d_goal: float | None = None
    radial_speed: float = 0.0
    path: np.ndarray | None = None
    v: float = 0.0
    w: float = 0.0
    may_reverse: bool = False  # follow: she is surely back at work, the robot may back off to d_goal
