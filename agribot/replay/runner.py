"""The robot stack on a recording: no simulator, no ground truth, a static camera.

Per processed frame (one per mission tick; frames in between are skipped, as a 10 Hz robot
takes the newest camera image): the pose backend finds people -> per-keypoint depth,
sampled from the aligned depth image or estimated from the skeleton (agribot.perception.depth)
-> deprojection and camera pitch into the robot frame (seed 000 Eq 12-14) -> the person
tracker -> gesture and activity recognisers (neural only: a recording has no truth for the
oracle) -> the command gate -> one blackboard snapshot -> the behaviour tree -> follow
controller or path tracker -> safety governor. The (v, w) the governor passes is logged.

The camera moves with the robot where the source knows the robot's pose (``Frame.pose``, from
odometry: a ROS 2 bag with ``/odom``, a live robot): people are tracked in that world (odometry)
frame, so a robot driving and turning does not make a standing person seem to move. Without a
pose the robot stays at the origin (heading 0): a static camera.

This is the wiring of :class:`agribot.runtime.MissionRunner` without the simulator, the
localiser and the recorder's ground-truth figures; the stages are the same objects.
"""

from __future__ import annotations

import math
import sys
import time
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from agribot.commands import CommandGateFilter
from agribot.control.follow import FollowController
from agribot.control.path import PathTracker
from agribot.control.safety import SafetyGovernor
from agribot.control.smoother import VelocitySmoother
from agribot.mission import Camera, Mission
from agribot.navigation.localisation import PoseEstimate
from agribot.navigation.planner import GridPlanner
from agribot.perception.depth import ASSUMED_BODY_HEIGHT, estimate_depth, sample_depth
from agribot.perception.fusion import stsgcn_fuser_factory
from agribot.perception.geometry import keypoints_to_robot
from agribot.perception.identity import IdentityGuard, crop_appearance
from agribot.perception.tracking import Observation, PersonTracker, TrackerConfig, world_to_robot
from agribot.pose.base import PoseBackend, PoseDetection
from agribot.recognisers.base import Recogniser, RecogniserContext, build_recogniser
from agribot.runtime import ACTIVITY_HOLD
from agribot.sim.world import Occluders
from agribot.sources.base import Frame, FrameSource, Intrinsics
from agribot.wiring import (
    drive,
    follow_lock_owner,
    heading_aligned,
    identity_evidence,
    observation,
    people_in_view,
    person_gaps,
    remembered_people,
)
from behaviours.facing import Facing
from behaviours.keys import tree_namespace
from behaviours.modes import TreeConfig
from behaviours.tree import create_tree, release_namespace, snapshot_writer, tree_reader
from behaviours.types import CommandEvent, Goal, Mode, Snapshot

STAGES = ("source", "pose", "perception", "recognisers", "tree", "control")
STATIC_POSE = PoseEstimate(0.0, 0.0, 0.0, 0.0)


class ReplayError(ValueError):
    """A mission or option that cannot run on a recording (the message says why)."""


def uncheckable_expectations(mission: Mission) -> list[str]:
    """The mission's expectations that need ground truth (all but ``mode``): not checked on a recording."""
    return sorted({type(e).__name__ for e in mission.expect if not hasattr(e, "mode")})


def check_recording_mission(mission: Mission) -> Mission:
    """A mission fit for a recording: neural recognisers (an explicit oracle/scripted choice
    is an error; a default that is not neural becomes neural) and only the ``mode``
    expectations (the others need ground truth; see :func:`uncheckable_expectations`)."""
    rec = mission.recognisers
    update = {}
    for kind in ("gesture", "activity"):
        choice = getattr(rec, kind)
        if choice.family != "neural":
            if kind in rec.model_fields_set:
                raise ReplayError(f"recognisers.{kind}: {choice.family!r} needs the simulator's ground truth; "
                                  f"a recording can only use 'neural'")  # fmt: skip
            update[kind] = choice.model_copy(update={"family": "neural"})
    expect = [e for e in mission.expect if hasattr(e, "mode")]
    return mission.model_copy(update={"recognisers": rec.model_copy(update=update), "expect": expect})


def mission_intrinsics(mission: Mission) -> Intrinsics | None:
    """The mission camera block's intrinsics when it sets any of fx, fy, cx, cy; else None."""
    cam = mission.robot.camera
    if not {"fx", "fy", "cx", "cy"} & cam.model_fields_set:
        return None
    return Intrinsics.of_camera(cam)


