"""The behaviours of agribot's mode machine (py_trees 2.x).

The tree reads one :class:`~behaviours.types.Snapshot` per tick and writes one
:class:`~behaviours.types.Goal`; nothing here touches sensors or actuators. Behaviours get
their configuration through constructors, so a tree can be built, drawn and ticked
offline with fake snapshots.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import py_trees
from py_trees.common import Access, Status

from agribot.control.follow import follow_distance_goal
from agribot.mission import Following, Navigation, Safety
from behaviours import keys
from behaviours.transitions import next_mode
from behaviours.types import Decision, Goal, Mode, Snapshot

Planner = Callable[[tuple[float, float], tuple[float, float]], "np.ndarray | None"]


def straight_line_planner(start: tuple[float, float], goal: tuple[float, float]) -> np.ndarray:
    """The simplest planner: a straight segment (issue 5 plugs in a map-based one)."""
    return np.array([start, goal], dtype=float)


@dataclass(frozen=True)
class TreeConfig:
    """Everything the behaviours need from the mission."""

    robot_length: float = 1.2
    following: Following = Following()
    safety: Safety = Safety()
    navigation: Navigation = Navigation()
    planner: Planner = straight_line_planner
    blocked_timeout: float = 15.0  # [s] without progress -> the goal is unreachable
    face_tolerance: float = math.radians(20)  # holding: turn to the locked worker beyond this


def _client(behaviour: py_trees.behaviour.Behaviour, read: tuple[str, ...],
            write: tuple[str, ...] = ()) -> py_trees.blackboard.Client:  # fmt: skip
    bb = behaviour.attach_blackboard_client(name=behaviour.name, namespace=keys.NAMESPACE)
    for k in read:
        bb.register_key(key=k, access=Access.READ)
    for k in write:
        bb.register_key(key=k, access=Access.WRITE)
    return bb


class ModeArbiter(py_trees.behaviour.Behaviour):
    """Applies this tick's commands to the mode: authority, locking and the transition table.

    Only the locked worker commands; while nobody is locked, only ``lock`` counts and it
    locks the person who waved. Every command is recorded as a :class:`Decision`.
    """

    def __init__(self, name: str = "ModeArbiter") -> None:
        super().__init__(name)
        self.bb = _client(self, (keys.SNAPSHOT, keys.NAV_STATUS),
                          (keys.MODE, keys.LOCKED_ID, keys.NAV_START, keys.DECISIONS))  # fmt: skip
        self.bb.mode = Mode.IDLE
        self.bb.locked_id = None
        self.bb.nav_start = None
        self.bb.decisions = []

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        mode: Mode = self.bb.mode
        locked: int | None = self.bb.locked_id
        nav_start = self.bb.nav_start
        decisions: list[Decision] = []

        def record(track: int, command: str, gesture: str, ok: bool, why: str, after: Mode) -> None:
            decisions.append(Decision(snap.t, track, command, gesture, ok, why, mode, after))

        if mode is Mode.ESTOP and snap.operator_reset:
            record(-1, "reset", "", True, "operator reset the emergency stop", Mode.IDLE)
            mode, locked = Mode.IDLE, None
        if locked is not None and locked not in snap.known_tracks:
            after = mode if mode in (Mode.NAVIGATE, Mode.RETURN, Mode.ESTOP) else Mode.IDLE
            record(locked, "release", "", True, "locked worker lost", after)
            mode, locked = after, None
        status = self.bb.get(keys.NAV_STATUS) if self.bb.exists(keys.NAV_STATUS) else ""
        if mode in (Mode.NAVIGATE, Mode.RETURN) and status in ("arrived", "unreachable"):
            after = Mode.LOCKED if locked is not None else Mode.IDLE
            record(-1, status, "", True, f"navigation {status}", after)
            mode = after

        for cmd in sorted(snap.commands, key=lambda c: c.command != "emergency_stop"):
            before = mode
            if mode is Mode.ESTOP:
                decisions.append(Decision(snap.t, cmd.track_id, cmd.command, cmd.gesture, False,
                                          "emergency stop is latched", before, mode))  # fmt: skip
                continue
            if locked is None:
                if cmd.command == "lock":
                    locked, mode = cmd.track_id, Mode.LOCKED
                    why, ok = f"locked onto track {cmd.track_id}", True
                else:
                    why, ok = "nobody is locked", False
            elif cmd.track_id != locked:
                why, ok = f"track {cmd.track_id} is not the locked worker ({locked})", False
            else:
                new = next_mode(mode, cmd.command)
                if new is Mode.RETURN and nav_start is None:
                    new, why = None, "no navigation start recorded yet"
                elif new is Mode.NAVIGATE and snap.target_site is None:
                    new, why = None, "the mission has no site to navigate to"
                else:
                    why = f"{cmd.command} has no effect in {mode.value}"
                ok = new is not None
                if new is not None:
                    if new is Mode.NAVIGATE and nav_start is None:
                        nav_start = (snap.pose[0], snap.pose[1])
                    if new is Mode.IDLE:
                        locked = None
                    mode, why = new, f"{cmd.gesture} from the locked worker"
            decisions.append(Decision(snap.t, cmd.track_id, cmd.command, cmd.gesture, ok, why,
                                      before, mode))  # fmt: skip
        self.bb.mode, self.bb.locked_id, self.bb.nav_start = mode, locked, nav_start
        self.bb.decisions = decisions
        return Status.SUCCESS


class Halt(py_trees.behaviour.Behaviour):
    """Action: stop the robot, saying why."""

    def __init__(self, reason: str, name: str | None = None) -> None:
        super().__init__(name or f"Halt({reason})")
        self.reason = reason
        self.bb = _client(self, (), (keys.GOAL,))

    def update(self) -> Status:
        self.bb.goal = Goal("stop", self.reason)
        return Status.SUCCESS


class FollowTarget(py_trees.behaviour.Behaviour):
    """Action: follow the locked worker at the activity's distance (seed 000 Eq 15).

    FAILURE when the target is lost (no fresh following point), so a sibling can halt.
    """

    def __init__(self, config: TreeConfig) -> None:
        super().__init__("FollowTarget")
        self.config = config
        self.bb = _client(self, (keys.SNAPSHOT, keys.LOCKED_ID), (keys.GOAL,))

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        person = snap.person(self.bb.locked_id)
        if person is None or not person.target_ok:
            return Status.FAILURE
        d_goal = follow_distance_goal(snap.locked_activity, self.config.robot_length,
                                      self.config.following)  # fmt: skip
        self.bb.goal = Goal("follow", f"following at {d_goal:.1f} m ({snap.locked_activity})",
                            target=(person.x, person.y), d_goal=d_goal,
                            radial_speed=person.radial_speed)  # fmt: skip
        return Status.SUCCESS


class NavigateTo(py_trees.behaviour.Behaviour):
    """Action: drive to a site (or the navigation start) along the planner's path.

    Writes ``nav_status``: ``running``, ``arrived`` or ``unreachable`` (no plan, or no
    progress for ``blocked_timeout`` seconds -> halt and wait for the locked worker).
    """

    def __init__(self, destination: str, config: TreeConfig) -> None:
        super().__init__(f"NavigateTo({destination})")
        self.destination, self.config = destination, config
        self.bb = _client(self, (keys.SNAPSHOT, keys.NAV_START), (keys.GOAL, keys.NAV_STATUS))
        self.path: np.ndarray | None = None
        self.best = math.inf
        self.best_t = 0.0

    def _goal_xy(self, snap: Snapshot) -> tuple[float, float] | None:
        if self.destination == "nav_start":
            return self.bb.nav_start
        site = snap.target_site
        return snap.sites.get(site) if site is not None else None

    def initialise(self) -> None:
        snap: Snapshot = self.bb.snapshot
        goal = self._goal_xy(snap)
        self.path = self.config.planner((snap.pose[0], snap.pose[1]), goal) if goal else None
        self.best, self.best_t = math.inf, snap.t

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        if self.path is None:
            self.bb.nav_status = "unreachable"
            self.bb.goal = Goal("stop", f"no path to {self.destination}")
            return Status.SUCCESS
        dist = math.hypot(self.path[-1][0] - snap.pose[0], self.path[-1][1] - snap.pose[1])
        if dist <= self.config.navigation.arrival_tolerance:
            self.bb.nav_status = "arrived"
            self.bb.goal = Goal("stop", f"arrived at {self.destination}")
            return Status.SUCCESS
        if dist < self.best - 0.2:
            self.best, self.best_t = dist, snap.t
        if snap.t - self.best_t > self.config.blocked_timeout:
            self.bb.nav_status = "unreachable"
            self.bb.goal = Goal("stop", f"blocked on the way to {self.destination}")
            return Status.SUCCESS
        self.bb.nav_status = "running"
        self.bb.goal = Goal("navigate", f"to {self.destination} ({dist:.1f} m)", path=self.path)
        return Status.RUNNING

    def terminate(self, new_status: Status) -> None:
        if new_status is Status.INVALID:
            self.path = None


class EmergencyRetreat(py_trees.behaviour.Behaviour):
    """Action in the latched emergency stop: halt, then back away from anyone too close.

    Moves straight away from the nearest person closer than ``estop_clearance`` at
    ``retreat_speed``; the safety governor vetoes the motion if it would hit something.
    Then holds still until the deliberate reset.
    """

    def __init__(self, config: TreeConfig) -> None:
        super().__init__("EmergencyRetreat")
        self.config = config
        self.bb = _client(self, (keys.SNAPSHOT,), (keys.GOAL,))

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        s = self.config.safety
        front = self.config.robot_length / 2.0
        close = [p for p in snap.people if math.hypot(max(p.x - front, 0.0), p.y) < s.estop_clearance]
        if not close:
            self.bb.goal = Goal("stop", "emergency stop latched")
            return Status.RUNNING
        nearest = min(close, key=lambda p: math.hypot(p.x, p.y))
        v = -s.retreat_speed if nearest.x >= 0 else s.retreat_speed
        self.bb.goal = Goal("velocity", "emergency stop: moving away from people", v=v, w=0.0)
        return Status.RUNNING


class HoldForWorker(py_trees.behaviour.Behaviour):
    """Action while locked and idle: hold still, turning to face the locked worker if unseen."""

    def __init__(self, config: TreeConfig) -> None:
        super().__init__("HoldForWorker")
        self.config = config
        self.bb = _client(self, (keys.SNAPSHOT, keys.LOCKED_ID), (keys.GOAL,))

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        locked = self.bb.locked_id
        where = snap.track_positions.get(locked) if locked is not None else None
        if snap.person(locked) is None and where is not None:
            x, y, h = snap.pose
            bearing = math.atan2(where[1] - y, where[0] - x) - h
            bearing = math.atan2(math.sin(bearing), math.cos(bearing))
            if abs(bearing) > self.config.face_tolerance:
                self.bb.goal = Goal("velocity", "turning to face the locked worker",
                                    v=0.0, w=math.copysign(0.6, bearing))  # fmt: skip
                return Status.SUCCESS
        self.bb.goal = Goal("stop", "waiting for the locked worker")
        return Status.SUCCESS
