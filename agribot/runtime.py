"""The tick loop: sensors -> perception -> recognisers -> tree -> control -> safety -> actuator.

One :class:`MissionRunner` runs one mission in the simulator on the mission clock (10 Hz by
default, never sleeping). Each stage is a plain function or small object from its own
module; this file only wires them in the order of design.md's data flow.
"""

from __future__ import annotations

import contextlib
import math
import multiprocessing as mp
import signal
import sys
import threading
import weakref
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np

from agribot.commands import CommandGateFilter
from agribot.control.follow import FollowController
from agribot.control.monitor import InvariantMonitor
from agribot.control.path import PathTracker
from agribot.control.safety import SafeCommand, SafetyGovernor
from agribot.control.smoother import VelocitySmoother
from agribot.mission import Mission
from agribot.navigation.gnss import gnss_model
from agribot.navigation.localisation import Localiser, PoseEstimate
from agribot.navigation.planner import GridPlanner
from agribot.perception.fusion import stsgcn_fuser_factory
from agribot.perception.geometry import keypoints_to_robot
from agribot.perception.identity import IdentityGuard
from agribot.perception.tracking import (
    Observation,
    PersonTracker,
    TrackerConfig,
    world_to_robot,
)
from agribot.recognisers.base import Recogniser, RecogniserContext, build_recogniser
from agribot.report.recorder import Recorder
from agribot.sim.simulator import SensorFrame, Simulator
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

ACTIVITY_HOLD = 1.0  # [s] keep the locked worker's last activity while they are unseen


@dataclass(frozen=True)
class TickTimes:
    """Wall-clock cost of one tick's stages [s] (for ``agribot bench``), in tick order.

    ``sense`` and ``step`` are the simulator (camera, sensors; moving robot and workers) and
    ``record`` the recorder and invariant monitor: none of them runs on a robot. The robot's
    own work is ``localise`` .. ``control`` (:attr:`robot`).
    """

    sense: float
    localise: float
    geometry: float  # deprojection, pitch, robot frame, following point (Eq 12-14) per detection
    tracking: float  # association, lower-limb prediction + fusion, Kalman filters
    recognisers: float  # gesture (every person in view) and activity (the locked worker)
    tree: float
    control: float  # follow / path control and the safety governor
    record: float
    step: float

    @property
    def robot(self) -> float:
        """Seconds of the stages a robot runs (everything but the simulator and recorder)."""
        return self.localise + self.geometry + self.tracking + self.recognisers + self.tree + self.control

    @property
    def total(self) -> float:
        """Seconds of the whole tick, simulator and recorder included."""
        return self.robot + self.sense + self.record + self.step


