"""The steps of the robot stack between two stages (:class:`agribot.stack.RobotStack` runs them).

Each function is one step of design.md's data flow between two stages: a robot-frame skeleton
to a tracker observation, the tracks to the people the tree sees and the safety governor keeps
clear of, and the tree's goal to a (v, ω) command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from agribot.config.robot import Safety
from agribot.control.follow import FollowController
from agribot.control.path import PathTracker
from agribot.control.safety import PersonGap
from agribot.core import frames
from agribot.core.contracts import Decision, Goal, Person
from agribot.core.frames import heading_aligned  # noqa: F401 -- re-exported (the stack's gesture input)
from agribot.core.vocabulary import NEAR_ACTIVITIES, Mode, mode_spec
from agribot.navigation.localisation import PoseEstimate
from agribot.perception.geometry import following_point
from agribot.perception.identity import IdentityGuard
from agribot.perception.tracking import Observation, PersonTracker, robot_to_world, world_to_robot

SEEN_RECENTLY = 0.5  # [s] a track counts as "in view" for the tree this long after a detection
ANCHOR_CONFIDENCE = 0.5  # joints at least this confident anchor a detection for association
MIN_CLEAR_JOINTS = 3  # clearly seen joints whose median anchors a detection without clear legs
SAFETY_MEMORY = 3.0  # [s] the safety governor keeps people this long after they were last seen
RING_MERGE = 0.5  # [m] a safety-ring return this close to a known person is that person


def observation(skel: np.ndarray, method: str, pose: PoseEstimate, person: int = -1,
                appearance: np.ndarray | None = None) -> Observation | None:  # fmt: skip
    """A tracker observation from a robot-frame skeleton (17, 4), or None with nothing to go on.

    The following point (seed 000 Eq 14, ``method``) is what the robot drives to; association
    (and, with no legs to fuse, the track's position) uses the same point from clearly seen joints
    only (a hidden joint comes back at the leaf's depth), else the median of the clearly seen
    joints, at least :data:`MIN_CLEAR_JOINTS` of them (a bystander whose legs stand in a crop
    row: the point from the joints left, seen behind leaves at 0.2-0.5 confidence, put him up to
    0.45 m nearer than he was and jumped 0.15 m a tick, issue 14's near-people cap steps; the
    median is not pulled by one arm held out), else the point, else the mean of the visible
    joints (then there is nothing to drive to).
    ``person`` is the simulator's ground-truth index (-1 on a recording); ``appearance`` the
    detection's clothing descriptor (6,) for the identity guard, if any.
    """
    point = following_point(skel, method)
    sure = following_point(skel, method, ANCHOR_CONFIDENCE)
    clear = None if sure is not None else skel[(skel[:, 3] >= ANCHOR_CONFIDENCE) & np.isfinite(skel[:, :2]).all(1), :2]
    if sure is not None:
        anchor = sure[:2]
    elif clear is not None and len(clear) >= MIN_CLEAR_JOINTS:
        anchor = np.median(clear, axis=0)
    elif point is not None:
        anchor = point[:2]
    else:
        vis = skel[skel[:, 3] >= 0.3, :2]
        if len(vis) == 0:
            return None
        anchor = vis.mean(axis=0)
    return Observation(skel, point, robot_to_world(anchor, pose), person, appearance)


def people_in_view(tracker: PersonTracker, pose: PoseEstimate, t: float) -> list[Person]:
    """Confirmed tracks seen within ``SEEN_RECENTLY`` as the tree sees them: robot-frame x, y [m],
    whether the track is good enough to follow, and the radial speed [m/s] (+: moving away)."""
    people = []
    for tr in tracker.confirmed():
        if t - tr.last_seen <= SEEN_RECENTLY:
            x, y = world_to_robot(tr.position, pose)
            vx, vy = tr.velocity
            ux, uy = frames.unrotate(vx, vy, pose.heading)  # the track's world velocity, robot frame
            radial = (ux * x + uy * y) / max(math.hypot(x, y), 1e-6)
            people.append(Person(tr.id, float(x), float(y), tracker.target_ok(tr.id, t), float(radial)))
    return people


def remembered_people(tracker: PersonTracker, pose: PoseEstimate, t: float, people: list[Person],
                      ring: tuple[tuple[float, float], ...] = (), exclude: int | None = None,
                      ) -> list[tuple[float, float]]:  # fmt: skip
    """People the robot knows of but does not see now, robot frame (x, y) [m]: tracks lost within
    ``SAFETY_MEMORY`` where they were last tracked (a camera-only robot must not forget someone who
    stepped out of view); for every track not detected this tick (but ``exclude``, the locked
    worker, whose coasting the stack plans for itself) also where it was when last detected
    (someone who left the image may have stopped there, or walked on as predicted: the governor
    keeps clear of both; a bystander's velocity from his last, partial views at the image's edge
    carried his track along with the robot while he stood, 0.3 m from where he was, and the 360°
    ring's return cut the robot past its limit: eval seed 117023). That place is kept from the
    first tick the track goes undetected, where it coincides with the prediction, so it parts from
    it gradually instead of appearing at once (a threshold of 0.15 m apart made it appear 0.51 m
    from the robot's outline and stopped a creep in one tick: eval seed 118150). Then safety-ring
    returns (360°) not within ``RING_MERGE`` of anyone known: of a track's filtered position, or of
    where its body (the matched observation's anchor) was detected this tick while the track's
    point is no farther from the robot than the return (the governor keeps clear of the nearer of
    the two). The filter follows a point of the legs that can run ahead of the body while the ring
    sees the legs where they are: eval seed 132702, a worker turning to load, her point 0.44 m
    nearer in three ticks; her own return, 0.51 m from her track's point and 0.08 m from her
    detected body, was taken for a bystander 2.1 m ahead and cut the robot from 0.44 to 0.2 m/s
    in a tick. A return near a remembered place (a track not in view) likewise merges into it
    only while that place is no farther from the robot than the return: the ring sees him now, the
    memory guesses, and the governor keeps clear of the nearer. Merged always, the return stood in
    for him only once his memory ran out (``SAFETY_MEMORY`` after his last detection), 0.1 m
    nearer than the place remembered, and the braking envelope cut the robot past its limit
    (behaviour tune seed 88, a bystander beside the robot's front, out of the camera's view)."""
    seen = {p.track_id for p in people}
    nearby: list[tuple[float, float]] = []
    for tr in tracker.confirmed():
        if t - tr.last_seen > SAFETY_MEMORY:
            continue
        if tr.id not in seen:
            x, y = world_to_robot(tr.position, pose)
            nearby.append((float(x), float(y)))
        if tr.id != exclude and tr.last_seen < t and tr.seen_at is not None:
            x, y = world_to_robot(tr.seen_at, pose)
            nearby.append((float(x), float(y)))
    if not ring:
        return nearby
    known = [(p.x, p.y) for p in people]
    kept = list(nearby)  # remembered places: a return merges into one only if it is no farther than it
    bodies: list[tuple[float, float, float]] = []  # a body detected this tick (x, y) and its track's range [m]
    for p in people:
        tr = tracker.tracks.get(p.track_id)
        if tr is not None and tr.last_seen == t and tr.anchor is not None:
            ax, ay = world_to_robot(tr.anchor, pose)
            bodies.append((float(ax), float(ay), math.hypot(p.x, p.y)))
    for x, y in ring:
        r = math.hypot(x, y)
        near_body = any(math.hypot(x - bx, y - by) <= RING_MERGE and rng <= r for bx, by, rng in bodies)
        near_kept = any(math.hypot(x - kx, y - ky) <= RING_MERGE and math.hypot(kx, ky) <= r for kx, ky in kept)
        if not (near_body or near_kept) and all(math.hypot(x - kx, y - ky) > RING_MERGE for kx, ky in known):
            nearby.append((x, y))
            known.append((x, y))
    return nearby


#: [m/s] a track's radial speed towards the robot within this is noise, not an approach (a loading
#: worker standing at the robot: ±0.06 m/s, 5-95 %, on behaviour tune seeds; counted whole, it
#: parked the robot 6 mm farther from the loading stand-off on the median)
APPROACH_NOISE = 0.1


def person_gaps(people: list[Person], nearby: list[tuple[float, float]], mode: Mode, locked: int | None,
                activity: str | None, receding: float | None = None) -> list[PersonGap]:  # fmt: skip
    """Everyone the safety governor keeps clear of; the followed worker is marked (and, while she
    loads a crate, allowed the loading approach of seed 000 Eq 15). ``receding`` [m/s]: her speed
    away from the robot the near-people cap allows for (default: her track's Kalman radial speed;
    the stack passes :class:`RecedingAllowance`'s). Everyone tracked carries her own speed towards
    the robot beyond ``APPROACH_NOISE`` (``approach``, from the track's radial speed) for the
    braking envelope's plan."""
    following = mode_spec(mode).gaps == "following"  # the mode's safety gaps (ModeSpec.gaps)
    near = following and activity in NEAR_ACTIVITIES

    def away(p: Person) -> float:
        if not (following and p.track_id == locked):
            return 0.0
        return p.radial_speed if receding is None else receding

    def towards(p: Person) -> float:  # her own speed towards the robot, for the braking envelope's plan
        return max(-p.radial_speed - APPROACH_NOISE, 0.0) if math.isfinite(p.radial_speed) else 0.0

    gaps = [PersonGap(p.x, p.y, loading_approach=near and p.track_id == locked,
                      followed=following and p.track_id == locked, receding=away(p), approach=towards(p))
            for p in people]  # fmt: skip
    gaps += [PersonGap(x, y) for x, y in nearby]
    return gaps


@dataclass
class RecedingAllowance:
    """The followed worker's speed away from the robot [m/s] that the near-people cap allows for
    (:func:`agribot.control.safety.near_speed_for`): her Kalman radial speed when it rises, but
    falling no faster than ``decel`` [m/s²] when she slows or stops -- so the cap comes down at a
    rate the robot can drive (no one-tick cut from 1.2 to 0.5 m/s as she stops; the governor's
    braking envelope still keeps ``min_gap`` whatever this says). Zero when nobody is followed."""

    decel: float
    value: float = 0.0

    def update(self, radial: float | None, dt: float) -> float:
        if radial is None or not math.isfinite(radial):
            self.value = 0.0
            return 0.0
        radial = max(radial, 0.0)
        self.value = radial if radial >= self.value else max(radial, self.value - self.decel * max(dt, 0.0))
        return self.value

    def at_least(self, minimum: float) -> float:
        """The allowance [m/s] raised to ``minimum`` (while falling: see :func:`brakeable_allowance`)."""
        if math.isfinite(minimum) and minimum > self.value:
            self.value = minimum
        return self.value


def brakeable_allowance(gap: float, floor: float, s: Safety, decel: float) -> float:
    """The least receding allowance [m/s] whose near-people cap for the followed worker at outline
    ``gap`` [m] (:func:`agribot.control.safety.near_cap` on ``follow_near_speed`` plus the allowance,
    profile at ``decel`` [m/s²]) is still ``floor`` [m/s], the speed the robot comes down to braking
    one tick at its limit; 0 when the cap without it already is.

    Her allowance falls at its own deceleration while the cap's profile falls with the closing gap
    as well, so a robot riding the profile towards a worker who stops was cut past its limit (0.78
    to 0.63 m/s in a tick, behaviour eval seed 135198, her loading approach from 2.4 m). Held at
    this, the release is braked rather than cut; the braking envelope keeps her gap meanwhile."""
    if floor <= 0.0 or not (math.isfinite(gap) and math.isfinite(floor)):
        return 0.0
    room = gap - s.near_radius
    need = floor if room < 0.0 else math.sqrt(max(floor * floor - 2.0 * decel * room, 0.0))
    return max(need - s.follow_near_speed, 0.0)


def drive(goal: Goal, follow: FollowController, path: PathTracker, pose: PoseEstimate, dt: float,
          people: list[tuple[float, float]]) -> tuple[float, float]:  # fmt: skip
    """The (v [m/s], ω [rad/s]) the tree's goal asks for: follow (Eq 15-17), a path, a velocity, or stop."""
    if goal.kind == "follow" and goal.target is not None and goal.d_goal is not None:
        v, w, _ = follow.command(goal.target[0], goal.target[1], goal.d_goal, dt, goal.radial_speed, goal.may_reverse)
        return v, w
    follow.reset()
    if goal.kind == "navigate" and goal.path is not None:
        v, w, _ = path.command(goal.path, pose, people)
        return v, w
    if goal.kind == "velocity":
        return goal.v, goal.w
    return 0.0, 0.0


REID_SPEED = 1.5  # [m/s] a lost worker can have walked at most this fast ...
REID_SLACK = 1.5  # [m] ... plus this, from where she was last tracked (motion gating of re-identification)


def identity_evidence(guard: IdentityGuard, tracker: PersonTracker, t: float, locked: int | None,
                      check: bool = True) -> tuple[str | None, frozenset[int]]:  # fmt: skip
    """Feed this tick's appearance descriptors to ``guard``; return why the ``locked`` track may no
    longer be the worker who locked (None: no doubt, or ``check`` off) and the *other* tracks in
    view that look like the lock owner and are where she could have walked since she was last
    tracked (re-identification: the lock follows her to a new track; after a lost lock she may
    lock again whatever the takeover rules)."""
    seen = [tr for tr in tracker.tracks.values() if tr.last_seen == t]
    for tr in seen:
        guard.observe(tr.id, t, tr.appearance)
    owner = tracker.tracks.get(locked) if locked is not None else None
    if owner is not None and owner.last_seen == t:
        guard.owner_seen = (t, (float(owner.position[0]), float(owner.position[1])))
    doubt = guard.doubt(locked, t) if check and locked is not None else None
    owners: frozenset[int] = frozenset()
    if guard.reference is not None and (owner is None or t - owner.last_seen > SEEN_RECENTLY):
        def reachable(xy: np.ndarray) -> bool:
            if guard.owner_seen is None:
                return True
            t0, (x0, y0) = guard.owner_seen
            return math.hypot(xy[0] - x0, xy[1] - y0) <= REID_SPEED * (t - t0) + REID_SLACK

        owners = frozenset(tr.id for tr in seen if tr.id != locked and tr.hits >= tracker.config.confirm_hits
                           and reachable(tr.position) and guard.looks_like_owner(tr.id, t))  # fmt: skip
    return doubt, owners


def follow_lock_owner(guard: IdentityGuard, before: int | None, after: int | None,
                      decisions: list[Decision], t: float) -> None:  # fmt: skip
    """After the tree's tick: a new lock enrols its track's appearance as the reference; an
    unlock by the worker herself or an operator reset forgets the owner (a worker who was
    *lost* is remembered, so she can lock again)."""
    if after is not None and after != before:
        guard.enrol(after, t)
    elif after is None and any(d.accepted and d.command in ("unlock", "reset") for d in decisions):
        guard.release()
