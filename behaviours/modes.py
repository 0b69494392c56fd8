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

from agribot.config.robot import Authority, Following, Navigation, Safety
from agribot.control.follow import follow_distance_goal
from agribot.core import frames
from agribot.core.contracts import Goal, Person, Snapshot
from agribot.core.vocabulary import NEAR_ACTIVITIES, Mode
from agribot.navigation.route import RouteConfig, RouteKeeper
from behaviours import keys
from behaviours.arbitration import ArbiterState, NavReport, arbitrate
from behaviours.facing import Facing, sweep_blocked, turn_rate, worker_bearing

#: ``planner(start_xy, goal_xy, avoid=people_xy) -> path (N, 2) | None`` (world [m]); a planner
#: may set ``last_failure`` (str) to say why it found nothing (agribot.navigation.planner).
Planner = Callable[..., "np.ndarray | None"]
#: world points (N, 2) [m] -> distance to the nearest static obstacle (N,) [m]
ClearanceMap = Callable[[np.ndarray], np.ndarray]


def straight_line_planner(start: tuple[float, float], goal: tuple[float, float],
                          avoid: tuple[tuple[float, float], ...] = ()) -> np.ndarray:  # fmt: skip
    """The simplest planner: a straight segment, blind to the map and to ``avoid``."""
    return np.array([start, goal], dtype=float)


def people_in_world(snap: Snapshot) -> list[tuple[float, float]]:
    """World positions [m] of the people in this snapshot (robot frame -> world by the pose)."""
    return [frames.robot_to_world(p.x, p.y, snap.pose) for p in snap.people]


@dataclass(frozen=True)
class TreeConfig:
    """Everything the behaviours need from the mission."""

    robot_length: float = 1.2
    following: Following = Following()
    safety: Safety = Safety()
    navigation: Navigation = Navigation()
    planner: Planner = straight_line_planner
    clearance: ClearanceMap | None = None  # the map's obstacle distance (EmergencyRetreat)
    robot_width: float = 0.7  # [m]
    facing: Facing = Facing()  # holding for the locked worker: turn to face her
    authority: Authority = Authority()  # who may command: takeover, identity check
    namespace: str = keys.NAMESPACE  # blackboard namespace of this tree (one per tree)


def _client(behaviour: py_trees.behaviour.Behaviour, read: tuple[str, ...], write: tuple[str, ...] = (),
            namespace: str = keys.NAMESPACE) -> py_trees.blackboard.Client:  # fmt: skip
    bb = behaviour.attach_blackboard_client(name=behaviour.name, namespace=namespace)
    for k in read:
        bb.register_key(key=k, access=Access.READ)
    for k in write:
        bb.register_key(key=k, access=Access.WRITE)
    return bb


class ModeArbiter(py_trees.behaviour.Behaviour):
    """Applies this tick's events and commands to the mode: the pure
    :func:`behaviours.arbitration.arbitrate` on the tables of :mod:`behaviours.transitions`
    (who is obeyed: that module's docstring). Reads the snapshot and the navigation
    behaviour's status, writes mode, lock, navigation start and this tick's decisions."""

    def __init__(self, name: str = "ModeArbiter", authority: Authority | None = None,
                 namespace: str = keys.NAMESPACE) -> None:  # fmt: skip
        super().__init__(name)
        self.authority = authority or Authority()
        self.bb = _client(self, (keys.SNAPSHOT, keys.NAV_STATUS, keys.NAV_REASON),
                          (keys.MODE, keys.LOCKED_ID, keys.NAV_START, keys.DECISIONS), namespace)  # fmt: skip
        self.bb.mode = Mode.IDLE
        self.bb.locked_id = None
        self.bb.nav_start = None
        self.bb.decisions = []
        self.vacated_at: float | None = None  # [s] when the last worker was lost (not unlocked)
        self.missing_since: float | None = None  # [s] since when the locked worker's track is gone

    def update(self) -> Status:
        bb = self.bb
        state = ArbiterState(bb.mode, bb.locked_id, bb.nav_start, self.vacated_at, self.missing_since)
        nav = NavReport(bb.get(keys.NAV_STATUS) if bb.exists(keys.NAV_STATUS) else "",
                        bb.get(keys.NAV_REASON) if bb.exists(keys.NAV_REASON) else "")  # fmt: skip
        state, decisions = arbitrate(state, bb.snapshot, nav, self.authority)
        bb.mode, bb.locked_id, bb.nav_start = state.mode, state.locked, state.nav_start
        self.vacated_at, self.missing_since = state.vacated_at, state.missing_since
        bb.decisions = decisions
        return Status.SUCCESS


