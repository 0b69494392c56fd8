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

import math
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from agribot.core.geodesy import LocalFrame
from agribot.core.sensing import CameraImage, Odometry, SensorFrame
from agribot.core.vocabulary import Mode
from agribot.live.messages import Fix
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
    latched in the stack; ``pose`` the robot's pose the stack used (x, y [m], heading [rad]: the
    odometry frame, or the map's east-north frame when GNSS is fused)."""

    v: float
    w: float
    mode: str
    locked: int | None
    events: list[dict[str, Any]] = field(default_factory=list)
    interventions: tuple[str, ...] = ()
    people: int = 0
    estop: bool = False
    pose: tuple[float, float, float] = (0.0, 0.0, 0.0)


class RobotBrain(Protocol):
    """What the live node steps: perceived frame in, governed command and decisions out."""

    def step(self, frame: Frame, detections: list[PoseDetection], operator_reset: bool,
             fix: Fix | None = None) -> BrainStep:  # fmt: skip
        """Step once on ``frame`` (``frame.t`` [s] increasing; ``frame.pose`` odometry) with its people;
        ``fix`` a GNSS fix that arrived since the last step (None: none)."""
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

    ``localisation``: ``odometry`` hands the stack the odometry pose as it is (people are tracked
    in the odometry frame); ``odometry_gnss`` feeds the stack's localiser (a Kalman filter) with
    the odometry's displacement since the last step, turned into the map's east-north frame by
    ``odom_heading_deg`` (the odom frame's x axis, CCW from east: 0 for an ENU-aligned odom frame),
    and corrects it with each GNSS fix, converted to the map's east-north frame at
    ``world.origin``.
    """

    def __init__(self, mission: Mission, body_height: float | None = None,
                 localisation: str = "odometry", odom_heading_deg: float = 0.0) -> None:  # fmt: skip
        self.mission = check_recording_mission(mission)
        if localisation not in ("odometry", "odometry_gnss"):
            raise ValueError(f"unknown localisation {localisation!r}")
        self.fuse_gnss = localisation == "odometry_gnss"
        self.odom_heading = math.radians(odom_heading_deg)
        origin = self.mission.world.origin
        self.local = LocalFrame(origin.lat, origin.lon)
        self._last: tuple[float, tuple[float, float, float]] | None = None  # (t, odometry pose) of the last step
        self.pose = Precomputed()
        kwargs: dict[str, Any] = {} if body_height is None else {"body_height": body_height}
        self.stack = RobotStack(self.mission.stack_config(), pose_backend=self.pose, start_pose=(0.0, 0.0, 0.0),
                                **kwargs)  # fmt: skip

    @property
    def tick(self) -> float:
        """The stack's tick [s]."""
        return self.stack.tick

    def _odometry(self, t: float, pose: tuple[float, float, float] | None) -> Odometry | None:
        """The dead-reckoning input since the last step: signed forward speed [m/s] from the odometry
        displacement, the world heading (odometry yaw + the odom frame's bearing) [rad], dt [s]."""
        if pose is None:
            return None
        last, self._last = self._last, (t, pose)
        if last is None:
            return Odometry(0.0, pose[2] + self.odom_heading, 1e-3)
        dt = max(t - last[0], 1e-3)
        dx, dy = pose[0] - last[1][0], pose[1] - last[1][1]
        forward = math.hypot(dx, dy) * (1.0 if dx * math.cos(pose[2]) + dy * math.sin(pose[2]) >= 0.0 else -1.0)
        return Odometry(forward / dt, pose[2] + self.odom_heading, dt)

    def step(self, frame: Frame, detections: list[PoseDetection], operator_reset: bool,
             fix: Fix | None = None) -> BrainStep:  # fmt: skip
        self.pose.hand(frame.color, detections)
        image = CameraImage(frame.color, frame.depth, frame.intrinsics)
        if self.fuse_gnss:
            gnss = self.local.to_local(fix.lat, fix.lon) if fix is not None and fix.ok else None
            sensed = SensorFrame(t=frame.t, image=image, odometry=self._odometry(frame.t, frame.pose), gnss=gnss,
                                 operator_reset=operator_reset)  # fmt: skip
        else:
            sensed = SensorFrame(t=frame.t, image=image, pose=frame.pose, operator_reset=operator_reset)
        out = self.stack.step(sensed)
        records = self.stack.events.records
        events = list(records)
        records.clear()
        events.append({
            "t": round(frame.t, 6), "type": "tick", "frame": frame.index, "mode": out.mode.value,
            "v": round(out.v, 4), "w": round(out.w, 4), "locked_track": out.locked,
            "distance_m": None if out.distance is None else round(out.distance, 3),
            "odometry": None if frame.pose is None else [round(x, 4) for x in frame.pose],
            "pose": [round(out.pose.x, 4), round(out.pose.y, 4), round(out.pose.heading, 4)],
            "people": [{"track": p.track, "depth": p.depth, "gesture": p.gesture, "activity": p.activity,
                        "distance_m": None if p.distance is None else round(p.distance, 3)} for p in out.detections],
        })  # fmt: skip
        tracked = sum(1 for p in out.detections if p.track is not None)
        return BrainStep(out.v, out.w, out.mode.value, out.locked, events, tuple(out.command.interventions), tracked,
                         out.mode is Mode.ESTOP, (out.pose.x, out.pose.y, out.pose.heading))  # fmt: skip
