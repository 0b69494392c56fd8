"""Scripted workers: a mission timeline played as procedural 3D skeleton motion.

Each script step becomes a :class:`Segment` when the previous one ends (so "turn to the
robot" can look at where the robot is then). A segment gives, for any time inside it, the
worker's ground pose, posture and ground-truth labels (gesture class and activity).
Postures are blended over the first ``BLEND`` seconds of a segment so motion never jumps.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from agribot import mission as ms
from agribot.core.body import Body, BodyDims, Posture, body_to_world
from agribot.gestures import GestureStyle, gesture_posture
from agribot.sim.activities import (
    ActivityStyle,
    blend_postures,
    carry_posture,
    harvest_posture,
    loading_posture,
)
from agribot.sim.locomotion import GaitStyle, gait_phase_rate, idle_posture, walking_posture

BLEND = 0.4  # [s] posture cross-fade at the start of each segment
GESTURE_EDGE = 0.3  # [s] onset and release of a gesture (idle -> movement -> idle)
TURN_RATE = 2.5  # [rad/s] how fast a walking worker turns towards a target


def wrap(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


@dataclass(frozen=True)
class WorkerTruth:
    """Ground truth of one worker at one tick (for the camera, recorder and oracle)."""

    worker: str
    t: float
    x: float
    y: float
    heading: float
    joints: np.ndarray  # (17, 3) world [m]
    gesture: str  # gesture-vocabulary class being performed ("standing", "walking", ...)
    activity: str  # activity label ("harvest_crouch", "transition", "loading", "walking", ...)
    action: str  # the script step being played


@dataclass
class _Pose:
    x: float
    y: float
    heading: float


class Segment:
    """One script step in progress, from ``t0`` for ``duration`` seconds."""

    label_gesture = "standing"
    label_activity = "standing"

    def __init__(self, t0: float, duration: float, start: _Pose, body: Body) -> None:
        self.t0, self.duration, self.start, self.body = t0, duration, start, body

    @property
    def end(self) -> float:
        return self.t0 + self.duration

    def pose(self, t: float) -> _Pose:
        return self.start

    def posture(self, t: float) -> Posture:
        return idle_posture(t, self.body.dims)

    def labels(self, t: float) -> tuple[str, str]:
        return self.label_gesture, self.label_activity


class StandSegment(Segment):
    pass


class WalkSegment(Segment):
    label_gesture = "walking"
    label_activity = "walking"

    def __init__(self, t0: float, start: _Pose, body: Body, goal: tuple[float, float],
                 speed: float, gait: GaitStyle) -> None:  # fmt: skip
        dist = math.hypot(goal[0] - start.x, goal[1] - start.y)
        self.bearing = math.atan2(goal[1] - start.y, goal[0] - start.x) if dist > 1e-6 else start.heading
        turn = abs(wrap(self.bearing - start.heading)) / TURN_RATE
        super().__init__(t0, turn + dist / speed, start, body)
        self.turn_time, self.goal, self.speed, self.gait, self.dist = turn, goal, speed, gait, dist

    def _moving(self, t: float) -> float:
        return max(0.0, t - self.t0 - self.turn_time)

    def pose(self, t: float) -> _Pose:
        turned = min(1.0, (t - self.t0) / self.turn_time) if self.turn_time > 0 else 1.0
        heading = self.start.heading + turned * wrap(self.bearing - self.start.heading)
        s = min(self.dist, self._moving(t) * self.speed)
        return _Pose(self.start.x + s * math.cos(self.bearing),
                     self.start.y + s * math.sin(self.bearing), heading)  # fmt: skip

    def posture(self, t: float) -> Posture:
        phase = gait_phase_rate(self.gait, self.speed) * (t - self.t0)
        speed = self.speed if self._moving(t) > 0 else 0.4
        return walking_posture(phase, speed, self.body.dims, self.gait)


class TurnSegment(Segment):
    def __init__(self, t0: float, duration: float, start: _Pose, body: Body, heading: float) -> None:
        super().__init__(t0, duration, start, body)
        self.delta = wrap(heading - start.heading)

    def pose(self, t: float) -> _Pose:
        w = min(1.0, (t - self.t0) / self.duration)
        return _Pose(self.start.x, self.start.y, self.start.heading + w * self.delta)


class GestureSegment(Segment):
    label_activity = "standing"

    def __init__(self, t0: float, duration: float, start: _Pose, body: Body, name: str,
                 style: GestureStyle) -> None:  # fmt: skip
        super().__init__(t0, duration, start, body)
        self.name, self.style = name, style

    def _envelope(self, t: float) -> float:
        local = t - self.t0
        return min(1.0, local / GESTURE_EDGE, (self.duration - local) / GESTURE_EDGE)

    def posture(self, t: float) -> Posture:
        base = idle_posture(t, self.body.dims)
        return gesture_posture(self.name, t - self.t0, self.style, self.body.dims,
                               self._envelope(t), base)  # fmt: skip

    def labels(self, t: float) -> tuple[str, str]:
        # The movement counts once the onset is over and until the release begins.
        return (self.name if self._envelope(t) >= 0.999 else "standing"), self.label_activity


class HarvestSegment(Segment):
    def __init__(self, t0: float, duration: float, start: _Pose, body: Body, posture: str,
                 side: float, drift: float, style: ActivityStyle, work_heading: float) -> None:  # fmt: skip
        super().__init__(t0, duration, start, body)
        self.kind, self.side, self.drift, self.style = posture, side, drift, style
        self.delta = wrap(work_heading - start.heading)
        self.turn_time = abs(self.delta) / TURN_RATE
        self.label_activity = f"harvest_{posture}"

    def pose(self, t: float) -> _Pose:
        local = t - self.t0
        w = min(1.0, local / self.turn_time) if self.turn_time > 0 else 1.0
        heading = self.start.heading + w * self.delta
        s = self.drift * max(0.0, local - self.turn_time)
        return _Pose(self.start.x + s * math.cos(heading), self.start.y + s * math.sin(heading),
                     heading)  # fmt: skip

    def posture(self, t: float) -> Posture:
        return harvest_posture(self.kind, self.side, t - self.t0, self.body.dims, self.style)


class TransitionSegment(Segment):
    """Rising from the crop and turning to face the robot, crop in hand (seed 000)."""

    label_activity = "transition"

    def __init__(self, t0: float, duration: float, start: _Pose, body: Body, face: float,
                 from_posture: Posture) -> None:  # fmt: skip
        super().__init__(t0, duration, start, body)
        self.delta = wrap(face - start.heading)
        self.from_posture = from_posture

    def pose(self, t: float) -> _Pose:
        w = min(1.0, (t - self.t0) / self.duration)
        w = w * w * (3 - 2 * w)
        return _Pose(self.start.x, self.start.y, self.start.heading + w * self.delta)

    def posture(self, t: float) -> Posture:
        w = min(1.0, (t - self.t0) / self.duration)
        return blend_postures(self.from_posture, carry_posture(self.body.dims), w, self.body.dims)


class LoadSegment(Segment):
    label_activity = "loading"

    def __init__(self, t0: float, duration: float, start: _Pose, body: Body, style: ActivityStyle) -> None:
        super().__init__(t0, duration, start, body)
        self.style = style

    def posture(self, t: float) -> Posture:
        return loading_posture(t - self.t0, self.body.dims, self.style)


class WorkerActor:
    """Plays one mission worker's script; deterministic for a generator.

    ``robot_xy`` returns the robot's true position (for "turn to the robot" steps).
    """

    def __init__(self, spec: ms.Worker, rng: np.random.Generator,
                 robot_xy: Callable[[], tuple[float, float]], history: float = 3.0) -> None:  # fmt: skip
        self.spec = spec
        self.rng = rng
        self.body = Body(BodyDims.from_height(spec.height, spec.build, rng))
        self.gait = GaitStyle(cadence=float(rng.uniform(1.7, 2.0)),
                              arm_swing=float(rng.uniform(0.7, 1.3)))  # fmt: skip
        self.robot_xy = robot_xy
        self.queue = list(spec.script)
        x, y, h = spec.pose
        self.work_heading = h  # heading while harvesting, restored after loading
        self.segment: Segment = StandSegment(0.0, 0.0, _Pose(x, y, h), self.body)
        self.prev_posture: Posture = idle_posture(0.0, self.body.dims)
        self.blend_from: Posture | None = None
        self.history: deque[tuple[float, str, str]] = deque(maxlen=int(history / 0.05) + 2)

    def _next_segment(self, t: float) -> Segment:
        start = self.segment.pose(t)
        if not self.queue:
            return StandSegment(t, math.inf, start, self.body)
        step = self.queue[0]
        if step.at is not None and step.at > t + 1e-9:
            return StandSegment(t, step.at - t, start, self.body)
        self.queue.pop(0)
        rng, body = self.rng, self.body
        if isinstance(step, ms.WalkTo):
            seg: Segment = WalkSegment(t, start, body, step.walk_to, step.speed, self.gait)
            self.work_heading = seg.bearing  # type: ignore[attr-defined]
            return seg
        if isinstance(step, ms.Stand):
            return StandSegment(t, step.stand, start, body)
        if isinstance(step, ms.Turn):
            if step.turn == "robot":
                rx, ry = self.robot_xy()
                heading = math.atan2(ry - start.y, rx - start.x)
            else:
                heading = math.radians(float(step.turn))
                self.work_heading = heading
            return TurnSegment(t, step.duration, start, body, heading)
        if isinstance(step, ms.GestureAction):
            style = GestureStyle(tempo=step.tempo * float(rng.uniform(0.85, 1.15)),
                                 amplitude=step.amplitude * float(rng.uniform(0.85, 1.15)),
                                 hand_height=float(rng.uniform(-0.04, 0.04)),
                                 phase=float(rng.uniform(0, 2 * math.pi)))  # fmt: skip
            return GestureSegment(t, step.duration, start, body, step.gesture, style)
        if isinstance(step, ms.Harvest):
            style = ActivityStyle(tempo=step.tempo * float(rng.uniform(0.85, 1.15)),
                                  reach=float(rng.uniform(0.9, 1.1)),
                                  phase=float(rng.uniform(0, 2 * math.pi)))  # fmt: skip
            side = 1.0 if step.side == "left" else -1.0
            return HarvestSegment(t, step.duration, start, body, step.harvest, side, step.drift,
                                  style, self.work_heading)  # fmt: skip
        if isinstance(step, ms.Transition):
            rx, ry = self.robot_xy()
            face = math.atan2(ry - start.y, rx - start.x)
            return TransitionSegment(t, step.transition.duration, start, body, face,
                                     self.prev_posture)  # fmt: skip
        if isinstance(step, ms.Load):
            style = ActivityStyle(tempo=float(rng.uniform(0.8, 1.2)), reach=float(rng.uniform(0.9, 1.1)))
            return LoadSegment(t, step.load.duration, start, body, style)
        raise TypeError(f"unhandled script step {step!r}")

    def step(self, t: float) -> WorkerTruth:
        """Advance to time ``t`` [s] (monotonic) and return the worker's ground truth."""
        while t >= self.segment.end - 1e-9:
            self.segment = self._next_segment(self.segment.end if self.segment.end < math.inf else t)
            self.blend_from = None if isinstance(self.segment, TransitionSegment) else self.prev_posture
        seg = self.segment
        pose = seg.pose(t)
        posture = seg.posture(t)
        if self.blend_from is not None:
            w = (t - seg.t0) / BLEND
            if w < 1.0:
                posture = blend_postures(self.blend_from, posture, w, self.body.dims)
            else:
                self.blend_from = None
        self.prev_posture = posture
        joints = body_to_world(self.body.joints(posture), pose.x, pose.y, pose.heading)
        gesture_label, activity_label = seg.labels(t)
        self.history.append((t, gesture_label, activity_label))
        return WorkerTruth(self.spec.id, t, pose.x, pose.y, pose.heading, joints, gesture_label,
                           activity_label, type(seg).__name__.removesuffix("Segment").lower())  # fmt: skip

    def label_at(self, t: float, kind: str) -> str | None:
        """Ground-truth label ``kind`` ("gesture" or "activity") at an earlier time ``t``."""
        idx = 1 if kind == "gesture" else 2
        best = None
        for entry in self.history:
            if entry[0] <= t + 1e-9:
                best = entry[idx]
            else:
                break
        return best