class Halt(py_trees.behaviour.Behaviour):
    """Action: stop the robot, saying why. ``status`` RUNNING keeps its siblings' state alive (a
    selector that succeeds stops every child, INVALID: a halt for a lost target is not the end
    of following)."""

    def __init__(self, reason: str, name: str | None = None, namespace: str = keys.NAMESPACE,
                 status: Status = Status.SUCCESS) -> None:  # fmt: skip
        super().__init__(name or f"Halt({reason})")
        self.reason, self.result = reason, status
        self.bb = _client(self, (), (keys.GOAL,), namespace)

    def update(self) -> Status:
        self.bb.goal = Goal("stop", self.reason)
        return self.result


WALKING_AWAY = 0.3  # [m/s] radial speed (Kalman) at which she is leaving the robot, not shifting her feet
HARVEST_EVIDENCE = 1.0  # [s] a harvest label held this long shows she was harvesting


class FollowTarget(py_trees.behaviour.Behaviour):
    """Action: follow the locked worker at the activity's distance (seed 000 Eq 15).

    The near goal is *held* once her transition or loading is recognised: at the stand-off the
    camera sees only part of her (hands and legs leave the image), so the recogniser's word
    there is weak evidence. It is released when a harvest or walking label holds for
    ``following.near_release_after`` seconds (she turned back to the crop, or walks on), or when
    she is more than ``following.near_hold_radius`` beyond the near stand-off and read harvesting or
    walking there, or that far beyond the nearest she has been since the hold began (a transition
    seen from the far goal is held while the robot approaches), or walks away faster than
    ``WALKING_AWAY``;
    "standing" or no label keeps it. A transition or loading label counts only within
    ``following.near_after_harvest`` seconds of a harvest label held ``HARVEST_EVIDENCE``, with
    no walking held as long since -- a walking label, or her track's Kalman radial speed beyond
    ``WALKING_AWAY`` (the recogniser may read a walk as standing) (seed 000's cycle is harvest -> transition -> load: a
    worker who walks up, or walks on and stands, is not loading). RUNNING while
    following; FAILURE when the target is lost (no fresh following point), so a sibling can halt.
    """

    def __init__(self, config: TreeConfig) -> None:
        super().__init__("FollowTarget")
        self.config = config
        self.bb = _client(self, (keys.SNAPSHOT, keys.LOCKED_ID), (keys.GOAL,), config.namespace)
        self.near_held = False
        self._closest = math.inf  # [m] the nearest she has been since the near goal was held
        self._release_since: float | None = None
        self._last_harvest = -math.inf  # [s] the last tick of a harvest label held HARVEST_EVIDENCE
        self._harvest_since: float | None = None
        self._walking_since: float | None = None

    def terminate(self, new_status: Status) -> None:
        """Leaving follow mode (INVALID: the mode guard pre-empted it) forgets the hold and the
        harvest evidence; a momentary FAILURE (target lost for a tick) keeps them."""
        if new_status is Status.INVALID:
            self.near_held, self._release_since, self._last_harvest, self._harvest_since = False, None, -math.inf, None
            self._walking_since = None

    def _evidence(self, snap: Snapshot, person: Person | None) -> None:
        """Track the recognised labels every tick, target seen or not: when a run of harvest or
        walking labels began (``_release_since``), and the last tick of a harvest label held
        ``HARVEST_EVIDENCE`` (``_last_harvest``), which walking held as long -- a walking label or
        the locked ``person``'s radial speed beyond ``WALKING_AWAY`` -- cancels."""
        act = snap.locked_activity
        if act is not None and (act.startswith("harvest_") or act == "walking"):
            self._release_since = snap.t if self._release_since is None else self._release_since
        else:
            self._release_since = None
        if act is not None and act.startswith("harvest_"):
            self._harvest_since = snap.t if self._harvest_since is None else self._harvest_since
            if snap.t - self._harvest_since >= HARVEST_EVIDENCE - 1e-9:  # a flicker is no evidence
                self._last_harvest = snap.t
        else:
            self._harvest_since = None
        moving = person is not None and abs(person.radial_speed) > WALKING_AWAY  # her track walks, whatever the label
        if act == "walking" or moving:
            self._walking_since = snap.t if self._walking_since is None else self._walking_since
            if snap.t - self._walking_since >= HARVEST_EVIDENCE - 1e-9:
                self._last_harvest = -math.inf  # she walked on since she picked: a new spot, not a load
        else:
            self._walking_since = None

    def _hold_near(self, snap: Snapshot, distance: float, radial_speed: float) -> bool:
        """Whether the near goal stays (see the class docstring); updates the hold's state."""
        f, act = self.config.following, snap.locked_activity
        plausible = f.near_after_harvest <= 0.0 or snap.t - self._last_harvest <= f.near_after_harvest
        self._closest = min(self._closest, distance) if self.near_held else distance
        if act in NEAR_ACTIVITIES and plausible:
            self.near_held = True
        elif self.near_held:
            # "Beyond the stand-off" counts from the nearest she has been since the hold began: a
            # transition seen at the far goal is held while the robot approaches and she is read
            # standing (eval seed 124200: a loading misread as standing) -- but not once a harvest or
            # walking label comes there, where the whole of her is in view (eval seed 125076: a
            # misread transition pulled the robot in, then it backed off as she turned to load).
            near_stand_off = f.near_offset + self.config.robot_length / 2.0
            beyond = distance > near_stand_off + f.near_hold_radius
            walked_away = (distance > max(near_stand_off, self._closest) + f.near_hold_radius
                           or (beyond and self._release_since is not None) or radial_speed > WALKING_AWAY)
            turned_back = self._release_since is not None and snap.t - self._release_since >= f.near_release_after
            self.near_held = not (walked_away or turned_back)
        return self.near_held

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        person = snap.person(self.bb.locked_id)
        self._evidence(snap, person)
        if person is None or not person.target_ok:
            return Status.FAILURE
        cfg = self.config
        held = self._hold_near(snap, math.hypot(person.x, person.y), person.radial_speed)
        activity = "loading" if held else (None if snap.locked_activity in NEAR_ACTIVITIES else snap.locked_activity)
        d_goal = follow_distance_goal(activity, cfg.robot_length, cfg.following)
        held_note = "" if activity == snap.locked_activity else (", near goal held" if held else ", not after harvest")
        why = f"following at {d_goal:.1f} m ({snap.locked_activity}{held_note})"
        # Backing off to the far goal only once she is surely picking again (the release held).
        sure = self._release_since is not None and snap.t - self._release_since >= cfg.following.near_release_after
        self.bb.goal = Goal("follow", why, target=(person.x, person.y), d_goal=d_goal,
                            radial_speed=person.radial_speed,
                            may_reverse=sure and not held and cfg.following.back_off_after_loading)  # fmt: skip
        return Status.RUNNING  # RUNNING keeps the hold's state from tick to tick (no initialise)


