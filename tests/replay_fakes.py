"""Test helpers: a recording of a simulated worker and a scripted pose backend that reads it.

The simulator's camera (noise off) projects a worker's skeleton to pixels; the frames of a
real video file carry their own index in a strip of black/white blocks, and the fake
backend reads that index back from the decoded image and returns that frame's keypoints.
So the source, the decoding and the frame/keypoint pairing are tested, not bypassed.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from agribot.livebench import depth_image as live_depth_image
from agribot.livebench import simulate
from agribot.mission import Mission
from agribot.pose.base import PoseDetection, backend_names, register_backend

BITS = 10
BLOCK = 16
FAKE = "fake-scripted"
W, H = 640, 480


def wave_mission(distance: float = 3.5, height: float = 1.7, duration: float = 8.0) -> Mission:
    """A worker ``distance`` m ahead of a static robot waves (lock), then beckons (follow)."""
    return Mission.model_validate({
        "name": "replay_wave", "seed": 5, "duration": duration,
        "robot": {"pose": [0.0, 0.0, 0.0], "camera": {"pitch_deg": 10, "fx": 615.0, "fy": 615.0}},
        "workers": [{"id": "ana", "height": height, "pose": [distance, 0.0, 3.14159],
                     "script": [{"at": 1.0, "gesture": "left_hand_wave"}, {"stand": 0.5},
                                {"gesture": "left_hand_come"}, {"stand": 10}]}],
        "perception": {"pixel_sigma": 0.0, "depth_sigma": 0.0, "joint_dropout": 0.0},
    })  # fmt: skip


def simulated_people(mission: Mission) -> tuple[list[list[np.ndarray]], list[list[np.ndarray]]]:
    """Per 0.1 s frame, each detected person's (17, 3) keypoints and (17,) camera depth [m]
    (robot kept still): :func:`agribot.livebench.simulate`."""
    return simulate(mission)


def depth_image(keypoints: list[np.ndarray], depths: list[np.ndarray], background: float = 8.0) -> np.ndarray:
    """A (H, W) float32 depth image [m]: :func:`agribot.livebench.depth_image` on an 8 m background."""
    return live_depth_image(keypoints, depths, background)


def encode_index(image: np.ndarray, index: int) -> None:
    for b in range(BITS):
        image[:BLOCK, b * BLOCK:(b + 1) * BLOCK] = 255 if (index >> b) & 1 else 0


def decode_index(image: np.ndarray) -> int:
    return sum(1 << b for b in range(BITS) if image[:BLOCK, b * BLOCK:(b + 1) * BLOCK].mean() > 127)


def indexed_frame(i: int) -> np.ndarray:
    """A grey (H, W, 3) BGR image carrying its index ``i``."""
    img = np.full((H, W, 3), 90, np.uint8)
    encode_index(img, i)
    return img


def write_video(path: Path, n: int, fps: float = 10.0) -> Path:
    """An MJPG .avi of ``n`` grey frames, each carrying its index."""
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (W, H))
    assert writer.isOpened()
    for i in range(n):
        writer.write(indexed_frame(i))
    writer.release()
    return path


def metric_landmarks(keypoints: np.ndarray, depth: np.ndarray, fx: float = 615.0, fy: float = 615.0) -> np.ndarray:
    """What a backend's metric skeleton would say: camera-frame joints [m] (x right, y down,
    z forward) relative to the hip centre, from true pixels and depth (seed 000 Eq 12)."""
    xyz = np.stack([(keypoints[:, 0] - W / 2) * depth / fx, (keypoints[:, 1] - H / 2) * depth / fy, depth], axis=-1)
    return xyz - xyz[[11, 12]].mean(axis=0)


class ScriptedBackend:
    """Returns the scripted keypoints (and, if given, metric landmarks) of the frame whose
    index the image carries."""

    name = FAKE

    def __init__(self, frames: list[list[np.ndarray]], metric: list[list[np.ndarray]] | None = None) -> None:
        self.frames, self.metric = frames, metric
        self.seen: list[int] = []

    def estimate(self, image: np.ndarray) -> list[PoseDetection]:
        i = decode_index(image)
        self.seen.append(i)
        if i >= len(self.frames):
            return []
        metric = self.metric[i] if self.metric is not None else [None] * len(self.frames[i])
        return [PoseDetection(kp.copy(), 0.9, m) for kp, m in zip(self.frames[i], metric, strict=True)]

    def close(self) -> None:
        pass


_CURRENT: list[ScriptedBackend] = [ScriptedBackend([])]


def register_fake(frames: list[list[np.ndarray]], metric: list[list[np.ndarray]] | None = None) -> ScriptedBackend:
    """Make ``--pose fake-scripted`` return ``frames`` (registered once per process)."""
    _CURRENT[0] = ScriptedBackend(frames, metric)
    if FAKE not in backend_names():
        register_backend(FAKE)(lambda **_: _CURRENT[0])
    return _CURRENT[0]
