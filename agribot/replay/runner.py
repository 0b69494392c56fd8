"""The recording's adapter around the robot stack: no simulator, no ground truth.

Per processed frame (one per mission tick; frames in between are skipped, as a 10 Hz robot
takes the newest camera image) the frame's image, aligned depth and intrinsics become one
:class:`~agribot.core.sensing.SensorFrame` and :meth:`agribot.stack.RobotStack.step` runs
the whole stack on it (pose backend, depth, Eq 12-14, tracker, recognisers -- neural only: a
recording has no truth for the oracle --, command gate, tree, control, governor), the same
step the simulator's runner takes. The (v, w) the governor passes is logged. Where the source
knows the robot's pose (``Frame.pose``: a ROS 2 bag with ``/odom``) the stack takes it, so
people are tracked in the odometry frame while the robot drives and turns (a moving camera);
otherwise the robot's pose stays at the origin (heading 0): a static camera. The stack's event
log is the replay's, with one ``tick`` record per processed frame appended here.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import py_trees

from agribot.config.robot import Camera
from agribot.core.contracts import CommandEvent
from agribot.core.sensing import CameraImage, Intrinsics, SensorFrame
from agribot.core.vocabulary import Mode
from agribot.mission import Mission
from agribot.perception.depth import ASSUMED_BODY_HEIGHT
from agribot.perception.tracking import PersonTracker
from agribot.pose.base import PoseBackend
from agribot.recognisers.base import Recogniser
from agribot.sources.base import Frame, FrameSource
from agribot.stack import DetectionView, RobotStack

STAGES = ("source", "pose", "perception", "recognisers", "tree", "control")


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


#: One detected person on one processed frame (what the annotator draws).
PersonView = DetectionView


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
    ``gesture``/``activity`` override the mission's (neural) recognisers, as in
    :class:`agribot.runtime.MissionRunner`.
    """

    def __init__(self, mission: Mission, source: FrameSource, backend: PoseBackend,
                 body_height: float = ASSUMED_BODY_HEIGHT, gesture: Recogniser | None = None,
                 activity: Recogniser | None = None) -> None:  # fmt: skip
        m = self.mission = check_recording_mission(mission)
        self.source, self.backend, self.body_height = source, backend, body_height
        self.dt = m.tick
        self.stack = RobotStack(m.stack_config(), gesture=gesture, activity=activity, pose_backend=backend,
                                body_height=body_height, start_pose=(0.0, 0.0, 0.0), label_everyone=True,
                                profile=True)  # fmt: skip
        self.log = ReplayLog(events=self.stack.events.records)
        self._next_t = 0.0

    @property
    def tracker(self) -> PersonTracker:
        return self.stack.tracker

    @property
    def reader(self) -> py_trees.blackboard.Client:
        return self.stack.reader

    def camera_for(self, frame: Frame) -> Camera:
        """The pinhole camera of ``frame``: the source's intrinsics, else the mission's, else
        the default field of view; height, pitch and ranges from the mission's camera."""
        return self.stack.camera_for(CameraImage(frame.color, frame.depth, frame.intrinsics))

    # ------------------------------------------------------------------ one tick
    def due(self, frame: Frame) -> bool:
        """Whether the stack ticks on this frame (the first frame at or after each tick time)."""
        return frame.t + 1e-6 >= self._next_t

    def tick(self, frame: Frame, source_s: float = 0.0) -> TickResult:
        """Run the stack once on ``frame``; ``source_s`` [s] is the time spent reading it."""
        t = frame.t
        self._next_t = max(self._next_t + self.dt, t + 0.5 * self.dt)
        out = self.stack.step(SensorFrame(t=t, image=CameraImage(frame.color, frame.depth, frame.intrinsics),
                                          pose=frame.pose))  # fmt: skip
        st = out.times
        times = {"source": source_s, "pose": st.get("pose", 0.0),
                 "perception": st.get("localise", 0.0) + st.get("geometry", 0.0) + st.get("tracking", 0.0),
                 "recognisers": st.get("recognisers", 0.0), "tree": st.get("tree", 0.0),
                 "control": st.get("control", 0.0)}  # fmt: skip
        result = TickResult(t, frame, out.mode, out.v, out.w, out.locked, out.distance, list(out.detections),
                            list(out.commands), times)  # fmt: skip
        self._record(result)
        return result

    def _record(self, r: TickResult) -> None:
        """The frame's ``tick`` record (after the stack's own records of the tick) and the series."""
        log, t = self.log, round(r.t, 6)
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
