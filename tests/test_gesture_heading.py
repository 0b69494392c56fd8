"""Gestures see skeletons with world-parallel axes: the robot's own turning is not the person's
motion (agribot.core.frames.heading_aligned, applied by agribot.stack)."""

from __future__ import annotations

import math

import numpy as np

from agribot.core.frames import heading_aligned
from agribot.mission import Perception, parse_mission
from agribot.recognisers.base import Estimate
from agribot.recognisers.gesture import NeuralGestureRecogniser
from agribot.runtime import MissionRunner
from models.gesture.synth import make_clip, sample_subject
from tests.test_gesture_recogniser import CLEAR_VIEW


def test_heading_aligned_rotates_positions_about_z_and_keeps_height_and_confidence() -> None:
    skel = np.zeros((17, 4))
    skel[:, :] = (2.0, 0.0, 1.3, 0.8)
    skel[5] = (1.0, 1.0, 1.5, 0.9)
    out = heading_aligned(skel, math.pi / 2)
    assert np.allclose(out[0], (0.0, 2.0, 1.3, 0.8)) and np.allclose(out[5], (-1.0, 1.0, 1.5, 0.9))
    assert skel[0, 0] == 2.0  # the input is not changed


def _labels(rec: NeuralGestureRecogniser, tid: int, frames: np.ndarray, headings: np.ndarray) -> list[str | None]:
    rec.forget(tid)
    pairs = zip(frames, headings, strict=True)
    ests = [rec.update(tid, 0.1 * i, heading_aligned(f, float(h))) for i, (f, h) in enumerate(pairs)]
    return [None if e is None else e.label for e in ests]


def test_a_person_seen_by_a_turning_robot_reads_as_by_a_still_one() -> None:
    rec = NeuralGestureRecogniser()
    clip = make_clip("left_fist", np.random.default_rng(3), sample_subject(np.random.default_rng(3)),
                     perception=Perception(), camera=CLEAR_VIEW)  # fmt: skip
    frames = clip.frames
    still = _labels(rec, 1, frames, np.zeros(len(frames)))
    # One constant heading: every feature is invariant to it, the estimates are the still robot's.
    assert _labels(rec, 2, frames, np.full(len(frames), 2.0)) == still
    # The robot turns at 0.5 rad/s: the camera sees the person sweep across the image; aligned
    # with the robot's heading, the window is the still robot's again.
    yaw = 0.05 * np.arange(len(frames))
    c, s = np.cos(-yaw), np.sin(-yaw)
    seen = frames.copy()
    seen[:, :, 0] = c[:, None] * frames[:, :, 0] - s[:, None] * frames[:, :, 1]
    seen[:, :, 1] = s[:, None] * frames[:, :, 0] + c[:, None] * frames[:, :, 1]
    assert _labels(rec, 3, seen, yaw) == still
    assert "left_fist" in still
    assert "left_fist" not in _labels(rec, 4, seen, np.zeros(len(frames)))  # unaligned: the sweep reads as walking


class _Recording:
    """A fake gesture recogniser that keeps the skeletons the runtime hands it."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def update(self, track_id: int, t: float, skeleton: np.ndarray) -> Estimate | None:
        self.seen.append(skeleton.copy())
        return None

    def forget(self, track_id: int) -> None:
        pass


def test_the_runtime_hands_gestures_world_parallel_skeletons() -> None:
    # The robot faces north-east (heading 0.8 rad); ana stands 4 m in front of it.
    x, y = 4.0 * math.cos(0.8), 4.0 * math.sin(0.8)
    mission = parse_mission(f"""name: heading
duration: 3
world: {{size: [20, 20]}}
robot: {{pose: [0.0, 0.0, 0.8]}}
workers:
  - id: ana
    pose: [{x:.3f}, {y:.3f}, {0.8 + math.pi:.3f}]
    script: [{{stand: 3}}]
recognisers: {{gesture: oracle, activity: oracle}}
""")  # fmt: skip
    rec = _Recording()
    runner = MissionRunner(mission, gesture=rec)  # type: ignore[arg-type]
    for _ in range(20):
        runner.tick()
    assert rec.seen
    bearings = [math.atan2(np.nanmean(s[5:7, 1]), np.nanmean(s[5:7, 0])) for s in rec.seen]  # shoulders
    assert np.allclose(bearings, 0.8, atol=0.1)  # the world bearing, not the robot-frame 0
