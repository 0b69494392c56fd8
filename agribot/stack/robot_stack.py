"""The robot stack: one step per tick from a :class:`~agribot.core.sensing.SensorFrame` to a
governed command (:class:`StackOutput`). See :mod:`agribot.stack` for the adapters' contract."""

from __future__ import annotations

import math
import sys
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from agribot.commands import CommandGateFilter
from agribot.config.robot import Camera
from agribot.control.follow import FollowController
from agribot.control.path import PathTracker
from agribot.control.safety import (
    PersonGap,
    SafeCommand,
    SafetyGovernor,
    moving_away,
    outline_distance,
    profile_decel,
)
from agribot.control.smoother import VelocitySmoother, coast_ceiling
from agribot.core.contracts import CommandEvent, Decision, Goal, Person, Snapshot
from agribot.core.geodesy import LocalFrame
from agribot.core.sensing import CameraImage, Detection, Intrinsics, SensorFrame
from agribot.core.vocabulary import Mode, mode_spec
from agribot.core.world import Occluders, boxes_from_world
from agribot.navigation.gnss import gnss_model
from agribot.navigation.localisation import Localiser, PoseEstimate
from agribot.navigation.planner import GridPlanner
from agribot.perception.depth import ASSUMED_BODY_HEIGHT, estimate_depth, sample_depth
from agribot.perception.fusion import stsgcn_fuser_factory
from agribot.perception.geometry import keypoints_to_robot
from agribot.perception.identity import IdentityGuard, crop_appearance
from agribot.perception.tracking import Observation, PersonTracker, TrackerConfig, world_to_robot
from agribot.pose.base import PoseBackend
from agribot.recognisers.base import Estimate, Recogniser, RecogniserContext, build_recogniser
from agribot.stack.config import StackConfig
from agribot.stack.events import EventLog, NameOf
from agribot.stack.glue import (
    SEEN_RECENTLY,
    RecedingAllowance,
    brakeable_allowance,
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

ACTIVITY_HOLD = 1.0  # [s] keep the locked worker's last activity while they are unseen
#: The robot stack's stages in tick order (keys of :attr:`StackOutput.times`); ``pose`` only for images.
STAGES = ("localise", "pose", "geometry", "tracking", "recognisers", "tree", "control")

#: ``ground_truth(person, t, kind)``: the true ``kind`` ("gesture"/"activity") label of the
#: simulator's person ``person`` at ``t`` [s] (the oracle and scripted recognisers read it)
GroundTruth = Callable[[int, float, str], "str | None"]


@dataclass
class DetectionView:
    """One detected person on this tick's frame, as the stack saw them (what an annotator draws).

    ``keypoints`` (17, 3) u, v [px], confidence; ``track`` the confirmed or tentative track it
    was associated with (None: none); ``depth`` how depth was had: "measured", "metric" or
    "body_height" (estimates) or "none"; ``distance`` [m] robot-frame horizontal distance to the
    following point; ``gesture`` and ``activity`` the recognisers' labels of its track this tick.
    """

    keypoints: np.ndarray
    track: int | None
    depth: str
    distance: float | None
    gesture: str | None = None
    activity: str | None = None


@dataclass(frozen=True)
class StackOutput:
    """What one step decided.

    ``v`` [m/s], ``w`` [rad/s]: the governed command to send to the base (``command`` holds the
    governor's interventions). ``mode``, ``goal`` and ``locked`` (track id or None) after the
    tree's tick, ``locked_before`` before it; ``commands`` the gestures the gate let through,
    ``decisions`` what the mode machine did with each (accepted or ignored and why); ``people``
    the tracks the tree saw (robot frame); ``gaps`` everyone the governor kept clear of;
    ``follow_target_lost`` following with no fresh target; ``distance`` [m] to the locked track;
    ``detections`` one view per detection (with image or detection input); ``snapshot`` the
    blackboard snapshot the tree read; ``pose`` the pose estimate used; ``times`` wall-clock
    seconds per stage (:data:`STAGES`; empty unless the stack profiles); ``ceiling_cut`` the
    governor rule whose ceiling cut the smoothed command below its ramp this tick (""
    none; :meth:`RobotStack.ceiling_cut`), which tells a ride step's cause.
    """

    t: float
    v: float
    w: float
    command: SafeCommand
    mode: Mode
    goal: Goal
    locked: int | None
    locked_before: int | None
    commands: tuple[CommandEvent, ...]
    decisions: tuple[Decision, ...]
    people: tuple[Person, ...]
    gaps: tuple[PersonGap, ...]
    follow_target_lost: bool
    distance: float | None
    detections: tuple[DetectionView, ...]
    snapshot: Snapshot
    pose: PoseEstimate
    times: dict[str, float] = field(default_factory=dict)
    ceiling_cut: str = ""


class _StageClock:
    """Wall-clock laps of one step's stages (only when profiling)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.laps: dict[str, float] = {}
        self._t = 0.0

    def start(self) -> None:
        if self.enabled:
            self.laps = {}
            self._t = time.perf_counter()

    def lap(self, name: str) -> None:
        if self.enabled:
            now = time.perf_counter()
            self.laps[name] = now - self._t
            self._t = now


class RobotStack:
    """Perception -> recognisers -> command gate -> tree -> control -> safety governor, one
    :meth:`step` per tick. Built from a :class:`StackConfig` only (see :mod:`agribot.stack`).

    ``gesture``/``activity`` replace the configured recognisers (tests pass scripted fakes);
    ``pose_backend`` finds people in :class:`CameraImage` frames; ``body_height`` [m] is
    assumed by the depth estimate of images without depth. ``start_pose`` (x, y [m], yaw
    [rad]) seeds the localiser (default ``robot.pose``). The simulator alone passes
    ``ground_truth`` (for the oracle and scripted recognisers), ``rng`` (its recogniser
    stream) and ``name_of`` (who is behind a track, for the event log). ``label_everyone``
    runs the activity recogniser on every person in view (for annotation), not only on the
    locked worker. ``profile`` times each stage into :attr:`StackOutput.times`.
    """

    def __init__(self, config: StackConfig, *, gesture: Recogniser | None = None, activity: Recogniser | None = None,
                 pose_backend: PoseBackend | None = None, body_height: float = ASSUMED_BODY_HEIGHT,
                 start_pose: tuple[float, float, float] | None = None, ground_truth: GroundTruth | None = None,
                 rng: np.random.Generator | None = None, name_of: NameOf | None = None,
                 label_everyone: bool = False, profile: bool = False) -> None:  # fmt: skip
        c = self.config = config
        self.tick = c.tick
        self.pose_backend, self.body_height = pose_backend, body_height
        self.label_everyone = label_everyone
        self.localiser = Localiser(start_pose or c.robot.pose, gnss_model(c.navigation).sigma,
                                   c.navigation.odometry_sigma)  # fmt: skip
        self.planner = GridPlanner.from_config(c.world, c.robot, c.safety, c.navigation)
        fusers = None
        if c.perception.leg_prediction:  # seed 001 Eq 1-2 (agribot/perception/fusion.py)
            fusers = stsgcn_fuser_factory(c.perception.following_point, c.tick, c.perception.leg_weights)
        self.tracker = PersonTracker(TrackerConfig(lost_after=c.following.lost_after), c.tick, fusers)
        rng = rng if rng is not None else np.random.default_rng(c.seed)
        self._truth = ground_truth
        self.gesture = gesture or build_recogniser(
            c.recognisers.gesture, RecogniserContext("gesture", rng, self._truth_of("gesture"), c.tick))
        self.activity = activity or build_recogniser(
            c.recognisers.activity, RecogniserContext("activity", rng, self._truth_of("activity"), c.tick))
        if "torch" in sys.modules:
            # One person-sized batch per call: intra-op threads only add contention (measured:
            # 2.9 ms per ST-GCN update on one thread, ~100 ms with two on a busy 2-core CPU).
            sys.modules["torch"].set_num_threads(1)
        self.gate = CommandGateFilter(c.command_gate, c.command_map)
        self.namespace = tree_namespace()  # tree state of this stack only, released with it
        weakref.finalize(self, release_namespace, self.namespace)
        cam = c.robot.camera
        self.tree = create_tree(TreeConfig(robot_length=c.robot.length, following=c.following, safety=c.safety,
                                           navigation=c.navigation, planner=self.planner,
                                           clearance=self.planner.clearance, robot_width=c.robot.width,
                                           facing=Facing.for_camera(cam.fx, cam.cx, cam.size[0]),
                                           authority=c.authority, namespace=self.namespace))  # fmt: skip
        self.writer = snapshot_writer(self.namespace)
        self.reader = tree_reader(self.namespace)
        self.identity = IdentityGuard(tolerance=c.authority.identity_tolerance)
        self.follow = FollowController(c.following, c.robot.max_speed, c.robot.max_reverse, c.robot.length)
        self.path = PathTracker(c.navigation, c.robot.max_yaw_rate, c.safety, c.robot.length, c.robot.width,
                                self.planner.clearance)  # fmt: skip
        self.smoother = VelocitySmoother(c.smoothing, c.robot)
        # the followed worker's, for the near cap: falling at the smoother's planned deceleration, so
        # that when she stops the cap comes down at a rate the ramp can follow with margin
        self._receding = RecedingAllowance(c.smoothing.plan_decel_share * c.robot.max_accel)
        self._last_gaps: list[PersonGap] = []  # last tick's, to tell who is newly near on a ceiling cut
        # the smoother's plan of the governor's braking profiles: share of the deceleration, jerk, gap margin,
        # docking shift
        sm = c.smoothing
        self._plan = (sm.plan_decel_share, sm.max_jerk, sm.plan_gap_margin, sm.plan_dock_noise)
        self.solid = Occluders([b for b in boxes_from_world(c.world) if b.solid])
        self.governor = SafetyGovernor(c.safety, c.robot, self.solid, c.tick)
        local = LocalFrame(c.world.origin.lat, c.world.origin.lon)
        self.sites: dict[str, tuple[float, float]] = {n: local.to_local(p.lat, p.lon) for n, p in c.world.sites.items()}
        self.target_site = c.target_site()
        self.events = EventLog(name_of)
        self.camera = cam
        self._camera_key: tuple[float, ...] | None = None
        self._activity: tuple[str, float] | None = None
        self._labels: dict[int, tuple[str | None, str | None]] = {}
        self._last_frame_t = 0.0
        self._last_t: float | None = None
        self._clock = _StageClock(profile)

    def _truth_of(self, kind: str) -> Callable[[int, float], str | None] | None:
        if self._truth is None:
            return None
        truth = self._truth

        def of_track(track_id: int, t: float) -> str | None:
            tr = self.tracker.tracks.get(track_id)
            if tr is None or tr.person < 0:
                return None
            return truth(tr.person, t, kind)

        return of_track

    @property
    def mode(self) -> Mode:
        """The tree's mode now."""
        return self.reader.mode

    @property
    def locked(self) -> int | None:
        """The locked track now (None: nobody)."""
        return self.reader.locked_id if self.reader.exists("locked_id") else None

    @property
    def nav_start(self) -> tuple[float, float] | None:
        """Where navigation was first activated (world [m]); None before."""
        return self.reader.nav_start

    # ------------------------------------------------------------------ perception
    def camera_for(self, image: CameraImage) -> Camera:
        """The pinhole camera of ``image``: its intrinsics, else the configured camera's when the
        image has the configured size (scaled otherwise), else the default field of view; height,
        pitch and ranges always from the configured camera."""
        h, w = image.color.shape[:2]
        base = self.config.robot.camera
        intr = image.intrinsics or self._default_intrinsics()
        if intr is None:
            intr = Intrinsics.from_fov(w, h)
        elif (intr.width, intr.height) != (w, h):
            intr = intr.scaled_to(w, h)
        key = (intr.fx, intr.fy, intr.cx, intr.cy, w, h)
        if key != self._camera_key:
            self._camera_key = key
            self.camera = Camera(height=base.height, pitch_deg=base.pitch_deg, fx=intr.fx, fy=intr.fy, cx=intr.cx,
                                 cy=intr.cy, size=(w, h), fps=base.fps, max_range=base.max_range,
                                 min_range=base.min_range)  # fmt: skip
        return self.camera

    def _default_intrinsics(self) -> Intrinsics | None:
        cam = self.config.robot.camera
        return Intrinsics.of_camera(cam) if {"fx", "fy", "cx", "cy"} & cam.model_fields_set else None

    def _detect(self, image: CameraImage, cam: Camera) -> list[tuple[Detection, str]]:
        """People in ``image`` by the pose backend, with per-keypoint depth and how it was had."""
        if self.pose_backend is None:
            raise ValueError("a frame with an image needs a stack built with a pose_backend")
        out = []
        for det in self.pose_backend.estimate(image.color):
            kp = np.asarray(det.keypoints, float)
            if image.depth is not None:
                depth, how = sample_depth(image.depth, kp), "measured"
            else:
                depth, est = estimate_depth(kp, Intrinsics.of_camera(cam), det.metric, self.body_height)
                how = est or "none"
            out.append((Detection(kp, depth, -1, crop_appearance(image.color, kp)), how))
        return out

    def _in_view(self, pose: PoseEstimate) -> Callable[[np.ndarray], bool]:
        cam = self.camera
        half_fov = math.atan2(cam.size[0] / 2.0, cam.fx)

        def in_view(xy: np.ndarray) -> bool:
            x, y = world_to_robot(xy, pose)
            return cam.min_range + 0.5 < x < cam.max_range and abs(math.atan2(y, x)) < half_fov

        return in_view

    def _perceive(self, t: float, found: list[tuple[Detection, str]], pose: PoseEstimate) -> list[DetectionView]:
        """Robot-frame skeletons (seed 000 Eq 12-14) -> the tracker; one view per detection."""
        cam, method = self.camera, self.config.perception.following_point
        obs: list[Observation] = []
        views: list[DetectionView] = []
        view_of: list[DetectionView] = []  # the view each observation came from
        for det, how in found:
            ob = observation(keypoints_to_robot(det.keypoints, det.depth, cam), method, pose, det.person,
                             det.appearance)  # fmt: skip
            point = ob.point if ob is not None else None
            view = DetectionView(det.keypoints, None, how, float(math.hypot(point[0], point[1])) if point is not None
                                 else None)  # fmt: skip
            views.append(view)
            if ob is not None:
                obs.append(ob)
                view_of.append(view)
        self._clock.lap("geometry")
        locked = self.locked  # the lock owner's track is kept for her return (no split)
        for tid in self.tracker.update(t, obs, self._in_view(pose), pose, keep=() if locked is None else (locked,)):
            self.gesture.forget(tid)
            self.activity.forget(tid)
            self.gate.forget(tid)
            self.identity.forget(tid)
            self._labels.pop(tid, None)
        for kid, _ in self.tracker.rejoined:  # her new detections continue her old track: fresh windows
            self.gesture.forget(kid)
            self.activity.forget(kid)
            self.gate.forget(kid)
            self._labels.pop(kid, None)
        # The tracker keeps the matched observation's skeleton object: that names each view's track.
        by_skeleton = {id(tr.skeleton): tr.id for tr in self.tracker.tracks.values() if tr.last_seen == t}
        for ob, view in zip(obs, view_of, strict=True):
            view.track = by_skeleton.get(id(ob.skeleton))
        return views

    def _recognise(self, t: float, pose: PoseEstimate, locked: int | None) -> list[CommandEvent]:
        """Gestures of everyone in view (one batch where the recogniser takes one) -> the command
        gate; the activity of the locked worker (of everyone with ``label_everyone``)."""
        commands: list[CommandEvent] = []
        in_view = [tr for tr in self.tracker.confirmed() if tr.last_seen == t]
        # A recogniser with update_many (the neural gesture LSTM) takes everyone in one batch;
        # it draws no random numbers, so calling it before the others changes nothing else.
        # Gestures see each skeleton with world-parallel axes (glue.heading_aligned): the
        # robot's own turning is not the person's motion.
        update_many = getattr(self.gesture, "update_many", None)
        aligned = [heading_aligned(tr.skeleton, pose.heading) for tr in in_view]
        batched = update_many([(tr.id, t, sk) for tr, sk in zip(in_view, aligned, strict=True)]) \
            if update_many and in_view else None  # fmt: skip
        for k, tr in enumerate(in_view):
            est: Estimate | None = batched[k] if batched is not None else self.gesture.update(tr.id, t, aligned[k])
            ev = self.gate.update(tr.id, est, t)
            if ev is not None:
                commands.append(ev)
            a = None
            if tr.id == locked or self.label_everyone:
                a = self.activity.update(tr.id, t, tr.skeleton)
                if tr.id == locked and a is not None:
                    self._activity = (a.label, t)
            self._labels[tr.id] = (est.label if est else None, a.label if a else None)
        if self._activity is not None and t - self._activity[1] > ACTIVITY_HOLD:
            self._activity = None
        return commands

    def _tick_tree(self) -> None:
        """One tick of the tree. Without visitors or tick handlers this is ``root.tick_once()``:
        ``BehaviourTree.tick`` would also walk every node once more to offer it to (no) visitors."""
        tree = self.tree
        if tree.visitors or tree.pre_tick_handlers or tree.post_tick_handlers:
            tree.tick()
            return
        tree.root.tick_once()
        tree.count += 1

    # ------------------------------------------------------------------ the step
    def step(self, frame: SensorFrame) -> StackOutput:
        """Run the whole stack once on ``frame``; returns the governed command and what was decided."""
        clock = self._clock
        clock.start()
        t = frame.t
        dt = frame.dt if frame.dt is not None else (self.tick if self._last_t is None else max(t - self._last_t, 1e-3))
        self._last_t = t
        if frame.pose is not None:
            x, y, yaw = frame.pose
            pose = PoseEstimate(float(x), float(y), float(yaw), 0.0)
        else:
            if frame.odometry is not None:
                odo = frame.odometry
                self.localiser.predict(odo.v, odo.heading, odo.dt)
            if frame.gnss is not None:
                self.localiser.correct(frame.gnss)
            pose = self.localiser.pose
        clock.lap("localise")

        views: list[DetectionView] = []
        if frame.camera_fresh and (frame.detections is not None or frame.image is not None):
            if frame.image is not None:
                self.camera_for(frame.image)
                found = self._detect(frame.image, self.camera)
                clock.lap("pose")
            else:
                found = [(d, "measured") for d in frame.detections or ()]
            views = self._perceive(t, found, pose)
            self._last_frame_t = t
        clock.lap("tracking")

        locked_before = self.locked
        commands = self._recognise(t, pose, locked_before)
        for view in views:
            if view.track in self._labels:
                view.gesture, view.activity = self._labels[view.track]
        clock.lap("recognisers")

        people = people_in_view(self.tracker, pose, t)
        nearby = remembered_people(self.tracker, pose, t, people, frame.proximity, exclude=locked_before)
        doubt, owners = identity_evidence(self.identity, self.tracker, t, locked_before,
                                          self.config.authority.identity_check)  # fmt: skip
        snap = Snapshot(
            t=t, pose=(pose.x, pose.y, pose.heading), commands=tuple(commands),
            people=tuple(people), locked_activity=self._activity[0] if self._activity else None,
            known_tracks=frozenset(self.tracker.tracks),
            track_positions={tid: tuple(tr.position) for tid, tr in self.tracker.tracks.items()},
            sites=self.sites, target_site=self.target_site, operator_reset=frame.operator_reset,
            perception_age=t - self._last_frame_t, nearby=tuple(nearby), identity_doubt=doubt, owner_tracks=owners,
            owner_last_seen=self.identity.owner_seen[1] if self.identity.owner_seen else None,
        )  # fmt: skip
        self.writer.snapshot = snap
        self._tick_tree()
        reader = self.reader
        mode: Mode = reader.mode
        goal: Goal = reader.goal
        decisions: list[Decision] = reader.decisions
        clock.lap("tree")

        v, w = drive(goal, self.follow, self.path, pose, dt, [(p.x, p.y) for p in people])
        locked = reader.locked_id
        followed = next((p for p in people if p.track_id == locked), None)
        receding = self._receding.update(followed.radial_speed if followed is not None else None, dt)
        if followed is not None and mode_spec(mode).gaps == "following":
            receding = self._receding.at_least(self._brakeable_allowance(followed, dt))
        gaps = person_gaps(people, nearby, mode, locked, snap.locked_activity, receding)
        gaps, held = self._hold_standoff(gaps, dt)
        loss = self._loss_ceiling(mode, locked, t, dt)
        leave_ahead, leave_back = self._leaving_ceilings(mode, locked, pose, t, dt)
        ahead = min(self.governor.speed_limit(1.0, gaps, *self._plan), loss, held, leave_ahead)
        back = min(self.governor.speed_limit(-1.0, gaps, *self._plan), loss, held, leave_back)
        v, w = self.smoother.smooth(v, w, dt, ceiling=ahead, reverse_ceiling=back)
        leave = leave_ahead if v >= 0.0 else leave_back
        cut = self.ceiling_cut(v, gaps, min(loss, leave), held) if self.smoother.cut else ""
        self._last_gaps = gaps
        follow_lock_owner(self.identity, locked_before, locked, decisions, t)
        lost = mode_spec(mode).follows_locked_worker and not self.tracker.target_ok(locked, t)
        safe = self.governor.govern(v, w, pose=snap.pose, people=gaps, perception_age=snap.perception_age,
                                    estop=mode is Mode.ESTOP, follow_target_lost=lost,
                                    obstacles=frame.obstacles)  # fmt: skip
        self.smoother.sent(safe.v, safe.w)
        clock.lap("control")
        self.events.tick(t, mode, goal, decisions, locked, safe.interventions)

        dist = None
        if locked is not None and locked in self.tracker.tracks:
            dist = float(np.hypot(*world_to_robot(self.tracker.tracks[locked].position, pose)))
        return StackOutput(t=t, v=float(safe.v), w=float(safe.w), command=safe, mode=mode, goal=goal, locked=locked,
                           locked_before=locked_before, commands=tuple(commands), decisions=tuple(decisions),
                           people=tuple(people), gaps=tuple(gaps), follow_target_lost=lost, distance=dist,
                           detections=tuple(views), snapshot=snap, pose=pose,
                           times=dict(clock.laps) if clock.enabled else {}, ceiling_cut=cut)  # fmt: skip

    def _hold_standoff(self, gaps: list[PersonGap], dt: float) -> tuple[list[PersonGap], float]:
        """The loading approach's end, braked rather than cut: when the followed worker's gap loses
        the loading approach (her activity left loading) while the robot is still driving towards
        her and her envelope without it would cut the robot past its deceleration limit, her gap
        keeps it until the robot stands, and the speed ceiling [m/s] falls at the deceleration limit
        to that standstill; ``inf`` otherwise (a one-tick "loading" 3 m ahead holds nothing). The
        governor meanwhile enforces ``loading_gap`` as before -- without the hold the envelope's
        limit jumped to ``min_gap`` plus ``perception_margin`` in one tick, a gap she was already
        inside, and it cut 0.08-0.12 m/s to zero at once (eval seeds 117012, 117126). Braking at
        the limit from the creep of the final approach takes at most a few ticks and a centimetre."""
        v = self.smoother.v
        her = next((i for i, p in enumerate(gaps) if p.followed), None)
        was = next((p for p in self._last_gaps if p.followed), None)
        if her is None or was is None or not was.loading_approach or gaps[her].loading_approach:
            return gaps, math.inf
        p = gaps[her]
        if v * p.x <= 0.0:  # standing, or driving away from her: the hold is over
            return gaps, math.inf
        c = self.config
        decel = c.smoothing.decel_limit(c.robot.max_accel)
        floor = max(abs(v) - decel * dt, 0.0)
        if self.governor.speed_limit(v, [p]) >= floor:  # her envelope without the approach cuts nothing
            return gaps, math.inf
        gaps = [*gaps[:her], replace(p, loading_approach=True), *gaps[her + 1:]]
        return gaps, floor

    def _loss_ceiling(self, mode: Mode, locked: int | None, t: float, dt: float) -> float:
        """The speed ceiling [m/s] of a followed worker's point carried by prediction
        (:attr:`agribot.config.robot.Smoothing.plan_target_loss`): the speed from which the robot
        brakes at its deceleration limit to a standstill by the tick on which the tracker declares her
        lost (:meth:`~agribot.perception.tracking.PersonTracker.time_to_lost`, :func:`coast_ceiling`);
        ``inf`` while her point is fresh, in modes that do not follow her, or with the plan off."""
        c = self.config
        if not c.smoothing.plan_target_loss or not mode_spec(mode).follows_locked_worker:
            return math.inf
        return coast_ceiling(self.tracker.time_to_lost(locked, t), dt, c.smoothing.decel_limit(c.robot.max_accel))

    def _brakeable_allowance(self, her: Person, dt: float) -> float:
        """The least receding allowance [m/s] for the followed worker ``her`` whose near-people cap
        the robot, driving towards her, can still brake to at its deceleration limit this tick
        (:func:`~agribot.stack.glue.brakeable_allowance`, with the smoother's plan: its deceleration
        share and gap margin); 0 while not driving towards her."""
        c = self.config
        v = self.smoother.v
        if v * her.x <= 0.0 or moving_away(v, her.x, c.robot.length):
            return 0.0
        floor = abs(v) - c.smoothing.decel_limit(c.robot.max_accel) * dt
        gap = outline_distance(her.x, her.y, c.robot.length, c.robot.width) - max(c.smoothing.plan_gap_margin, 0.0)
        her_gap = PersonGap(her.x, her.y, followed=True)
        share = min(max(c.smoothing.plan_decel_share, 1e-3), 1.0)  # as SafetyGovernor.limiting plans it
        return brakeable_allowance(gap, floor, c.safety, share * profile_decel(her_gap, c.robot.max_accel))

    def _leaving_ceilings(self, mode: Mode, locked: int | None, pose: PoseEstimate, t: float,
                          dt: float) -> tuple[float, float]:  # fmt: skip
        """Speed ceilings [m/s] ahead and in reverse while the followed worker is undetected but
        still among the people in view: by the tick she leaves them (``SEEN_RECENTLY`` after her
        last detection, :func:`~agribot.stack.glue.people_in_view`; planned a tick early, so float
        rounding of the boundary cannot make it late) her gap becomes a bystander's where her track
        is (no followed worker's near-people cap, no loading approach), and the ceilings fall at the
        deceleration limit (:func:`coast_ceiling`) to what the governor allows for that bystander.
        Without it the change came in one tick: a crouching worker hidden below the camera 0.9 m
        ahead, her point still bridged, stopped the robot from 0.14 m/s (behaviour eval seed
        134544). ``inf`` while she is detected, once she has left, in modes that do not follow her,
        or with the plan (``Smoothing.plan_target_loss``) off."""
        c = self.config
        her = self.tracker.tracks.get(locked) if locked is not None else None
        if (her is None or her.last_seen >= t or not c.smoothing.plan_target_loss
                or not mode_spec(mode).follows_locked_worker):  # fmt: skip
            return math.inf, math.inf
        left = SEEN_RECENTLY - (t - her.last_seen) - 1e-6
        if left < 0.0:
            return math.inf, math.inf
        x, y = world_to_robot(her.position, pose)
        plain = [PersonGap(float(x), float(y))]
        ramp = coast_ceiling(left, dt, c.smoothing.decel_limit(c.robot.max_accel)) - 1e-9
        return (ramp + self.governor.speed_limit(1.0, plain, *self._plan),
                ramp + self.governor.speed_limit(-1.0, plain, *self._plan))

    def ceiling_cut(self, v: float, gaps: list[PersonGap], loss: float = math.inf, held: float = math.inf) -> str:
        """Which governor ceiling cut the smoothed speed ``v`` [m/s] this tick, for the ride
        figures: "ceiling: near-people cap" or "ceiling: braking envelope", with ", someone newly
        inside the near radius" when more people are inside it than last tick, else ", someone
        newly seen" when more people are seen at all (a person first seen close -- out of the
        camera's side, from behind a crop -- whose cap holds at once: nothing could plan for
        her); "ceiling: target coasting" when ``loss`` (:meth:`_loss_ceiling`,
        :meth:`_leaving_ceilings`) was the lower one,
        "ceiling: loading approach ended" when ``held`` (:meth:`_hold_standoff`) was. Run only on a cut."""
        limit, rule = self.governor.limiting(v if v != 0.0 else 1.0, gaps, *self._plan)
        if min(loss, held) < limit:
            return "ceiling: target coasting" if loss <= held else "ceiling: loading approach ended"
        rule = rule or "speed limit"
        r, radius = self.config.robot, self.config.safety.near_radius

        def near(people: list[PersonGap]) -> int:
            return sum(outline_distance(p.x, p.y, r.length, r.width) < radius for p in people)

        if near(gaps) > near(self._last_gaps):
            rule += ", someone newly inside the near radius"
        elif len(gaps) > len(self._last_gaps):
            rule += ", someone newly seen"
        return f"ceiling: {rule}"

    def release(self) -> None:
        """Forget this stack's blackboard state now (it is also released when the stack is collected)."""
        release_namespace(self.namespace)

