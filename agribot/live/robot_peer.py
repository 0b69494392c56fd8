"""A scripted ROS 2 robot on Zenoh: publishes what a camera, a base and a GNSS receiver would,
and records what comes back. The tests and ``agribot live --bench`` drive the live node with it.

It speaks exactly what zenoh-bridge-ros2dds would put on Zenoh for a ROS 2 robot: CDR bytes of
sensor_msgs/Image (bgr8 colour, 32FC1 or 16UC1 depth), CameraInfo, nav_msgs/Odometry,
NavSatFix and std_msgs/Bool|Empty (the operator's reset) under the bridge's keys, and it
subscribes to cmd_vel (Twist or TwistStamped), the state (JSON String) and the diagnostics.
Stamps are nanoseconds of ``time.time_ns()`` unless given.
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from agribot.core.sensing import Intrinsics
from agribot.live.config import LiveConfig
from agribot.live.keys import bridge_key
from agribot.live.messages import (
    DIAGNOSTIC_ARRAY,
    bool_msg,
    camera_info_msg,
    decode_twist,
    deserialize,
    empty_msg,
    image_msg,
    navsatfix_msg,
    odometry_msg,
    serialize,
)
from agribot.sources.odometry import PlanarPose


@dataclass(frozen=True)
class Received:
    """A velocity command as the robot got it: arrival [s, monotonic], v [m/s], w [rad/s]."""

    at: float
    v: float
    w: float


class RobotPeer:
    """Publishers for the robot's sensors and recorders of what agribot sends, on ``session``."""

    def __init__(self, session: Any, config: LiveConfig) -> None:
        self.session, self.config = session, config
        t = config.topics

        def key(topic: str) -> str:
            return bridge_key(config.resolve(topic), config.bridge_namespace)

        self._pubs = {name: session.declare_publisher(key(topic)) for name, topic in
                      (("color", t.color), ("depth", t.depth), ("info", t.camera_info), ("odom", t.odom),
                       ("gnss", t.gnss), ("reset", t.estop_reset)) if topic}  # fmt: skip
        self._lock = threading.Lock()
        self.commands: list[Received] = []
        self.states: list[tuple[float, dict[str, Any]]] = []
        self.diagnostics: list[tuple[float, Any]] = []
        stamped = config.cmd_type == "twist_stamped"
        self._subs = [
            session.declare_subscriber(key(t.cmd_vel), lambda s: self._on_cmd(s.payload.to_bytes(), stamped)),
            session.declare_subscriber(key(t.state), lambda s: self._on_state(s.payload.to_bytes())),
            session.declare_subscriber(key(t.diagnostics), lambda s: self._on_diag(s.payload.to_bytes())),
        ]

    # ------------------------------------------------------------------ publishing
    def color(self, bgr: np.ndarray, stamp: int | None = None) -> int:
        """Publish a bgr8 image; returns its stamp [ns]."""
        stamp = time.time_ns() if stamp is None else stamp
        self._pubs["color"].put(serialize(image_msg(stamp, bgr, "bgr8")))
        return stamp

    def depth(self, metres: np.ndarray, stamp: int, encoding: str = "32FC1") -> None:
        """Publish an aligned depth image: float32 [m] as 32FC1, or millimetres as 16UC1."""
        arr = metres.astype(np.float32) if encoding == "32FC1" else (metres * 1000).round().astype(np.uint16)
        self._pubs["depth"].put(serialize(image_msg(stamp, arr, encoding)))

    def camera_info(self, intr: Intrinsics, stamp: int | None = None) -> None:
        self._pubs["info"].put(serialize(camera_info_msg(time.time_ns() if stamp is None else stamp, intr)))

    def odometry(self, pose: PlanarPose, stamp: int | None = None) -> None:
        self._pubs["odom"].put(serialize(odometry_msg(time.time_ns() if stamp is None else stamp, pose)))

    def fix(self, lat: float, lon: float, stamp: int | None = None) -> None:
        self._pubs["gnss"].put(serialize(navsatfix_msg(time.time_ns() if stamp is None else stamp, lat, lon)))

    def reset(self, value: bool = True) -> None:
        """The operator's e-stop reset (a Bool, or an Empty when the config says so)."""
        msg = empty_msg() if self.config.reset_type == "empty" else bool_msg(value)
        self._pubs["reset"].put(serialize(msg))

    # ------------------------------------------------------------------ receiving
    def _on_cmd(self, raw: bytes, stamped: bool) -> None:
        v, w = decode_twist(raw, stamped)
        with self._lock:
            self.commands.append(Received(time.monotonic(), v, w))

    def _on_state(self, raw: bytes) -> None:
        state = json.loads(deserialize(raw, "std_msgs/msg/String").data)
        with self._lock:
            self.states.append((time.monotonic(), state))

    def _on_diag(self, raw: bytes) -> None:
        msg = deserialize(raw, DIAGNOSTIC_ARRAY)
        with self._lock:
            self.diagnostics.append((time.monotonic(), msg))

    def commands_since(self, t: float) -> list[Received]:
        """Commands that arrived at or after ``t`` [s, monotonic]."""
        with self._lock:
            return [c for c in self.commands if c.at >= t]

    def last_state(self) -> dict[str, Any] | None:
        with self._lock:
            return self.states[-1][1] if self.states else None

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        for p in self._pubs.values():
            p.undeclare()
