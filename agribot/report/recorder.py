"""Records a simulated run against its ground truth: per-tick series, the figures the report
needs and the ground-truth events.

``events.jsonl`` (one JSON object per line, in time order) is one list: the robot stack's
event log (:mod:`agribot.stack.events`: commands accepted/ignored, locks released/reacquired,
plans, mode changes, safety rules) writes a tick's decisions first, then this recorder appends
what only the simulator knows: ``identity_switch`` (track, from, to, locked: a confirmed
track's detections now come from a different real person than before), ``locked_split``,
``collision``, ``violation`` and ``failure``. Ground truth (who a track really is, true
distances) is used here only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agribot.control.monitor import MOVING, SWEEP_ARM
from agribot.control.safety import SafeCommand, outline_distance
from agribot.core import frames
from agribot.core.contracts import Decision, Goal, Snapshot
from agribot.core.skeleton import ARM_JOINTS
from agribot.core.vocabulary import Mode, command_spec, is_command, mode_spec
from agribot.mission import Mission
from agribot.perception.tracking import PersonTracker, rejoin_eligible
from agribot.sim.simulator import Simulator


@dataclass
class Series:
    """Per-tick columns (lists while running, numpy arrays after :meth:`Recorder.finish`)."""

    t: list[float] = field(default_factory=list)
    x: list[float] = field(default_factory=list)
    y: list[float] = field(default_factory=list)
    heading: list[float] = field(default_factory=list)
    v: list[float] = field(default_factory=list)
    w: list[float] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    locked_worker: list[str] = field(default_factory=list)  # "" when nobody
    distance: list[float] = field(default_factory=list)  # robot centre -> locked worker [m]
    d_goal: list[float] = field(default_factory=list)  # NaN unless following
    activity_true: list[str] = field(default_factory=list)
    activity_seen: list[str] = field(default_factory=list)
    min_gap: list[float] = field(default_factory=list)  # robot outline -> nearest person [m]
    clearance: list[float] = field(default_factory=list)  # robot outline -> nearest solid box [m]
    workers: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    followed: list[str] = field(default_factory=list)  # who the locked track saw while following ("" else)
    governed: list[str] = field(default_factory=list)  # the governor's first rule that changed the command, else
    #   the ceiling that cut the smoothed one ("ceiling: ..."), else ""


ARMS = sorted(ARM_JOINTS)  # the joints a gesture is read from: both shoulders, elbows and wrists
HOLD_FROM, HOLD_S = 0.3, 2.0  # [s] the part of a gesture (after its onset) whose view is judged
SPLIT_WINDOW = 10.0  # [s] after a lost lock in which the worker reappearing on a new track is a split
SPLIT_HITS = 5  # her detections on another track before it counts as a split (not a ghost of noise)


class Recorder:
    """Collects one run's series and events."""

    def __init__(self, mission: Mission, sim: Simulator, events: list[dict[str, Any]] | None = None) -> None:
        """``events``: the run's event list, shared with the stack's event log (a new one by default)."""
        self.mission, self.sim = mission, sim
        self.series = Series(workers={w.id: [] for w in mission.workers})
        self.events: list[dict[str, Any]] = [] if events is None else events
        self._colliding = False
        self.nearest_person_x = math.inf  # robot-frame X [m] of the nearest person at the last tick
        self._gesture: dict[str, tuple[str, float]] = {}  # worker -> (true gesture, its onset [s])
        self.command_latencies: list[float] = []  # [s] true gesture onset -> command obeyed
        self.latency_by_command: dict[str, list[float]] = {}  # the same, per command
        self.nav_start: tuple[float, float] | None = None
        self.accepted_from_others = 0  # commands obeyed from someone other than the lock owner
        self.obeyed_from_others_now = 0  # ... in the last recorded tick (for the invariant monitor)
        self._lock_owner = ""
        self.wall_time = 0.0
        #: (t [s], mode, planned path (N, 2) [m]); the runner shares the stack event log's list
        self.plans: list[tuple[float, str, np.ndarray]] = []
        self.identity_switches = 0  # a confirmed track's detections changed real person
        self.locked_switches = 0  # ... of the locked track
        self._track_person: dict[int, int] = {}
        #: (worker, gesture, onset [s], end [s]) of every true command-vocabulary gesture performed
        self.gesture_episodes: list[tuple[str, str, float, float]] = []
        #: (worker, onset [s]) of each episode -> whether the image held her arms through the hold
        #: (:meth:`_close_episode`): a gesture out of the image measures the lens, not the recognisers
        self.arms_in_view: dict[tuple[str, float], bool] = {}
        self._arms: dict[str, list[np.ndarray]] = {}  # worker -> (6,) in-image masks of the hold so far
        self.locked_splits = 0  # the locked worker seen on a new track (count_locked_splits)
        self.locked_splits_healed = 0  # ... on a young track the tracker merged back into hers in time
        self._split_person, self._split_tracks, self._split_until = -1, set[int](), math.inf
        self._split_hits: dict[int, int] = {}
        self._split_pending: dict[int, float] = {}  # her young track -> when it reached SPLIT_HITS [s]

    def worker_of(self, tracker: PersonTracker, track_id: int | None) -> str:
        """The worker (ground truth) behind a track, "" for none or unknown."""
        tr = tracker.tracks.get(track_id) if track_id is not None else None
        if tr is None or tr.person < 0:
            return ""
        return self.mission.workers[tr.person].id

    def tick(self, snap: Snapshot, mode: Mode, goal: Goal, decisions: list[Decision],
             locked: int | None, safe: SafeCommand, tracker: PersonTracker, ceiling_cut: str = "") -> None:  # fmt: skip
        """Record the tick at ``snap.t`` (before the simulator steps): who really gave the
        commands obeyed, identity switches and splits, the true gaps and collisions, the series."""
        s, truth, m = self.series, self.sim.truth, self.mission
        r = truth.robot
        t = round(snap.t, 6)
        locked_worker = self.worker_of(tracker, locked)
        self.count_commands(t, decisions, tracker)
        self.count_identity_switches(t, tracker, locked)
        self.count_locked_splits(t, tracker, locked, decisions)
        followed = ""
        if mode_spec(mode).follows_locked_worker and locked is not None and locked in tracker.tracks:
            lp = tracker.tracks[locked].last_person
            followed = m.workers[lp].id if lp >= 0 else ""
        s.followed.append(followed)
        gaps = self.true_gaps(t)
        clearance = self.sim.robot_clearance()
        colliding = clearance <= 0.0 or (bool(gaps) and min(gaps) <= 0.0)
        if colliding and not self._colliding:
            # the robot stood still (its last command below MOVING) and a person walked into it
            still = clearance > 0.0 and (not s.v or (abs(s.v[-1]) < MOVING and SWEEP_ARM * abs(s.w[-1]) < MOVING))
            self.events.append({"t": t, "type": "collision", "clearance": round(clearance, 3),
                                "min_gap": round(min(gaps), 3) if gaps else None,
                                "robot_still": still})  # fmt: skip
        self._colliding = colliding

        idx = next((i for i, w in enumerate(m.workers) if w.id == locked_worker), None)
        if idx is not None:
            lw = truth.workers[idx]
            hx, hy = (lw.joints[11, :2] + lw.joints[12, :2]) / 2.0
            dist = math.hypot(hx - r.x, hy - r.y)
            act = lw.activity
        else:
            dist, act = math.nan, ""
        s.t.append(t)
        s.x.append(r.x)
        s.y.append(r.y)
        s.heading.append(r.heading)
        s.v.append(safe.v)
        s.w.append(safe.w)
        s.mode.append(mode.value)
        s.locked_worker.append(locked_worker)
        s.distance.append(dist)
        s.d_goal.append(goal.d_goal if goal.kind == "follow" and goal.d_goal else math.nan)
        s.activity_true.append(act)
        s.activity_seen.append(snap.locked_activity or "")
        s.min_gap.append(min(gaps) if gaps else math.inf)
        s.clearance.append(clearance)
        s.governed.append(safe.interventions[0] if safe.interventions else ceiling_cut)

    def count_commands(self, t: float, decisions: list[Decision], tracker: PersonTracker) -> None:
        """Who really made each obeyed gesture: the latency from its true onset [s], and the
        commands obeyed from anyone but the lock owner (the emergency stop is anyone's to give)."""
        self.obeyed_from_others_now = 0
        for d in decisions:
            if not is_command(d.command):  # release, reacquire, reset, arrived: no gesture behind them
                continue
            giver = command_spec(d.command).given_by
            performer = self._performer(tracker, d.track_id)
            if d.accepted and performer in self._gesture:
                label, onset = self._gesture[performer]
                if label == d.gesture:
                    self.command_latencies.append(round(t - onset, 6))
                    self.latency_by_command.setdefault(d.command, []).append(round(t - onset, 6))
            if d.accepted and giver == "whoever_waves":  # lock: she owns the lock now
                self._lock_owner = performer
            elif d.accepted and giver != "anyone" and performer != self._lock_owner:
                self.accepted_from_others += 1
                self.obeyed_from_others_now += 1

    def true_gaps(self, t: float) -> list[float]:
        """Each worker's true gap [m] to the robot's outline; records her hip track and the
        gestures she performs, and the robot-frame X [m] of the nearest (for the safety monitor)."""
        truth, m = self.sim.truth, self.mission
        r = truth.robot
        gaps, xs = [], []
        for w in truth.workers:
            if self._gesture.get(w.worker, ("",))[0] != w.gesture:
                prev = self._gesture.get(w.worker)
                if prev is not None and prev[0] not in ("standing", "walking"):
                    self._close_episode(w.worker, prev[0], prev[1], t)
                self._gesture[w.worker] = (w.gesture, t)
                self._arms[w.worker] = []
            label, onset = self._gesture[w.worker]
            if label not in ("standing", "walking") and onset + HOLD_FROM <= t < onset + HOLD_FROM + HOLD_S:
                pose = (r.x, r.y, r.heading)
                self._arms[w.worker].append(self.sim.camera.in_image(w.joints, pose, self.sim.occluders)[ARMS])
            hx, hy = (w.joints[11, :2] + w.joints[12, :2]) / 2.0
            self.series.workers[w.worker].append((float(hx), float(hy)))
            fx, fy = frames.world_to_robot(hx, hy, (r.x, r.y, r.heading))
            gaps.append(outline_distance(fx, fy, m.robot.length, m.robot.width))
            xs.append(fx)
        self.nearest_person_x = xs[int(np.argmin(gaps))] if gaps else math.inf
        return gaps

    def count_identity_switches(self, t: float, tracker: PersonTracker, locked: int | None) -> None:
        """Identity switches: a confirmed track detected this tick whose real person (the
        simulator's ground truth of its latest detection) differs from its previous one."""
        for tr in tracker.confirmed():
            if abs(tr.last_seen - t) > 1e-6 or tr.last_person < 0:  # not detected this tick
                continue
            before = self._track_person.get(tr.id)
            if before is not None and before != tr.last_person:
                self.identity_switches += 1
                is_locked = tr.id == locked
                self.locked_switches += int(is_locked)
                self.events.append({"t": t, "type": "identity_switch", "track": tr.id,
                                    "from": self.mission.workers[before].id,
                                    "to": self.mission.workers[tr.last_person].id, "locked": is_locked})  # fmt: skip
            self._track_person[tr.id] = tr.last_person

    def count_locked_splits(self, t: float, tracker: PersonTracker, locked: int | None,
                            decisions: list[Decision]) -> None:  # fmt: skip
        """Splits of the locked worker's track: while she is locked, or within ``SPLIT_WINDOW``
        seconds after her lock was lost, she (truth) is detected ``SPLIT_HITS`` times on a confirmed
        track that is not the locked one (she moved to a new track, or came back as a stranger).

        Such a track the tracker may still merge back into the kept (locked) one
        (:func:`agribot.perception.tracking.rejoin_eligible`: young, or its clothes not yet seen for
        long) is pending: merged into hers (``tracker.rejoined``) it is ``locked_splits_healed`` -- her
        first detections after a long absence, at the image's edge or hidden to the chest behind a
        row, carried no clothing descriptor, and the lock never left her track --; still apart when
        no longer eligible, or gone unmerged, it is a split."""
        self._settle_pending_splits(t, tracker)
        if any(d.command == "lock" and d.accepted for d in decisions) and locked in tracker.tracks:
            self._split_person = tracker.tracks[locked].last_person
            self._split_tracks, self._split_hits = {locked}, {}
            self._split_until = math.inf
        elif any(d.command == "release" for d in decisions):
            self._split_until = t + SPLIT_WINDOW
        elif locked is None and math.isinf(self._split_until):
            self._split_person = -1  # unlocked by her own command: nothing to split
        if self._split_person < 0 or t > self._split_until:
            return
        for tr in tracker.confirmed():
            seen_now = abs(tr.last_seen - t) < 1e-6
            if seen_now and tr.last_person == self._split_person and tr.id not in self._split_tracks:
                self._split_hits[tr.id] = self._split_hits.get(tr.id, 0) + 1
                if self._split_hits[tr.id] < SPLIT_HITS:
                    continue  # a ghost track of a few noisy detections is not her moving over
                self._split_tracks.add(tr.id)
                if locked is not None and locked in tracker.tracks and rejoin_eligible(tr, t):
                    self._split_pending[tr.id] = t  # the tracker may still merge it into hers
                    continue
                self._count_split(t, tr.id)

    def _count_split(self, t: float, track: int) -> None:
        self.locked_splits += 1
        self.events.append({"t": t, "type": "locked_split", "track": track,
                            "worker": self.mission.workers[self._split_person].id})  # fmt: skip

    def _settle_pending_splits(self, t: float, tracker: PersonTracker) -> None:
        """Pending splits merged into the locked track since last tick are healed; those no longer
        ``rejoin_eligible`` or gone unmerged are splits (still pending at the end: :meth:`finish`)."""
        if not self._split_pending:
            return
        merged = {yid for _, yid in tracker.rejoined}
        for yid, since in list(self._split_pending.items()):
            young = tracker.tracks.get(yid)
            if yid in merged:
                self.locked_splits_healed += 1
                self.events.append({"t": t, "type": "locked_split_healed", "track": yid})
            elif young is None or not rejoin_eligible(young, t):
                self._count_split(since, yid)
            else:
                continue
            del self._split_pending[yid]

    def violation(self, t: float, invariants: list[str]) -> None:
        """Log safety invariants broken at ``t`` (see :mod:`agribot.control.monitor`)."""
        self.events.append({"t": round(t, 6), "type": "violation", "invariants": invariants})

    def failure(self, t: float, exc: BaseException) -> None:
        """Log the exception that ended the run; the robot was commanded to stop."""
        self.events.append({"t": round(t, 6), "type": "failure", "error": f"{type(exc).__name__}: {exc}",
                            "action": "stop commanded, run ended"})  # fmt: skip

    def _performer(self, tracker: PersonTracker, track_id: int) -> str:
        """Who really made the gesture behind a command: the track's latest detection."""
        tr = tracker.tracks.get(track_id)
        if tr is None or tr.last_person < 0:
            return ""
        return self.mission.workers[tr.last_person].id

    def _close_episode(self, worker: str, label: str, onset: float, end: float) -> None:
        """Append a finished gesture episode and judge its view: in view when every arm joint
        (shoulders, elbows, wrists) was inside the image, and not behind a crop row or obstacle,
        on at least half the ticks of the hold (the gesture eval's rule,
        :func:`models.gesture.evaluate.gesture_in_view`, with the world's occluders)."""
        self.gesture_episodes.append((worker, label, onset, end))
        masks = self._arms.pop(worker, [])
        self.arms_in_view[(worker, onset)] = bool((np.mean(masks, axis=0) >= 0.5).all()) if masks else True

    def finish(self) -> None:
        """Freeze the series into numpy arrays (and close the gestures still being performed)."""
        end = float(self.series.t[-1]) if len(self.series.t) else 0.0
        for yid, since in self._split_pending.items():  # the run ended before the tracker could merge it
            self._count_split(since, yid)
        self._split_pending = {}
        for worker, (label, onset) in self._gesture.items():
            if label not in ("standing", "walking"):
                self._close_episode(worker, label, onset, end)
        self._gesture = {}
        s = self.series
        for name in ("t", "x", "y", "heading", "v", "w", "distance", "d_goal", "min_gap", "clearance"):
            setattr(s, name, np.asarray(getattr(s, name), dtype=float))