BACK_OUT = 0.3  # [m] beyond min_gap + perception_margin that navigation backs away from someone in front


class NavigateTo(py_trees.behaviour.Behaviour):
    """Action: drive to a site (or the navigation start) along the planner's path.

    The route logic (progress, giving way to and replanning round people on the path,
    "unreachable" after ``navigation.blocked_timeout`` seconds without progress) is
    :class:`agribot.navigation.route.RouteKeeper`. Writes ``nav_status`` (``running``,
    ``waiting``, ``arrived`` or ``unreachable``) and ``nav_reason`` (why, for the event log).
    """

    def __init__(self, destination: str, config: TreeConfig) -> None:
        super().__init__(f"NavigateTo({destination})")
        self.destination, self.config = destination, config
        self.bb = _client(self, (keys.SNAPSHOT, keys.NAV_START), (keys.GOAL, keys.NAV_STATUS, keys.NAV_REASON),
                          config.namespace)
        self.route: RouteKeeper | None = None

    def _goal_xy(self, snap: Snapshot) -> tuple[float, float] | None:
        if self.destination == "nav_start":
            return self.bb.nav_start
        site = snap.target_site
        return snap.sites.get(site) if site is not None else None

    def initialise(self) -> None:
        snap: Snapshot = self.bb.snapshot
        goal = self._goal_xy(snap)
        self.route = None
        if goal is not None:
            nav, s = self.config.navigation, self.config.safety
            keep_out = self.config.robot_width / 2.0 + s.min_gap + s.perception_margin + 0.05
            cfg = RouteConfig(arrival_tolerance=nav.arrival_tolerance, blocked_timeout=nav.blocked_timeout,
                              replan_period=nav.replan_period, give_way=nav.give_way,
                              person_keep_out=keep_out)  # fmt: skip
            self.route = RouteKeeper(self.config.planner, goal, cfg)
            self.route.start(snap.t, (snap.pose[0], snap.pose[1]), people_in_world(snap))

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        if self.route is None:
            self.bb.nav_status, self.bb.nav_reason = "unreachable", f"no {self.destination} to go to"
            self.bb.goal = Goal("stop", f"no {self.destination} to go to")
            return Status.SUCCESS
        step = self.route.update(snap.t, (snap.pose[0], snap.pose[1]), people_in_world(snap))
        self.bb.nav_status, self.bb.nav_reason = step.status, step.reason
        back = self._back_out(snap) if step.status in ("running", "waiting") else None
        if back is not None:
            self.bb.goal = back
            return Status.RUNNING
        if step.status == "arrived":
            self.bb.goal = Goal("stop", f"arrived at {self.destination}")
            return Status.SUCCESS
        if step.status == "unreachable":
            self.bb.goal = Goal("stop", f"{self.destination} unreachable: {step.reason}")
            return Status.SUCCESS
        if step.status == "waiting":
            self.bb.goal = Goal("stop", f"to {self.destination}: {step.reason}", path=step.path)
            return Status.RUNNING
        self.bb.goal = Goal("navigate", f"to {self.destination} ({step.reason})", path=step.path)
        return Status.RUNNING

    def _back_out(self, snap: Snapshot) -> Goal | None:
        """Reverse straight at ``retreat_speed`` while someone stands closer than ``BACK_OUT``
        [m] in front of the robot (she was loading at the stand-off when she sent it away: it
        cannot turn without sweeping a corner into her), if the way back is clear."""
        s, half_l = self.config.safety, self.config.robot_length / 2.0
        front = [p for p in snap.people if p.x > half_l and abs(p.y) < self.config.robot_width / 2.0 + s.min_gap
                 and p.x - half_l < s.min_gap + s.perception_margin + BACK_OUT]  # fmt: skip
        if not front:
            return None
        nearest = min(front, key=lambda p: p.x)
        if straight_move_blocked(snap, -s.retreat_speed, nearest.track_id, self.config, BACK_OUT) is not None:
            return None
        return Goal("velocity", f"to {self.destination}: backing away from the person in front before turning",
                    v=-s.retreat_speed, w=0.0)  # fmt: skip

    def terminate(self, new_status: Status) -> None:
        if new_status is Status.INVALID:
            self.route = None


