"""The robot's pose from wheel/visual odometry (nav_msgs/Odometry), looked up at an image's time.

A moving camera needs the robot's pose at the instant each image was taken, so people can be
tracked in the odometry frame (``odom``: fixed to the ground where the robot started, x forward
at start, z up, REP 105) while the robot drives and turns. Odometry arrives at its own rate
(20-100 Hz on farm platforms); :class:`OdometryTrack` keeps a short history and interpolates
to a camera stamp.
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass
from typing import Any

#: History kept [s]: images older than this against the newest odometry are not expected.
HISTORY_S = 2.0


@dataclass(frozen=True)
class PlanarPose:
    """A robot pose in the odometry frame: x, y [m], heading (yaw about z) [rad]; ``v`` [m/s] forward
    speed and ``w`` [rad/s] yaw rate, where the message had them."""

    x: float
    y: float
    heading: float
    v: float = 0.0
    w: float = 0.0

    def as_tuple(self) -> tuple[float, float, float]:
        """(x, y, heading), the form :class:`agribot.sources.base.Frame` carries."""
        return (self.x, self.y, self.heading)


def yaw_of_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] of a unit quaternion (x, y, z, w): atan2(2(wz + xy), 1 - 2(y² + z²))."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def planar_pose(msg: Any) -> PlanarPose:
    """A ``nav_msgs/msg/Odometry`` message (rosbags object) -> :class:`PlanarPose`; a non-finite
    pose raises ValueError (a broken odometry must not place people)."""
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    tw = msg.twist.twist
    pose = PlanarPose(float(p.x), float(p.y), yaw_of_quaternion(q.x, q.y, q.z, q.w),
                      float(tw.linear.x), float(tw.angular.z))  # fmt: skip
    if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.heading)):
        raise ValueError(f"non-finite odometry pose {pose}")
    return pose


def stamp_ns(msg: Any) -> int:
    """A message's header stamp in integer nanoseconds."""
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


class OdometryTrack:
    """Stamped poses (ns) in arrival order; :meth:`at` interpolates to a stamp.

    Between two poses the position is interpolated linearly and the heading along the shorter
    arc; before the first or after the last the nearest pose is held (no extrapolation: an
    odometry that stops is caught by the live watchdog's stale limit, not guessed past).
    """

    def __init__(self, history_s: float = HISTORY_S) -> None:
        self._stamps: deque[int] = deque()
        self._poses: deque[PlanarPose] = deque()
        self._history_ns = round(history_s * 1e9)

    def __len__(self) -> int:
        return len(self._stamps)

    def add(self, stamp: int, pose: PlanarPose) -> None:
        """Append a pose stamped ``stamp`` [ns]; an out-of-order stamp is dropped."""
        if self._stamps and stamp < self._stamps[-1]:
            return
        self._stamps.append(stamp)
        self._poses.append(pose)
        while self._stamps and self._stamps[0] < stamp - self._history_ns:
            self._stamps.popleft()
            self._poses.popleft()

    def latest(self) -> PlanarPose | None:
        """The newest pose, or None before the first."""
        return self._poses[-1] if self._poses else None

    def at(self, stamp: int) -> PlanarPose | None:
        """The pose at ``stamp`` [ns], or None before any odometry."""
        if not self._stamps:
            return None
        stamps = list(self._stamps)
        i = bisect.bisect_left(stamps, stamp)
        if i == 0:
            return self._poses[0]
        if i == len(stamps):
            return self._poses[-1]
        t0, t1 = stamps[i - 1], stamps[i]
        a, b = self._poses[i - 1], self._poses[i]
        f = (stamp - t0) / (t1 - t0) if t1 > t0 else 1.0
        dh = math.atan2(math.sin(b.heading - a.heading), math.cos(b.heading - a.heading))
        heading = math.atan2(math.sin(a.heading + f * dh), math.cos(a.heading + f * dh))
        return PlanarPose(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), heading, a.v + f * (b.v - a.v),
                          a.w + f * (b.w - a.w))  # fmt: skip
