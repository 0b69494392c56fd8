"""Helpers for the live-robot tests: real Zenoh peers on 127.0.0.1 and a scripted robot.

Each test opens peers with explicit endpoints on a free port, multicast scouting off, so tests
never see each other or the LAN. The robot plays frames of simulated workers (replay_fakes: the
image carries its index, the registered fake pose backend returns that frame's keypoints) with
aligned depth, camera info and odometry at 10 Hz, as a RealSense on a ROS 2 base would.
"""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from replay_fakes import FAKE, depth_image, indexed_frame, register_fake

from agribot.live.brain import StackBrain
from agribot.live.config import LiveConfig
from agribot.live.node import LiveNode
from agribot.live.robot_peer import RobotPeer
from agribot.live.session import SessionOptions, open_session
from agribot.mission import Mission
from agribot.pose.base import build_backend
from agribot.sources.base import Intrinsics
from agribot.sources.odometry import PlanarPose

INTRINSICS = Intrinsics(615.0, 615.0, 320.0, 240.0, 640, 480)
TEST_STALE = 0.3  # [s] stale limits in these tests (the default is 0.5)
STILL = PlanarPose(0.0, 0.0, 0.0)  # the robot's odometry while it stands


def free_endpoint() -> str:
    """A TCP endpoint on 127.0.0.1 with a port free right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"tcp/127.0.0.1:{s.getsockname()[1]}"


def live_config(**changes: Any) -> LiveConfig:
    """The default topics with the tests' stale limits."""
    return LiveConfig.model_validate({"stale": {"camera": TEST_STALE, "odom": TEST_STALE},
                                      "tick_overrun": TEST_STALE} | changes)  # fmt: skip


@contextlib.contextmanager
def session(listen: str | None = None, connect: str | None = None) -> Iterator[Any]:
    s = open_session(SessionOptions(listen=(listen,) if listen else (), connect=(connect,) if connect else ()))
    try:
        yield s
    finally:
        s.close()


@dataclass
class Script:
    """What the robot plays: per 0.1 s frame the people's keypoints and camera depths."""

    keypoints: list[list[np.ndarray]]
    depths: list[list[np.ndarray]]
    index: int = 0

    def publish(self, robot: RobotPeer, camera: bool = True, odom: bool = True,
                pose: PlanarPose = STILL) -> None:  # fmt: skip
        """Publish the next frame now (camera: image, depth, info; odom: the base's pose)."""
        stamp = time.time_ns()
        if odom:
            robot.odometry(pose, stamp)
        if camera:
            i = min(self.index, len(self.keypoints) - 1)
            robot.camera_info(INTRINSICS, stamp)
            robot.depth(depth_image(self.keypoints[i], self.depths[i]), stamp)
            robot.color(indexed_frame(i), stamp)
            self.index += 1


class SlowOnce:
    """A pose backend that takes ``seconds`` longer on the next image after :meth:`arm` (a slow frame)."""

    def __init__(self, backend: Any) -> None:
        self.backend, self.name = backend, f"slow-once {backend.name}"
        self._delay = 0.0
        self.slow_started: float | None = None

    def arm(self, seconds: float) -> None:
        self._delay = seconds

    def estimate(self, image: np.ndarray) -> Any:
        if self._delay:
            delay, self._delay = self._delay, 0.0
            self.slow_started = time.monotonic()
            time.sleep(delay)  # sleeps release the GIL, as onnxruntime does while it computes
        return self.backend.estimate(image)

    def close(self) -> None:
        self.backend.close()


@dataclass
class Running:
    """A live node running in a thread of the test process."""

    node: LiveNode
    thread: threading.Thread
    backend: SlowOnce
    result: dict[str, Any] = field(default_factory=dict)

    def __enter__(self) -> Running:
        return self

    def __exit__(self, *exc: object) -> None:
        if self.thread.is_alive():  # a failed test: stop the node before its session closes
            self.node.request_stop()
            self.thread.join(10.0)

    def stop(self, timeout: float = 10.0) -> int:
        self.node.request_stop()
        self.thread.join(timeout)
        assert not self.thread.is_alive(), "the live node did not stop"
        return self.result["code"]


def start_node(stack_session: Any, mission: Mission, config: LiveConfig, out: Path | None,
               wrap: Callable[[StackBrain], Any] | None = None) -> Running:  # fmt: skip
    """A LiveNode with the real stack (fake pose backend) running in a thread until stopped."""
    backend = SlowOnce(build_backend(FAKE))
    brain = StackBrain(mission)
    node = LiveNode(stack_session, config, wrap(brain) if wrap else brain, backend, brain.tick, out)
    running = Running(node, threading.Thread(target=lambda: None), backend)

    def run() -> None:
        running.result["code"] = node.run(None, handle_signals=False)

    running.thread = threading.Thread(target=run, name="live-node", daemon=True)
    running.thread.start()
    return running


def play_until(robot: RobotPeer, script: Script, done: Callable[[], bool], timeout: float,
               camera: bool = True, odom: bool = True) -> bool:  # fmt: skip
    """Publish at 10 Hz until ``done()`` or ``timeout`` [s]; True when done."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        script.publish(robot, camera=camera, odom=odom)
        if done():
            return True
        time.sleep(0.1)
    return False


def moving(robot: RobotPeer) -> Callable[[], bool]:
    """Done once the last command the robot got drives it forward."""

    def check() -> bool:
        cmds = robot.commands_since(time.monotonic() - 0.3)
        return bool(cmds) and cmds[-1].v > 0.05

    return check


def first_zero_after(robot: RobotPeer, t: float, timeout: float = 3.0) -> float | None:
    """Seconds from ``t`` [monotonic] to the first zero command after it (None: none within ``timeout``)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        zeros = [c for c in robot.commands_since(t) if c.v == 0.0 and c.w == 0.0]
        if zeros:
            return zeros[0].at - t
        time.sleep(0.01)
    return None


def register(keypoints: list[list[np.ndarray]]) -> None:
    """Make the fake pose backend return ``keypoints`` (per frame index)."""
    register_fake(keypoints)


def two_worker_mission(duration: float = 16.0) -> Mission:
    """Ana, 3.5 m ahead, waves (lock) and beckons (follow); Ben, beside her, shows a fist (pause)
    and raises his hand (unlock) while she holds the lock: both must be ignored, he is not locked."""
    return Mission.model_validate({
        "name": "live_two", "seed": 5, "duration": duration,
        "robot": {"pose": [0.0, 0.0, 0.0], "camera": {"pitch_deg": 10, "fx": 615.0, "fy": 615.0}},
        "workers": [
            {"id": "ana", "height": 1.62, "pose": [3.5, 0.5, 3.14159],
             "script": [{"at": 1.0, "gesture": "left_hand_wave"}, {"stand": 0.5},
                        {"gesture": "left_hand_come"}, {"stand": 20}]},
            {"id": "ben", "height": 1.80, "pose": [4.2, -1.3, 3.14159],
             "script": [{"at": 3.5, "gesture": "left_fist"}, {"stand": 1.0},
                        {"gesture": "left_hand_raise"}, {"stand": 20}]},
        ],
        "perception": {"pixel_sigma": 0.0, "depth_sigma": 0.0, "joint_dropout": 0.0},
    })  # fmt: skip