class EmergencyRetreat(py_trees.behaviour.Behaviour):
    """Action in the latched emergency stop: halt, then back away from anyone too close.

    Moves straight (the governor allows no turning in the emergency stop) away from the
    nearest person closer than ``estop_clearance``, at ``retreat_speed``. Before moving it
    checks the next ``RETREAT_CHECK`` metres of that motion: no other person may lie on
    that side within ``estop_clearance``, and with a map (``TreeConfig.clearance``) the
    robot's outline must keep ``obstacle_margin`` from every static obstacle (or at least
    not get closer than it already is). If the preferred direction fails the other one is
    tried; if both fail it holds still. Then holds until the deliberate reset.
    """

    RETREAT_CHECK = 1.0  # [m] of straight motion checked ahead of the retreat

    def __init__(self, config: TreeConfig) -> None:
        super().__init__("EmergencyRetreat")
        self.config = config
        self.bb = _client(self, (keys.SNAPSHOT,), (keys.GOAL,), config.namespace)

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        s = self.config.safety
        front = self.config.robot_length / 2.0
        close = [p for p in snap.people if math.hypot(max(abs(p.x) - front, 0.0), p.y) < s.estop_clearance]
        if not close:
            self.bb.goal = Goal("stop", "emergency stop latched")
            return Status.RUNNING
        nearest = min(close, key=lambda p: math.hypot(p.x, p.y))
        preferred = -s.retreat_speed if nearest.x >= 0 else s.retreat_speed
        for v in (preferred, -preferred):
            why = self._blocked(snap, v, nearest.track_id)
            if why is None:
                self.bb.goal = Goal("velocity", "emergency stop: moving away from people", v=v, w=0.0)
                return Status.RUNNING
        self.bb.goal = Goal("stop", f"emergency stop: holding, no safe way away ({why})")
        return Status.RUNNING

    def _blocked(self, snap: Snapshot, v: float, nearest: int) -> str | None:
        """Why moving straight at ``v`` [m/s] is unsafe, or None."""
        return straight_move_blocked(snap, v, nearest, self.config, self.RETREAT_CHECK)