@dataclass
class PersonView:
    """One detected person on one processed frame (what the annotator draws)."""

    keypoints: np.ndarray  # (17, 3) u, v [px], confidence
    track: int | None  # confirmed or tentative track id, None if not associated
    depth: str  # "measured", "metric" or "body_height" (the last two are estimates), "none"
    distance: float | None  # robot-frame horizontal distance to the following point [m]
    gesture: str | None = None
    activity: str | None = None


@dataclass
class TickResult:
    """What one processed frame produced."""

    t: float
    frame: Frame
    mode: Mode
    v: float
    w: float
    locked: int | None
    distance: float | None  # to the locked worker's tracked position [m]
    people: list[PersonView]
    commands: list[CommandEvent]
    times: dict[str, float]
    interventions: tuple[str, ...] = ()  # the safety governor's rules that changed the command


@dataclass
class ReplayLog:
    """Events and per-tick series of a replay (agribot.replay.report writes them)."""

    events: list[dict[str, Any]] = field(default_factory=list)
    t: list[float] = field(default_factory=list)
    mode: list[str] = field(default_factory=list)
    v: list[float] = field(default_factory=list)
    w: list[float] = field(default_factory=list)
    distance: list[float] = field(default_factory=list)  # NaN while nobody is locked/seen
    estimated: list[bool] = field(default_factory=list)  # the locked worker's depth was estimated
    times: dict[str, list[float]] = field(default_factory=lambda: {s: [] for s in STAGES})
    frames_read: int = 0
    wall_s: float = 0.0