class MissionRunner:
    """Runs a mission; ``gesture``/``activity`` override the mission's recogniser choice
    (unit tests pass scripted fakes here)."""

    def __init__(
        self,
        mission: Mission,
        gesture: Recogniser | None = None,
        activity: Recogniser | None = None,
        profile: bool = False,
    ) -> None:
        self.mission = mission
        self.sim = Simulator(mission)
        m = mission
        self.dt = m.tick
        self.localiser = Localiser(m.robot.pose, gnss_model(m.navigation).sigma, m.navigation.odometry_sigma)
        self.planner = GridPlanner.from_mission(m)
        fusers = None
        if m.perception.leg_prediction:  # seed 001 Eq 1-2 (agribot/perception/fusion.py)
            fusers = stsgcn_fuser_factory(m.perception.following_point, m.tick, m.perception.leg_weights)
        self.tracker = PersonTracker(TrackerConfig(lost_after=m.following.lost_after), m.tick, fusers)
        rng = self.sim.rng_recognisers
        self.gesture = gesture or build_recogniser(
            m.recognisers.gesture, RecogniserContext("gesture", rng, self._truth("gesture"), m.tick))
        self.activity = activity or build_recogniser(
            m.recognisers.activity, RecogniserContext("activity", rng, self._truth("activity"), m.tick))
        if "torch" in sys.modules:
            # One person-sized batch per call: intra-op threads only add contention (measured:
            # 2.9 ms per ST-GCN update on one thread, ~100 ms with two on a busy 2-core CPU).
            sys.modules["torch"].set_num_threads(1)
        self.gate = CommandGateFilter(m.command_gate, m.command_map())
        self.namespace = tree_namespace()  # tree state of this runner only, released with it
        weakref.finalize(self, release_namespace, self.namespace)
        self.tree = create_tree(TreeConfig(robot_length=m.robot.length, following=m.following,
                                           safety=m.safety, navigation=m.navigation, planner=self.planner,
                                           clearance=self.planner.clearance, robot_width=m.robot.width,
                                           facing=Facing.for_camera(m.robot.camera.fx, m.robot.camera.cx,
                                                                     m.robot.camera.size[0]),
                                           authority=m.authority, namespace=self.namespace))  # fmt: skip
        self.writer = snapshot_writer(self.namespace)
        self.reader = tree_reader(self.namespace)
        self.identity = IdentityGuard(tolerance=m.authority.identity_tolerance)
        self.follow = FollowController(m.following, m.robot.max_speed, m.robot.max_reverse, m.robot.length)
        self.path = PathTracker(m.navigation, m.robot.max_yaw_rate, m.safety, m.robot.length, m.robot.width,
                                self.planner.clearance)  # fmt: skip
        self.smoother = VelocitySmoother(m.smoothing, m.robot)
        self.governor = SafetyGovernor(m.safety, m.robot, self.sim.solid, m.tick)
        self.recorder = Recorder(mission, self.sim)
        self.monitor = InvariantMonitor(m.safety, m.robot)
        self.rng_clock = np.random.default_rng([m.seed, 0xC10C])
        self._dt_last = m.tick
        cam = m.robot.camera
        self._half_fov = math.atan2(cam.size[0] / 2.0, cam.fx)
        self._resets = sorted(e.at for e in m.robot.operator if e.reset_estop)
        self._activity: tuple[str, float] | None = None
        self._last_frame_t = 0.0
        self.profile = profile
        self.times: list[TickTimes] = []
        self._clock: _Clock | _NullClock = _Clock() if profile else _NullClock()

    # ------------------------------------------------------------------ wiring helpers
    def _truth(self, kind: str) -> Callable[[int, float], str | None]:
        def truth(track_id: int, t: float) -> str | None:
            tr = self.tracker.tracks.get(track_id)
            if tr is None or tr.person < 0:
                return None
            return self.sim.workers[tr.person].label_at(t, kind)

        return truth

    def _in_view(self, pose: PoseEstimate) -> Callable[[np.ndarray], bool]:
        cam = self.mission.robot.camera

        def in_view(xy: np.ndarray) -> bool:
            x, y = world_to_robot(xy, pose)
            return cam.min_range + 0.5 < x < cam.max_range and abs(math.atan2(y, x)) < self._half_fov

        return in_view

    def _observations(self, frame: SensorFrame, pose: PoseEstimate) -> list[Observation]:
        cam, method = self.mission.robot.camera, self.mission.perception.following_point
        obs = (observation(keypoints_to_robot(d.keypoints, d.depth, cam), method, pose, d.person, d.appearance)
               for d in frame.detections)  # fmt: skip
        return [ob for ob in obs if ob is not None]

    # ------------------------------------------------------------------ the tick
    def tick(self) -> SafeCommand:
        """Run one tick at the simulator's current time and advance the simulator."""
        clock = self._clock
        clock.start()
        m, t = self.mission, self.sim.t
        frame = self.sim.sense()
        clock.lap("sense")

        self.localiser.predict(frame.odometry_v, frame.imu_heading, self._dt_last)
        if frame.gnss is not None:
            self.localiser.correct(frame.gnss)
        pose = self.localiser.pose
        clock.lap("localise")
        if frame.camera_fresh:  # a stalled camera says nothing: no misses are counted either
            obs = self._observations(frame, pose)
            clock.lap("geometry")
            self._last_frame_t = frame.t
            for tid in self.tracker.update(t, obs, self._in_view(pose), pose):
                self.gesture.forget(tid)
                self.activity.forget(tid)
                self.gate.forget(tid)
                self.identity.forget(tid)
        clock.lap("tracking")

        locked = self.reader.locked_id if self.reader.exists("locked_id") else None
        locked_before = locked
        commands: list[CommandEvent] = []
        in_view = [tr for tr in self.tracker.confirmed() if tr.last_seen == t]
        # A recogniser with update_many (the neural gesture LSTM) takes everyone in one batch;
        # it draws no random numbers, so calling it before the others changes nothing else.
        # Gestures see each skeleton with world-parallel axes (wiring.heading_aligned): the
        # robot's own turning is not the person's motion.
        update_many = getattr(self.gesture, "update_many", None)
        aligned = [heading_aligned(tr.skeleton, pose.heading) for tr in in_view]
        batched = update_many([(tr.id, t, sk) for tr, sk in zip(in_view, aligned, strict=True)]) \
            if update_many and in_view else None  # fmt: skip
        for k, tr in enumerate(in_view):
            est = batched[k] if batched is not None else self.gesture.update(tr.id, t, aligned[k])
            ev = self.gate.update(tr.id, est, t)
            if ev is not None:
                commands.append(ev)
            if tr.id == locked:
                a = self.activity.update(tr.id, t, tr.skeleton)
                if a is not None:
                    self._activity = (a.label, t)
        if self._activity is not None and t - self._activity[1] > ACTIVITY_HOLD:
            self._activity = None
        clock.lap("recognisers")

        people = people_in_view(self.tracker, pose, t)
        nearby = remembered_people(self.tracker, pose, t, people, frame.proximity)
        doubt, owners = identity_evidence(self.identity, self.tracker, t, locked, m.authority.identity_check)
        reset = bool(self._resets) and t + 1e-9 >= self._resets[0]
        if reset:
            self._resets.pop(0)
        snap = Snapshot(
            t=t, pose=(pose.x, pose.y, pose.heading), commands=tuple(commands),
            people=tuple(people), locked_activity=self._activity[0] if self._activity else None,
            known_tracks=frozenset(self.tracker.tracks),
            track_positions={tid: tuple(tr.position) for tid, tr in self.tracker.tracks.items()},
            sites=self.sim.sites, target_site=m.target_site(), operator_reset=reset,
            perception_age=t - self._last_frame_t, nearby=tuple(nearby), identity_doubt=doubt, owner_tracks=owners,
            owner_last_seen=self.identity.owner_seen[1] if self.identity.owner_seen else None,
        )  # fmt: skip
        self.writer.snapshot = snap
        self._tick_tree()
        mode: Mode = self.reader.mode
        goal: Goal = self.reader.goal
        clock.lap("tree")

        v, w = drive(goal, self.follow, self.path, pose, self.dt, [(p.x, p.y) for p in people])
        v, w = self.smoother.smooth(v, w, self.dt)
        locked = self.reader.locked_id
        follow_lock_owner(self.identity, locked_before, locked, self.reader.decisions, t)
        gaps = person_gaps(people, nearby, mode, locked, snap.locked_activity)
        lost = mode is Mode.FOLLOW and not self.tracker.target_ok(locked, t)
        safe = self.governor.govern(
            v, w, pose=snap.pose, people=gaps, perception_age=snap.perception_age,
            estop=mode is Mode.ESTOP, follow_target_lost=lost,
        )  # fmt: skip
        self.smoother.sent(safe.v, safe.w)
        clock.lap("control")
        self.recorder.tick(snap, mode, goal, self.reader.decisions, locked, safe, self.tracker)
        self.recorder.nav_start = self.reader.nav_start
        broken = self.monitor.check(t, mode, self.reader.decisions, safe, gaps, locked_before, lost,
                                    self.recorder.series.clearance[-1], self.recorder.series.min_gap[-1],
                                    self.recorder.nearest_person_x, self.recorder.obeyed_from_others_now)
        if broken:
            self.recorder.violation(t, broken)
        clock.lap("record")
        dt = self.dt
        if m.tick_jitter > 0.0:
            dt *= 1.0 + m.tick_jitter * (2.0 * float(self.rng_clock.random()) - 1.0)
        self._dt_last = dt
        self.sim.step(safe.v, safe.w, dt)
        if self.profile:
            clock.lap("step")
            self.times.append(TickTimes(**{k: clock.laps.get(k, 0.0) for k in TickTimes.__dataclass_fields__}))
        return safe

    def _tick_tree(self) -> None:
        """One tick of the tree. Without visitors or tick handlers this is ``root.tick_once()``:
        ``BehaviourTree.tick`` would also walk every node once more to offer it to (no) visitors."""
        tree = self.tree
        if tree.visitors or tree.pre_tick_handlers or tree.post_tick_handlers:
            tree.tick()
            return
        tree.root.tick_once()
        tree.count += 1

    def run(self, on_tick: Callable[[float], None] | None = None, signals: bool | None = None) -> Recorder:
        """Run the whole mission; ``on_tick(t)`` is called after each tick (progress bars).

        Fail-safe on every exit: an exception inside a tick or ``on_tick``, Ctrl-C (SIGINT) and,
        with ``signals`` (default: in a process's main thread, not in a pool worker), SIGTERM
        command a stop, are logged as a ``failure`` event and end the run with
        :class:`RunFailedError` (carrying the partial record).
        """
        end = self.mission.duration - 1e-9
        with terminate_raises(signals):
            while self.sim.t < end:
                try:
                    self.tick()
                    if on_tick is not None:
                        on_tick(self.sim.t)
                except BaseException as exc:
                    self.sim.robot.stop()
                    self.recorder.failure(self.sim.t, exc)
                    self.recorder.finish()
                    raise RunFailedError(self.sim.t, exc, self.recorder) from exc
        self.recorder.finish()
        return self.recorder