def straight_move_blocked(snap: Snapshot, v: float, nearest: int, config: TreeConfig, check: float) -> str | None:
    """Why moving straight at ``v`` [m/s], away from person ``nearest``, for ``check`` metres is
    unsafe, or None: another person on that side within ``estop_clearance + check``, moving
    towards ``nearest``, or (with a map) closer to a static obstacle than ``obstacle_margin``."""
    s, half_l = config.safety, config.robot_length / 2.0
    sign = 1.0 if v > 0 else -1.0
    for p in snap.people:
        ahead = sign * p.x - half_l  # [m] in front of the moving end
        if p.track_id != nearest and ahead > -half_l and math.hypot(max(ahead, 0.0), p.y) < (
                s.estop_clearance + check):  # fmt: skip
            return "a person on that side"
    if sign * nearest_x(snap, nearest) > 0:
        return "it would approach the person"
    if config.clearance is None:
        return None
    now = float(config.clearance(_outline(config, snap.pose, 0.0)).min())
    after = float(config.clearance(_outline(config, snap.pose, sign * check)).min())
    if after < min(s.obstacle_margin, now):
        return "an obstacle on that side"
    return None


def _outline(config: TreeConfig, pose: tuple[float, float, float], shift: float) -> np.ndarray:
    """World points (N, 2) on the robot's outline after moving ``shift`` [m] straight."""
    hl, hw = config.robot_length / 2.0, config.robot_width / 2.0
    xs = np.linspace(-hl, hl, 7) + shift
    ys = np.linspace(-hw, hw, 4)
    local = np.concatenate([np.stack([xs, np.full_like(xs, hw)], 1), np.stack([xs, np.full_like(xs, -hw)], 1),
                            np.stack([np.full_like(ys, hl + shift), ys], 1),
                            np.stack([np.full_like(ys, -hl + shift), ys], 1)])  # fmt: skip
    return np.stack(frames.robot_to_world(local[:, 0], local[:, 1], pose), 1)


