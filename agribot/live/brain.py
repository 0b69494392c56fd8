"""The seam between the live transport and the robot stack: one Protocol, one adapter.

The live node needs only this from the stack: step once on a perceived frame (an image with
depth, intrinsics, the robot's odometry pose and the people a pose backend already found on it)
and the operator's reset flag, and get back the governed command and what was decided.
:class:`RobotBrain` is that Protocol; :class:`StackBrain` implements it over the one robot stack
(:class:`agribot.stack.RobotStack`, issue 19), the same step the simulator and the recording
runners take.

Pose runs in the live node's own thread (a slow frame must not delay the watchdog), so the
stack is built with :class:`Precomputed` as its pose backend: it hands the stack the detections
the worker found on exactly that image, and the stack does the rest (depth sampling, Eq 12-14,
tracking, recognisers, gate, tree, control, governor, event log).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from agribot.core.sensing import CameraImage, SensorFrame
from agribot.core.vocabulary import Mode
from agribot.mission import Mission
from agribot.pose.base import PoseDetection
from agribot.replay.runner import check_recording_mission
from agribot.sources.base import Frame
from agribot.stack import RobotStack


@dataclass(frozen=True)
class BrainStep:
    """One step's outcome: the governed ``v`` [m/s], ``w`` [rad/s] in base_link; the mode; the
    locked track; this step's event records (the stack's ``mode_change``, ``command_accepted`` /
    ``command_ignored``, ``lock_released``, ``safety``, ... and one ``tick``); the governor's
    active rules; how many people are tracked in view; ``estop`` whether the emergency stop is
    latched in the stack."""

    v: float
    w: float
    mode: str
    locked: int | None
    events: list[dict[str, Any]] = field(default_factory=list)
    interventions: tuple[str, ...] = ()
    people: int = 0
    estop: bool = False


class RobotBrain(Protocol):
    """What the live node steps: perceived frame in, governed command and decisions out."""

    def step(self, frame: Frame, detections: list[PoseDetection], operator_reset: bool) -> BrainStep:
        """Step once on ``frame`` (``frame.t`` [s] increasing; ``frame.pose`` odometry) with its people."""
        ...


class Precomputed:
    """A pose backend that returns what the live node's pose worker found on the same image."""

    name = "precomputed"

    def __init__(self) -> None:
        self._image: np.ndarray | None = None
        self._detections: list[PoseDetection] = []

    def hand(self, image: np.ndarray, detections: list[PoseDetection]) -> None:
        """The next :meth:`estimate` of ``image`` returns ``detections``."""
        self._image, self._detections = image, detections

    def estimate(self, image: np.ndarray) -> list[PoseDetection]:
        if image is not self._image:
            raise RuntimeError("the stack asked for people on an image the pose worker did not see")
        return self._detections

    def close(self) -> None:
        pass


class StackBrain:
    """:class:`RobotBrain` over :class:`agribot.stack.RobotStack`.

    ``mission`` gives the stack's configuration (robot, camera height and pitch, gestures, gate,
    safety, following, authority; a live robot has no ground truth, so the recognisers are the
    neural ones, as on a recording). The stack's event records are drained every step, so memory
    stays flat on a long run.
    """

    def __init__(self, mission: Mission, body_height: float | None = None) -> None:
        self.mission = check_recording_mission(mission)
        self.pose = Precomputed()
        kwargs: dict[str, Any] = {} if body_height is None else {"body_height": body_height}
        self.stack = RobotStack(self.mission.stack_config(), pose_backend=self.pose, start_pose=(0.0, 0.0, 0.0),
                                **kwargs)  # fmt: skip

    @property
    def tick(self) -> float:
        """The stack's tick [s]."""
        return self.stack.tick

    def step(self, frame: Frame, detections: list[PoseDetection], operator_reset: bool) -> BrainStep:
        self.pose.hand(frame.color, detections)
        out = self.stack.step(SensorFrame(t=frame.t, image=CameraImage(frame.color, frame.depth, frame.intrinsics),
                                          pose=frame.pose, operator_reset=operator_reset))  # fmt: skip
        records = self.stack.events.records
        events = list(records)
        records.clear()
        events.append({
            "t": round(frame.t, 6), "type": "tick", "frame": frame.index, "mode": out.mode.value,
            "v": round(out.v, 4), "w": round(out.w, 4), "locked_track": out.locked,
            "distance_m": None if out.distance is None else round(out.distance, 3),
            "pose": None if frame.pose is None else [round(x, 4) for x in frame.pose],
            "people": [{"track": p.track, "depth": p.depth, "gesture": p.gesture, "activity": p.activity,
                        "distance_m": None if p.distance is None else round(p.distance, 3)} for p in out.detections],
        })  # fmt: skip
        tracked = sum(1 for p in out.detections if p.track is not None)
        return BrainStep(out.v, out.w, out.mode.value, out.locked, events, tuple(out.command.interventions), tracked,
                         out.mode is Mode.ESTOP)  # fmt: skip