class Terminated(BaseException):
    """SIGTERM arrived during a run (raised by :func:`terminate_raises`'s handler)."""


@contextlib.contextmanager
def terminate_raises(enabled: bool | None = None) -> Iterator[None]:
    """While active, SIGTERM raises :class:`Terminated` (as SIGINT raises KeyboardInterrupt), so
    a run's fail-safe stops the robot and writes its log. ``None``: only in the main thread of a
    process that no multiprocessing pool started (a pool must still be able to end its workers)."""
    if enabled is None:
        enabled = threading.current_thread() is threading.main_thread() and mp.parent_process() is None
    if not enabled:
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise Terminated(f"signal {signal.Signals(signum).name}")

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


class RunFailedError(RuntimeError):
    """A tick raised: the robot was stopped and the run ended at ``t`` [s]."""

    def __init__(self, t: float, cause: BaseException, recorder: Recorder) -> None:
        super().__init__(f"the run stopped at t={t:.1f} s: {type(cause).__name__}: {cause}")
        self.t, self.cause, self.recorder = t, cause, recorder


class _Clock:
    """Stage timer of a profiled run: ``start`` each tick, then ``lap(name)`` after each stage."""

    def __init__(self) -> None:
        import time

        self._now = time.perf_counter
        self._t = 0.0
        self.laps: dict[str, float] = {}

    def start(self) -> None:
        self.laps = {}
        self._t = self._now()

    def lap(self, name: str) -> None:
        now = self._now()
        self.laps[name] = now - self._t
        self._t = now


class _NullClock:
    """The clock of an unprofiled run: one empty method call per stage, nothing else."""

    laps: dict[str, float] = {}  # noqa: RUF012 -- never written

    def start(self) -> None:
        pass

    def lap(self, name: str) -> None:
        pass