def nearest_x(snap: Snapshot, track_id: int) -> float:
    """Robot-frame X [m] of a person in the snapshot (0 if absent)."""
    p = snap.person(track_id)
    return p.x if p is not None else 0.0


SEARCH_AFTER = 1.0  # [s] out of sight before the robot starts looking for her
SEARCH_RATE = 0.3  # [rad/s] of the search sweep
SEARCH_LOOKAHEAD = 1.0  # [s] of the sweep checked against people and boxes each tick


class HoldForWorker(py_trees.behaviour.Behaviour):
    """Action while the robot waits, locked, for the worker's next gesture (``locked``, ``pause``).

    It stays where it is and turns in place to face the locked worker (``behaviours.facing``:
    yaw only, bounded rate, hysteresis), so her arms are inside the camera image; a turn whose
    swept outline would come too close to a person or a solid box is not made. Only the locked
    worker is ever turned to. When she has been out of sight ``SEARCH_AFTER`` seconds and the
    robot already faces where she was last tracked, it sweeps slowly on (``SEARCH_RATE``, the
    same safety check) to look for her: re-identification then gives her lock a new track. It
    keeps RUNNING while its mode lasts, so the turn's hysteresis state survives from tick to tick.
    """

    def __init__(self, config: TreeConfig, waiting: str = "waiting for the locked worker",
                 name: str = "HoldForWorker") -> None:  # fmt: skip
        super().__init__(name)
        self.config, self.waiting = config, waiting
        self.bb = _client(self, (keys.SNAPSHOT, keys.LOCKED_ID), (keys.GOAL,), config.namespace)
        self.turning = False
        self._unseen_since: float | None = None  # [s] since when she is not in view
        self._search_dir = 1.0

    def initialise(self) -> None:
        self.turning, self._unseen_since = False, None

    def _search(self, snap: Snapshot, where: tuple[float, float] | None) -> float:
        """Turn-to-search: the yaw rate [rad/s] of a slow sweep once she has been out of sight
        ``SEARCH_AFTER`` seconds and the robot already faces where she was (0: no search)."""
        if snap.person(self.bb.locked_id) is not None:
            self._unseen_since = None
            return 0.0
        self._unseen_since = snap.t if self._unseen_since is None else self._unseen_since
        if snap.t - self._unseen_since < SEARCH_AFTER:
            return 0.0
        if where is not None and abs(where[0]) > self.config.facing.stop:
            self._search_dir = 1.0 if where[0] > 0 else -1.0  # first face where she was
            return 0.0
        return self._search_dir * SEARCH_RATE

    def update(self) -> Status:
        snap: Snapshot = self.bb.snapshot
        c = self.config
        where = worker_bearing(snap, self.bb.locked_id)
        w = turn_rate(where[0], where[1], self.turning, c.facing) if where is not None else 0.0
        self.turning = False
        searching = False
        if w == 0.0 and self.bb.locked_id is not None:
            w = self._search(snap, where)
            searching = w != 0.0
        if w == 0.0:
            self.bb.goal = Goal("stop", self.waiting)
            return Status.RUNNING
        bearing = w * SEARCH_LOOKAHEAD if searching else where[0]  # type: ignore[index]
        why = sweep_blocked(snap, bearing, c.robot_length, c.robot_width, c.safety, c.clearance)
        if why is not None:
            self.bb.goal = Goal("stop", f"{self.waiting}; not turning to her: {why}")
            return Status.RUNNING
        self.turning = not searching
        what = "turning to look for her" if searching else f"turning to face her ({math.degrees(bearing):+.0f} deg)"
        self.bb.goal = Goal("velocity", f"{self.waiting}; {what}", v=0.0, w=w)
        return Status.RUNNING