class ReplayRunner:
    """Runs ``mission``'s stack on frames from ``source`` with people from ``backend``.

    ``body_height`` [m] is assumed by the depth estimate on sources without depth.
    ``camera_offset`` (x forward, y left) [m] is where the camera sits from the robot's centre
    (the mission's camera block gives its height and pitch).
    ``gesture``/``activity`` override the mission's (neural) recognisers, as in
    :class:`agribot.runtime.MissionRunner`.
    """

    def __init__(self, mission: Mission, source: FrameSource, backend: PoseBackend,
                 body_height: float = ASSUMED_BODY_HEIGHT, gesture: Recogniser | None = None,
                 activity: Recogniser | None = None,
                 camera_offset: tuple[float, float] = (0.0, 0.0)) -> None:  # fmt: skip
        m = self.mission = check_recording_mission(mission)
        self.source, self.backend, self.body_height = source, backend, body_height
        self.dt = m.tick
        self._default_intrinsics = mission_intrinsics(m)
        fusers = None
        if m.perception.leg_prediction:
            fusers = stsgcn_fuser_factory(m.perception.following_point, m.tick, m.perception.leg_weights)
        self.tracker = PersonTracker(TrackerConfig(lost_after=m.following.lost_after), m.tick, fusers)
        rng = np.random.default_rng(m.seed)
        self.gesture = gesture or build_recogniser(m.recognisers.gesture,
                                                   RecogniserContext("gesture", rng, None, m.tick))
        self.activity = activity or build_recogniser(m.recognisers.activity,
                                                     RecogniserContext("activity", rng, None, m.tick))
        if "torch" in sys.modules:
            sys.modules["torch"].set_num_threads(1)  # as in the runtime: batches of one person
        self.gate = CommandGateFilter(m.command_gate, m.command_map())
        planner = GridPlanner.from_mission(m)
        self.namespace = tree_namespace()  # tree state of this runner only, released with it
        weakref.finalize(self, release_namespace, self.namespace)
        self.tree = create_tree(TreeConfig(robot_length=m.robot.length, following=m.following, safety=m.safety,
                                           navigation=m.navigation, planner=planner,
                                           clearance=planner.clearance, robot_width=m.robot.width,
                                           facing=Facing.for_camera(m.robot.camera.fx, m.robot.camera.cx,
                                                                     m.robot.camera.size[0]),
                                           authority=m.authority, namespace=self.namespace))  # fmt: skip
        self.writer, self.reader = snapshot_writer(self.namespace), tree_reader(self.namespace)
        self.identity = IdentityGuard(tolerance=m.authority.identity_tolerance)
        self.follow = FollowController(m.following, m.robot.max_speed, m.robot.max_reverse, m.robot.length)
        self.path = PathTracker(m.navigation, m.robot.max_yaw_rate, m.safety, m.robot.length, m.robot.width,
                                planner.clearance)  # fmt: skip
        self.smoother = VelocitySmoother(m.smoothing, m.robot)
        self.governor = SafetyGovernor(m.safety, m.robot, Occluders([]), m.tick)
        self.log = ReplayLog()
        self._camera: Camera | None = None
        self._activity: tuple[str, float] | None = None
        self._labels: dict[int, tuple[str | None, str | None]] = {}
        self._mode: Mode | None = None
        self._safety: tuple[str, ...] = ()
        self._next_t = 0.0
        self._last_t: float | None = None
        self._pose = STATIC_POSE  # the robot's pose at the frame being processed (odometry frame)
        self.camera_offset = (float(camera_offset[0]), float(camera_offset[1]))

    # ------------------------------------------------------------------ geometry
    def camera_for(self, frame: Frame) -> Camera:
        """The pinhole camera of ``frame``: the source's intrinsics, else the mission's, else
        the default field of view; height, pitch and ranges from the mission's camera."""
        h, w = frame.color.shape[:2]
        intr = frame.intrinsics or self._default_intrinsics
        if intr is None:
            intr = Intrinsics.from_fov(w, h)
        elif (intr.width, intr.height) != (w, h):
            intr = intr.scaled_to(w, h)
        cam = self._camera
        if cam is None or (cam.fx, cam.fy, cam.cx, cam.cy, *cam.size) != (intr.fx, intr.fy, intr.cx, intr.cy, w, h):
            base = self.mission.robot.camera
            cam = self._camera = Camera(height=base.height, pitch_deg=base.pitch_deg, fx=intr.fx, fy=intr.fy,
                                        cx=intr.cx, cy=intr.cy, size=(w, h), fps=base.fps,
                                        max_range=base.max_range, min_range=base.min_range)  # fmt: skip
        return cam

    def _depth(self, det: PoseDetection, frame: Frame, cam: Camera) -> tuple[np.ndarray, str]:
        if frame.depth is not None:
            return sample_depth(frame.depth, det.keypoints), "measured"
        intr = Intrinsics.of_camera(cam)
        depth, how = estimate_depth(det.keypoints, intr, det.metric, self.body_height)
        return depth, how or "none"

    def _in_view(self, xy: np.ndarray) -> bool:
        cam = self._camera
        if cam is None:
            return False
        x, y = world_to_robot(xy, self._pose) - self.camera_offset
        return cam.min_range + 0.5 < x < cam.max_range and abs(math.atan2(y, x)) < math.atan2(cam.size[0] / 2, cam.fx)

    # ------------------------------------------------------------------ one tick
    def due(self, frame: Frame) -> bool:
        """Whether the stack ticks on this frame (the first frame at or after each tick time)."""
        return frame.t + 1e-6 >= self._next_t

    def tick(self, frame: Frame, source_s: float = 0.0, operator_reset: bool = False,
             detections: list[PoseDetection] | None = None) -> TickResult:  # fmt: skip
        """Run the stack once on ``frame``; ``source_s`` [s] is the time spent reading it.

        ``operator_reset``: the operator's deliberate reset of a latched emergency stop arrived
        (a live robot's reset topic). ``detections``: the people already found on ``frame``
        (a live runner's pose worker); None runs the pose backend here."""
        times = {"source": source_s}
        t_clock = time.perf_counter()

        def lap(name: str) -> None:
            nonlocal t_clock
            now = time.perf_counter()
            times[name] = now - t_clock
            t_clock = now

        t = frame.t
        dt = self.dt if self._last_t is None else max(t - self._last_t, 1e-3)
        self._last_t = t
        self._next_t = max(self._next_t + self.dt, t + 0.5 * self.dt)
        pose = self._pose = STATIC_POSE if frame.pose is None else PoseEstimate(*frame.pose, 0.0)
        if detections is None:
            detections = self.backend.estimate(frame.color)
        lap("pose")
        views = self._perceive(frame, detections)
        lap("perception")
        commands = self._recognise(t, views)
        lap("recognisers")
        people = people_in_view(self.tracker, pose, t)
        nearby = remembered_people(self.tracker, pose, t, people)  # a recording has no safety ring
        locked_before = self.reader.locked_id if self.reader.exists("locked_id") else None
        doubt, owners = identity_evidence(self.identity, self.tracker, t, locked_before,
                                          self.mission.authority.identity_check)  # fmt: skip
        snap = Snapshot(
            t=t, pose=(pose.x, pose.y, pose.heading), commands=tuple(commands), people=tuple(people),
            locked_activity=self._activity[0] if self._activity else None,
            known_tracks=frozenset(self.tracker.tracks),
            track_positions={tid: tuple(tr.position) for tid, tr in self.tracker.tracks.items()},
            sites={}, target_site=None, operator_reset=operator_reset, perception_age=0.0, nearby=tuple(nearby),
            identity_doubt=doubt, owner_tracks=owners,
            owner_last_seen=self.identity.owner_seen[1] if self.identity.owner_seen else None,
        )  # fmt: skip
        self.writer.snapshot = snap
        self.tree.tick()
        mode: Mode = self.reader.mode
        goal: Goal = self.reader.goal
        lap("tree")
        locked = self.reader.locked_id
        follow_lock_owner(self.identity, locked_before, locked, self.reader.decisions, t)
        v, w = drive(goal, self.follow, self.path, pose, dt, [(p.x, p.y) for p in people])
        v, w = self.smoother.smooth(v, w, dt)
        gaps = person_gaps(people, nearby, mode, locked, snap.locked_activity)
        lost = mode is Mode.FOLLOW and not self.tracker.target_ok(locked, t)
        safe = self.governor.govern(v, w, pose=snap.pose, people=gaps, perception_age=0.0, estop=mode is Mode.ESTOP,
                                    follow_target_lost=lost)  # fmt: skip
        self.smoother.sent(safe.v, safe.w)
        lap("control")

        dist = None
        if locked is not None and locked in self.tracker.tracks:
            dist = float(np.hypot(*world_to_robot(self.tracker.tracks[locked].position, pose)))
        result = TickResult(t, frame, mode, float(safe.v), float(safe.w), locked, dist, views, commands, times,
                            tuple(safe.interventions))  # fmt: skip
        self._record(result, self.reader.decisions, goal, safe.interventions)
        return result

    def _perceive(self, frame: Frame, detections: list[PoseDetection]) -> list[PersonView]:
        """Depth, robot-frame skeletons (Eq 12-14) and the tracker update; one view per detection."""
        t, cam, pose = frame.t, self.camera_for(frame), self._pose
        method = self.mission.perception.following_point
        obs: list[Observation] = []
        views: list[PersonView] = []
        view_of: list[PersonView] = []  # the view each observation came from
        for det in detections:
            kp = np.asarray(det.keypoints, float)
            depth, how = self._depth(det, frame, cam)
            skel = keypoints_to_robot(kp, depth, cam)
            if self.camera_offset != (0.0, 0.0):
                skel[:, :2] += self.camera_offset
            ob = observation(skel, method, pose, appearance=crop_appearance(frame.color, kp))
            point = ob.point if ob is not None else None
            view = PersonView(kp, None, how, float(math.hypot(point[0], point[1])) if point is not None else None)
            views.append(view)
            if ob is not None:
                obs.append(ob)
                view_of.append(view)
        for tid in self.tracker.update(t, obs, self._in_view, pose):
            self.gesture.forget(tid)
            self.activity.forget(tid)
            self.gate.forget(tid)
            self.identity.forget(tid)
            self._labels.pop(tid, None)
        # The tracker keeps the matched observation's skeleton object: that names each view's track.
        by_skeleton = {id(tr.skeleton): tr.id for tr in self.tracker.tracks.values() if tr.last_seen == t}
        for ob, view in zip(obs, view_of, strict=True):
            view.track = by_skeleton.get(id(ob.skeleton))
        return views

    def _recognise(self, t: float, views: list[PersonView]) -> list[CommandEvent]:
        """Gesture -> command gate for every confirmed track seen now; activity for each too (the
        annotation shows it), of which the locked worker's goes to the tree."""
        locked = self.reader.locked_id if self.reader.exists("locked_id") else None
        commands: list[CommandEvent] = []
        for tr in self.tracker.confirmed():
            if tr.last_seen != t:
                continue
            # world-parallel axes, as in the simulator's runner: the robot's turning is not her motion
            est = self.gesture.update(tr.id, t, heading_aligned(tr.skeleton, self._pose.heading))
            ev = self.gate.update(tr.id, est, t)
            if ev is not None:
                commands.append(ev)
            a = self.activity.update(tr.id, t, tr.skeleton)
            self._labels[tr.id] = (est.label if est else None, a.label if a else None)
            if tr.id == locked and a is not None:
                self._activity = (a.label, t)
        if self._activity is not None and t - self._activity[1] > ACTIVITY_HOLD:
            self._activity = None
        for view in views:
            if view.track in self._labels:
                view.gesture, view.activity = self._labels[view.track]
        return commands

    def _record(self, r: TickResult, decisions: list[Any], goal: Goal, interventions: tuple[str, ...]) -> None:
        log, t = self.log, round(r.t, 6)
        for d in decisions:
            kind = "command_accepted" if d.accepted else "command_ignored"
            log.events.append({"t": t, "type": kind, "track": d.track_id, "gesture": d.gesture,
                               "command": d.command, "why": d.reason})  # fmt: skip
        if r.mode is not self._mode:
            why = next((d.reason for d in reversed(decisions) if d.accepted), goal.reason)
            log.events.append({"t": t, "type": "mode_change", "from": self._mode.value if self._mode else None,
                               "to": r.mode.value, "why": why, "locked_track": r.locked})  # fmt: skip
            self._mode = r.mode
        if tuple(interventions) != self._safety:
            if interventions:
                log.events.append({"t": t, "type": "safety", "rules": list(interventions), "mode": r.mode.value})
            self._safety = tuple(interventions)
        locked_view = next((p for p in r.people if p.track is not None and p.track == r.locked), None)
        depth = locked_view.depth if locked_view else None
        log.events.append({
            "t": t, "type": "tick", "frame": r.frame.index, "mode": r.mode.value, "v": round(r.v, 4),
            "w": round(r.w, 4), "locked_track": r.locked,
            "distance_m": None if r.distance is None else round(r.distance, 3),
            "depth": None if depth is None else ("measured" if depth == "measured" else "estimated"),
            "people": [{"track": p.track, "depth": p.depth, "gesture": p.gesture, "activity": p.activity,
                        "distance_m": None if p.distance is None else round(p.distance, 3)} for p in r.people],
        })  # fmt: skip
        log.t.append(r.t)
        log.mode.append(r.mode.value)
        log.v.append(r.v)
        log.w.append(r.w)
        log.distance.append(math.nan if r.distance is None else r.distance)
        log.estimated.append(depth not in (None, "measured"))
        for k in STAGES:
            log.times[k].append(r.times.get(k, 0.0))

    # ------------------------------------------------------------------ the loop
    def frames(self, max_frames: int | None = None) -> Iterator[tuple[Frame, float]]:
        """The source's frames due for a tick, with the seconds spent reading each (skipped
        frames' reading included); at most ``max_frames`` processed frames."""
        it = iter(self.source)
        done = 0
        spent = 0.0
        while max_frames is None or done < max_frames:
            t0 = time.perf_counter()
            frame = next(it, None)
            spent += time.perf_counter() - t0
            if frame is None:
                return
            self.log.frames_read += 1
            if self.due(frame):
                yield frame, spent
                spent = 0.0
                done += 1

    def run(self, max_frames: int | None = None, duration: float | None = None,
            on_tick: Callable[[TickResult], None] | None = None) -> ReplayLog:  # fmt: skip
        """Process the recording (or ``max_frames`` processed frames / ``duration`` seconds of it).

        A stage that raises ends the replay with :class:`ReplayFailedError`; its log so far,
        with a ``failure`` event, is kept on the exception.
        """
        wall0 = time.perf_counter()
        try:
            for frame, spent in self.frames(max_frames):
                if duration is not None and frame.t > duration + 1e-9:
                    break
                try:
                    result = self.tick(frame, spent)
                except BaseException as exc:  # fail-safe on every exit, Ctrl-C included
                    self.log.events.append({"t": round(frame.t, 6), "type": "failure", "frame": frame.index,
                                            "error": f"{type(exc).__name__}: {exc}"})  # fmt: skip
                    raise ReplayFailedError(frame.t, exc, self.log) from exc
                if on_tick is not None:
                    on_tick(result)
        finally:
            self.log.wall_s = time.perf_counter() - wall0
        return self.log


class ReplayFailedError(RuntimeError):
    """A stage raised at ``t`` [s] of the recording; ``log`` holds what was recorded."""

    def __init__(self, t: float, cause: BaseException, log: ReplayLog) -> None:
        super().__init__(f"the replay stopped at t={t:.2f} s: {type(cause).__name__}: {cause}")
        self.t, self.cause, self.log = t, cause, log
