"""Turning in place to face the locked worker while the robot waits for her next gesture.

The forward camera sees only ``half_fov`` either side of the heading (27.5 deg: fx 615 px,
640 px wide); a worker standing further off gestures with an arm outside the image, and the
gesture recogniser needs both shoulders and elbows. While the robot holds for her (modes
``locked`` and ``pause``) it turns on the spot -- yaw only, no forward motion -- and never
while the outline it would sweep comes too close to anyone or to a solid box. Only the
locked worker's position is ever a target: other people are only obstacles to the sweep.

A turn starts when her elbows could leave the image, ``|bearing| + atan(reach / range) >
half_fov - margin`` (``reach``: the elbows' lateral reach from her centre line while she
gestures), and ends when ``|bearing| <= stop`` (hysteresis: she is centred, and a worker
already well inside the image does not make the robot turn away from everyone else). The
rate is proportional, ``w = sign(bearing) * clip(gain * |bearing|, min_rate, max_rate)``
[rad/s].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from agribot.config.robot import Safety
from agribot.control.safety import outline_distance
from agribot.core import frames
from agribot.core.contracts import Snapshot
from agribot.core.world import outline_points

SWEEP_STEP = math.radians(5)  # [rad] between the checked outline poses of a turn


@dataclass(frozen=True)
class Facing:
    """Turn-to-face constants (angles [rad], lengths [m], rates [rad/s], gain [1/s])."""

    half_fov: float = math.atan(320.0 / 615.0)  # the camera's narrower half field of view
    reach: float = 0.5  # her elbows' lateral reach from her centre line while gesturing
    margin: float = math.radians(2)  # kept between her elbows and the image edge
    stop: float = math.radians(3)  # a turn ends within this bearing
    gain: float = 1.5
    min_rate: float = 0.12
    max_rate: float = 0.5

    def __post_init__(self) -> None:
        if not 0.0 < self.stop < self.half_fov:
            raise ValueError("facing: need 0 < stop < half_fov")
        if not 0.0 < self.min_rate <= self.max_rate:
            raise ValueError("facing: need 0 < min_rate <= max_rate")

    @classmethod
    def for_camera(cls, fx: float, cx: float, width: int) -> Facing:
        """The defaults with the half field of view of a pinhole camera (fx, cx [px], ``width`` [px])."""
        return cls(half_fov=math.atan(min(cx, width - cx) / fx))

    def start(self, distance: float) -> float:
        """The bearing [rad] beyond which a worker ``distance`` [m] away makes the robot turn."""
        return max(self.half_fov - self.margin - math.atan2(self.reach, max(distance, 1e-6)), self.stop)


#: ``angle`` [rad] wrapped into (-pi, pi] (:func:`agribot.core.frames.wrap_angle`)
wrap = frames.wrap_angle


def worker_bearing(snap: Snapshot, track_id: int | None) -> tuple[float, float] | None:
    """Bearing [rad] of a track from the robot's heading (left positive) and its distance [m]
    from the robot's centre (the camera), or None if unknown.

    The fresh robot-frame position when the track is in this snapshot's people, else the
    tracker's world position (a coasting track), else where the lock owner was last tracked
    (``Snapshot.owner_last_seen``: her track is gone), through the estimated pose.
    """
    if track_id is None:
        return None
    person = snap.person(track_id)
    if person is not None:
        return math.atan2(person.y, person.x), math.hypot(person.x, person.y)
    where = snap.track_positions.get(track_id)
    if where is None:
        where = snap.owner_last_seen  # her track is gone: where she was last tracked
    if where is None:
        return None
    x, y, h = snap.pose
    dx, dy = where[0] - x, where[1] - y
    return wrap(math.atan2(dy, dx) - h), math.hypot(dx, dy)


def turn_rate(bearing: float, distance: float, turning: bool, facing: Facing) -> float:
    """The yaw rate [rad/s] towards a worker at ``bearing`` [rad], ``distance`` [m]; 0 if no turn.

    ``turning`` says whether the previous tick was turning (hysteresis: ``stop`` then applies,
    else ``facing.start(distance)``).
    """
    if abs(bearing) <= (facing.stop if turning else facing.start(distance)):
        return 0.0
    rate = min(max(facing.gain * abs(bearing), facing.min_rate), facing.max_rate)
    return math.copysign(rate, bearing)


def _robot_frame_points(snap: Snapshot) -> list[tuple[float, float]]:
    """Everyone the robot knows of, robot frame [m]: fresh people, the safety side's ``nearby``
    (proximity ring, recently lost tracks), then the tracker's coasting tracks."""
    pts = [(p.x, p.y) for p in snap.people] + list(snap.nearby)
    fresh = {p.track_id for p in snap.people}
    for tid, (wx, wy) in snap.track_positions.items():
        if tid not in fresh:
            pts.append(frames.world_to_robot(wx, wy, snap.pose))
    return pts


def sweep_blocked(snap: Snapshot, angle: float, length: float, width: float, safety: Safety,
                  clearance: Callable[[np.ndarray], np.ndarray] | None) -> str | None:  # fmt: skip
    """Why turning the robot in place by ``angle`` [rad] is unsafe, or None.

    The outline (``length`` x ``width`` [m]) is checked every ``SWEEP_STEP`` over the whole
    turn. Blocked when it would come closer to any person the robot knows of (tracked,
    coasting, or only in the snapshot's ``nearby``) than ``min_gap +
    perception_margin`` and closer than that person already is, or (with the map's
    ``clearance``) closer to a solid box than ``obstacle_margin`` and than it already is.
    """
    n = max(math.ceil(abs(angle) / SWEEP_STEP), 1)
    phis = np.linspace(0.0, angle, n + 1)[1:]
    limit = safety.min_gap + safety.perception_margin
    for px, py in _robot_frame_points(snap):
        now = outline_distance(px, py, length, width)
        for phi in phis:  # the robot turning by phi == the point turning by -phi in its frame
            gap = outline_distance(*frames.unrotate(px, py, float(phi)), length, width)
            if gap < limit and gap < now - 1e-3:
                return f"a person {gap:.2f} m from the turning outline"
    if clearance is None:
        return None
    x, y, h = snap.pose
    local = outline_points(length, width)

    def outline_at(heading: float) -> np.ndarray:
        return np.stack(frames.robot_to_world(local[:, 0], local[:, 1], (x, y, heading)), 1)

    now = float(clearance(outline_at(h)).min())
    swept = np.concatenate([outline_at(h + float(phi)) for phi in phis])
    after = float(clearance(swept).min())
    if after < min(safety.obstacle_margin, now - 1e-3):
        return f"an obstacle {after:.2f} m from the turning outline"
    return None
