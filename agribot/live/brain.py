"""The seam between the live transport and the robot stack: one Protocol, one adapter.

The live node needs only this from the stack: step once on a perceived frame (an image with
depth, intrinsics, the robot's odometry pose and the people a pose backend found on it) and the
operator's reset flag, and get back the governed command and what was decided. :class:`RobotBrain`
is that Protocol; :class:`ReplayBrain` implements it over the recording runner's tick
(:class:`agribot.replay.runner.ReplayRunner`: tracker, recognisers, command gate, tree,
controllers, smoother, governor), calling into it rather than copying it. When the one
``RobotStack`` of issue 19 lands, an adapter over its ``step`` replaces this one and nothing else
in :mod:`agribot.live` changes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

from agribot.mission import Mission
from agribot.pose.base import PoseBackend, PoseDetection
from agribot.replay.runner import ReplayRunner
from agribot.sources.base import Frame
from behaviours.types import Mode


@dataclass(frozen=True)
class BrainStep:
    """One step's outcome: the governed ``v`` [m/s], ``w`` [rad/s] in base_link; the mode; the
    locked track; this step's events (``mode_change``, ``command_accepted``/``command_ignored``,
    ``safety``, ``tick``: the recording runner's event records); the governor's active rules;
    how many people are tracked in view; ``estop`` whether the emergency stop is latched in the stack."""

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


class _NoFrames:
    """The live node feeds frames itself: the runner's own frame loop is never used."""

    name = "live"
    fps: float | None = None
    has_depth = True
    frame_size: tuple[int, int] | None = None
    first_intrinsics = None

    def __iter__(self) -> Any:
        return iter(())

    def close(self) -> None:
        pass


class ReplayBrain:
    """:class:`RobotBrain` over :class:`ReplayRunner`'s tick.

    ``mission`` gives the stack's configuration (robot, camera height and pitch, gestures, gate,
    safety, following, authority); ``camera_offset`` (x forward, y left) [m] where the camera sits
    on the robot. The runner's in-memory log is drained every step, so memory stays flat on a
    long run.
    """

    def __init__(self, mission: Mission, backend: PoseBackend, camera_offset: tuple[float, float] = (0.0, 0.0),
                 body_height: float | None = None) -> None:  # fmt: skip
        kwargs: dict[str, Any] = {"camera_offset": camera_offset}
        if body_height is not None:
            kwargs["body_height"] = body_height
        self.runner = ReplayRunner(mission, _NoFrames(), backend, **kwargs)
        self.mission = self.runner.mission

    @property
    def tick(self) -> float:
        """The stack's tick [s]."""
        return self.runner.dt

    def step(self, frame: Frame, detections: list[PoseDetection], operator_reset: bool) -> BrainStep:
        r = self.runner.tick(frame, operator_reset=operator_reset, detections=detections)
        log = self.runner.log
        events = list(log.events)
        log.events.clear()
        for series in (log.t, log.mode, log.v, log.w, log.distance, log.estimated, *log.times.values()):
            series.clear()
        tracked = sum(1 for p in r.people if p.track is not None)
        return BrainStep(r.v, r.w, r.mode.value, r.locked, events, r.interventions, tracked, r.mode is Mode.ESTOP)
