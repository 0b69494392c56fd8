"""The real clips' training views (models.gesture.realtrain): the arm style by hand-computed poses, the tempo."""

from __future__ import annotations

import numpy as np
import pytest

from agribot.skeleton import Joint
from models.gesture.realtrain import augmented_view, restyled_arms


def _pose(facing: np.ndarray) -> np.ndarray:
    """(1, 17, 3): a person facing ``facing`` (unit, horizontal), shoulders 1.4 m up and 0.4 m
    apart, both arms held straight out at the side (elbow 0.3 m, wrist 0.55 m from the shoulder)."""
    left = np.array([-facing[1], facing[0], 0.0])  # her left, a quarter turn anticlockwise from facing
    xyz = np.zeros((1, 17, 3))
    xyz[0, :, 2] = 1.0
    for side, sh, el, wr in ((1.0, Joint.LEFT_SHOULDER, Joint.LEFT_ELBOW, Joint.LEFT_WRIST),
                             (-1.0, Joint.RIGHT_SHOULDER, Joint.RIGHT_ELBOW, Joint.RIGHT_WRIST)):  # fmt: skip
        base = np.array([0.0, 0.0, 1.4]) + side * 0.2 * left
        xyz[0, sh], xyz[0, el], xyz[0, wr] = base, base + side * 0.3 * left, base + side * 0.55 * left
    return xyz


@pytest.mark.parametrize("facing_deg", [180.0, 135.0, 0.0])
def test_lift_raises_each_hand_at_the_side_and_yaw_swings_it_forward(facing_deg: float) -> None:
    a = np.radians(facing_deg)
    facing = np.array([np.cos(a), np.sin(a)])
    xyz = _pose(facing)
    up = restyled_arms(xyz, (0.0, 0.0), (30.0, 30.0))
    for sh, wr in ((Joint.LEFT_SHOULDER, Joint.LEFT_WRIST), (Joint.RIGHT_SHOULDER, Joint.RIGHT_WRIST)):
        # 0.55 m out at 30 degrees above the horizontal: sin 30 * 0.55 higher, cos 30 * 0.55 out
        assert up[0, wr, 2] - up[0, sh, 2] == pytest.approx(0.55 * 0.5)
        assert np.hypot(*(up[0, wr, :2] - up[0, sh, :2])) == pytest.approx(0.55 * np.cos(np.radians(30.0)))
    front = restyled_arms(xyz, (40.0, 40.0), (0.0, 0.0))
    for sh, wr in ((Joint.LEFT_SHOULDER, Joint.LEFT_WRIST), (Joint.RIGHT_SHOULDER, Joint.RIGHT_WRIST)):
        ahead = float(np.dot(front[0, wr, :2] - front[0, sh, :2], facing))
        assert ahead == pytest.approx(0.55 * np.sin(np.radians(40.0)))  # swung 40 degrees to her front
        assert front[0, wr, 2] == pytest.approx(1.4)
    back = restyled_arms(xyz, (-40.0, 0.0), (0.0, 0.0))
    assert float(np.dot(back[0, Joint.LEFT_WRIST, :2] - back[0, Joint.LEFT_SHOULDER, :2], facing)) < 0.0
    assert np.allclose(back[0, Joint.RIGHT_WRIST], xyz[0, Joint.RIGHT_WRIST])  # each arm its own angle


def test_restyled_arms_keep_the_segments_and_the_rest_of_the_body() -> None:
    rng = np.random.default_rng(3)
    xyz = _pose(np.array([-1.0, 0.0])).repeat(5, axis=0) + rng.normal(0.0, 0.05, (5, 17, 3))
    out = restyled_arms(xyz, (25.0, -10.0), (-15.0, 20.0))
    for sh, el, wr in ((Joint.LEFT_SHOULDER, Joint.LEFT_ELBOW, Joint.LEFT_WRIST),
                       (Joint.RIGHT_SHOULDER, Joint.RIGHT_ELBOW, Joint.RIGHT_WRIST)):  # fmt: skip
        for a, b in ((sh, el), (el, wr), (sh, wr)):
            length = np.linalg.norm(xyz[:, a] - xyz[:, b], axis=-1)
            assert np.allclose(np.linalg.norm(out[:, a] - out[:, b], axis=-1), length)
    arms = [Joint.LEFT_ELBOW, Joint.LEFT_WRIST, Joint.RIGHT_ELBOW, Joint.RIGHT_WRIST]
    rest = [j for j in range(17) if j not in arms]
    assert np.array_equal(out[:, rest], xyz[:, rest])
    assert np.allclose(restyled_arms(xyz, (0.0, 0.0), (0.0, 0.0)), xyz)


def test_an_arm_style_off_leaves_the_view_as_it_was() -> None:
    rng = np.random.default_rng(0)
    frames = np.concatenate([_pose(np.array([-1.0, 0.0])).repeat(20, axis=0), np.ones((20, 17, 1))], axis=-1)
    frames[..., :2] += np.array([3.0, 0.0])
    frames[:, Joint.RIGHT_WRIST, 1] += 0.2 * np.sin(np.arange(20) / 2.0)  # a wave of sorts
    times = np.arange(20) / 30.0
    plain = augmented_view(times, frames, np.random.default_rng(5))
    off = augmented_view(times, frames, np.random.default_rng(5), 0.0, 0.0, style_rng=rng)
    on = augmented_view(times, frames, np.random.default_rng(5), 30.0, 20.0, style_rng=np.random.default_rng(1))
    assert all(np.array_equal(a, b, equal_nan=True) for a, b in zip(plain, off, strict=True))
    assert plain[0].shape == on[0].shape and not np.allclose(plain[0], on[0], equal_nan=True)


def test_the_restyled_clips_are_all_or_the_non_command_motion() -> None:
    from agribot.gestures import GESTURES
    from models.gesture.realtrain import real_windows

    with pytest.raises(ValueError, match="arm_style_for"):
        real_windows(tuple(GESTURES), seed=0, copies=1, arm_yaw=30.0, arm_style_for="waves")


def test_a_faster_tempo_makes_a_shorter_view_of_the_same_clip() -> None:
    frames = np.concatenate([_pose(np.array([-1.0, 0.0])).repeat(60, axis=0), np.ones((60, 17, 1))], axis=-1)
    frames[..., :2] += np.array([3.0, 0.0])
    times = np.arange(60) / 30.0  # 2 s at 30 Hz
    held = 2 * round(1.2 * 10)  # the rest held before and after [samples at 10 Hz]
    for speed, samples in ((1.0, 20), (2.0, 10)):
        view, motion = augmented_view(times, frames, np.random.default_rng(0), tempo=(speed, speed))
        assert len(view) == len(motion) == samples + held
