"""Pose estimation in its own thread, on the newest camera image at the tick rate.

The worker waits for a colour image newer than the last it used, skips it unless a tick is due
(the first image at or after each tick time, by header stamp, as the recording runner does),
decodes it, pairs it with the aligned depth image of the nearest stamp (within a tolerance),
attaches the camera intrinsics and the robot's odometry pose at the image's stamp, runs the
pose backend and posts the result to a latest-only mailbox. Images that arrive while it works
are overwritten in their mailbox, never queued: a slow network makes the robot act on fewer,
never older, images.

A thread suffices: onnxruntime (the YOLO-pose backend) and OpenCV release the GIL while they
compute, so the watchdog thread keeps its period while a 100+ ms frame is in the network.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from agribot.core.sensing import Intrinsics
from agribot.live.mailbox import Latest
from agribot.live.messages import StampedImage, decode_image_bytes
from agribot.pose.base import PoseBackend, PoseDetection
from agribot.sources.base import Frame
from agribot.sources.odometry import PlanarPose

#: How long a colour image waits for its aligned depth image [s] before going on without.
DEPTH_WAIT = 0.05


@dataclass(frozen=True)
class Perceived:
    """One image through the pose backend.

    ``frame.t`` [s] is the image's stamp since the first image; ``arrived`` [s, monotonic] when
    its bytes reached us; ``pose_s`` [s] the backend's time; ``stamp`` [ns] the header stamp.
    """

    frame: Frame
    detections: list[PoseDetection]
    arrived: float
    pose_s: float
    decode_s: float
    stamp: int


class TickGate:
    """Due once per tick of ``dt`` [s]: the first stamp at or after each tick time."""

    def __init__(self, dt: float) -> None:
        self.dt = dt
        self._next: float | None = None

    def due(self, t: float) -> bool:
        """Whether an image at ``t`` [s] is due; a due image moves the next tick on."""
        if self._next is not None and t + 1e-6 < self._next:
            return False
        last = t if self._next is None else self._next
        self._next = max(last + self.dt, t + 0.5 * self.dt)
        return True


class DepthPairer:
    """Keeps the last few raw depth messages; finds the one stamped nearest a colour image."""

    def __init__(self, topic: str, tolerance_s: float, keep: int = 6) -> None:
        self.topic, self.tolerance_ns = topic, round(tolerance_s * 1e9)
        self._raw: list[bytes] = []
        self._decoded: dict[int, StampedImage] = {}  # id(raw) -> decoded
        self._keep = keep
        self._lock = threading.Lock()
        self.last_arrival = -math.inf  # [s, monotonic] of the newest depth message

    def add(self, raw: bytes) -> None:
        """Store one depth message's CDR bytes (from a Zenoh callback)."""
        with self._lock:
            self._raw.append(raw)
            del self._raw[: -self._keep]
            self.last_arrival = time.monotonic()

    def nearest(self, stamp: int, shape: tuple[int, int]) -> np.ndarray | None:
        """The depth (H, W) float32 [m] nearest ``stamp`` [ns] within the tolerance and of ``shape``, or None."""
        with self._lock:
            raws = list(self._raw)
        live = {id(r) for r in raws}
        self._decoded = {k: v for k, v in self._decoded.items() if k in live}
        best: StampedImage | None = None
        for raw in raws:
            img = self._decoded.get(id(raw))
            if img is None:
                img = self._decoded[id(raw)] = decode_image_bytes(raw, self.topic)
            if best is None or abs(img.stamp - stamp) < abs(best.stamp - stamp):
                best = img
        if best is None or abs(best.stamp - stamp) > self.tolerance_ns or best.array.shape != shape:
            return None
        return best.array


class PoseWorker(threading.Thread):
    """Runs ``backend`` on images from ``images`` (raw CDR bytes) into ``out``.

    ``pose_at(stamp)`` the robot's odometry pose at a stamp [ns]; ``intrinsics()`` the latest camera info
    (None: unknown). An exception in the backend or a decoder is kept in ``error`` and ends the
    thread; the node sees it and stops the robot.
    """

    def __init__(self, backend: PoseBackend, images: Latest[bytes], out: Latest[Perceived], tick: float,
                 topic: str, depth: DepthPairer | None, pose_at: Callable[[int], PlanarPose | None],
                 intrinsics: Callable[[], Intrinsics | None]) -> None:  # fmt: skip
        super().__init__(name="agribot-pose", daemon=True)
        self.backend, self.images, self.out, self.topic = backend, images, out, topic
        self.depth, self.pose_at, self.intrinsics = depth, pose_at, intrinsics
        self.gate = TickGate(tick)
        self._stop_event = threading.Event()
        self.error: BaseException | None = None
        self.busy_since: float | None = None  # monotonic start of the frame in work
        self.processed = 0
        self.skipped = 0  # images not due for a tick
        self._t0: int | None = None

    def run(self) -> None:
        try:
            while not self._stop_event.is_set():
                got = self.images.take(timeout=0.1)
                if got is None:
                    continue
                self._one(got.item, got.arrived)
        except BaseException as exc:  # reported to the node, which stops the robot
            self.error = exc

    def _one(self, raw: bytes, arrived: float) -> None:
        t_start = time.perf_counter()
        image = decode_image_bytes(raw, self.topic)
        t0 = self._t0 = image.stamp if self._t0 is None else self._t0
        t = (image.stamp - t0) * 1e-9
        if not self.gate.due(t):
            self.skipped += 1
            return
        self.busy_since = time.monotonic()
        depth = self._depth_for(image)
        at = self.pose_at(image.stamp)
        frame = Frame(t=t, index=self.processed, color=image.array, depth=depth, intrinsics=self.intrinsics(),
                      pose=None if at is None else at.as_tuple())  # fmt: skip
        decode_s = time.perf_counter() - t_start
        t_pose = time.perf_counter()
        detections = self.backend.estimate(image.array)
        pose_s = time.perf_counter() - t_pose
        self.processed += 1
        self.busy_since = None
        self.out.put(Perceived(frame, detections, arrived, pose_s, decode_s, image.stamp))

    def _depth_for(self, image: StampedImage) -> np.ndarray | None:
        """The aligned depth for ``image``, waiting up to ``DEPTH_WAIT`` [s] for it: colour and depth
        travel as separate topics, so the depth of the same instant may land just after the colour.
        Only a live depth stream (a message within the last second) is waited for."""
        if self.depth is None:
            return None
        if time.monotonic() - self.depth.last_arrival > 1.0:
            return self.depth.nearest(image.stamp, image.array.shape[:2])
        give_up = time.monotonic() + DEPTH_WAIT
        while True:
            depth = self.depth.nearest(image.stamp, image.array.shape[:2])
            if depth is not None or time.monotonic() >= give_up:
                return depth
            time.sleep(0.002)

    def stop(self) -> None:
        self._stop_event.set()
        self.images.wake()
        if self.is_alive() and threading.current_thread() is not self:
            self.join(timeout=5.0)
