"""Seed-002 angle features: geometry, mirror-awareness, resampling and gap filling."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from agribot.core.body import Body, BodyDims, body_to_world
from agribot.core.skeleton import Joint
from agribot.gestures import GestureStyle, gesture_posture
from agribot.sim.locomotion import idle_posture
from models.gesture.features import (
    FEATURE_NAMES,
    FEATURE_SETS,
    NUM_FEATURES,
    WINDOW_SAMPLES,
    SkeletonShapeError,
    arms_readable,
    fill_gaps,
    fill_gaps_scan,
    resample_window,
    window_features,
)

DIMS = BodyDims.from_height(1.75)


def _window(name: str, heading: float, x: float = 4.0, y: float = 0.0) -> np.ndarray:
    """A clean (1, T, 17, 4) window of gesture ``name`` at (x, y) facing ``heading``."""
    body = Body(DIMS)
    frames = []
    for k in range(WINDOW_SAMPLES):
        t = 1.0 + 0.1 * k
        p = gesture_posture(name, t, GestureStyle(), DIMS, 1.0, idle_posture(t, DIMS, 0.0))
        j = body_to_world(body.joints(p), x, y, heading)
        frames.append(np.concatenate([j, np.ones((17, 1))], axis=1))
    return np.stack(frames)[None]


def _col(name: str) -> int:
    return FEATURE_NAMES.index(name)


def test_relaxed_arms_hang_along_the_torso_and_are_straight() -> None:
    f = window_features(_window("standing", math.pi))[0]
    for side in ("left", "right"):
        assert f[:, _col(f"{side}_torso")].max() < math.radians(15)
        assert f[:, _col(f"{side}_elbow")].min() > math.radians(150)


def test_left_wave_raises_the_persons_own_left_hand_whichever_way_they_face() -> None:
    for heading in (math.pi, math.pi - 1.0, math.pi + 1.0, 0.3):
        f = window_features(_window("left_hand_wave", heading))[0]
        assert f[:, _col("left_wrist_up")].mean() > 0.5, heading
        assert f[:, _col("right_wrist_up")].mean() < -0.8, heading
        assert f[:, _col("left_torso")].mean() > math.radians(100), heading


def test_body_frame_features_do_not_depend_on_facing_angle() -> None:
    a = window_features(_window("left_fist", math.pi))[0]
    b = window_features(_window("left_fist", math.pi + math.radians(60)))[0]
    seed = list(FEATURE_SETS["seed"])
    np.testing.assert_allclose(a[:, seed], b[:, seed], atol=1e-6)


def test_waving_hand_has_angular_velocity_and_a_held_fist_has_little() -> None:
    wave = window_features(_window("right_hand_wave", math.pi))[0]
    fist = window_features(_window("right_fist", math.pi))[0]
    col = _col("d_right_wrist_out")
    assert np.abs(wave[:, col]).mean() > 5 * np.abs(fist[:, col]).mean()


def test_features_are_finite_and_shaped_even_with_missing_legs() -> None:
    w = _window("walking", math.pi)
    w[:, :, 11:17, :3] = np.nan
    w[:, :, 11:17, 3] = 0.0
    f = window_features(w)
    assert f.shape == (1, WINDOW_SAMPLES, NUM_FEATURES)
    assert np.isfinite(f).all()
    assert f[0, 0, _col("legs_seen")] == 0.0


def test_wrong_window_shape_raises_a_clear_error() -> None:
    with pytest.raises(SkeletonShapeError, match=r"\(N, T, 17, 4\)"):
        window_features(np.zeros((10, 17, 4)))


def test_a_hidden_raised_elbow_makes_the_window_unreadable() -> None:
    w = _window("left_hand_wave", math.pi)
    assert arms_readable(w)[0]
    w[:, :, 7, 3] = 0.1  # the waving left elbow, above its shoulder, at low confidence throughout (occluded)
    assert not arms_readable(w)[0]


def test_a_hanging_arm_behind_foliage_leaves_the_other_arms_gesture_readable() -> None:
    """The idle right arm hangs behind a crop (elbow in the image at low confidence, below its
    shoulder, wrist unseen): the left-hand wave is still read, with the right elbow flagged
    unseen. The same elbow cut off by the image (NaN), both elbows hidden, a hidden elbow whose
    wrist is seen or one raised leave nothing to read; nor does the rule the shipped weights were
    trained with."""
    w = _window("left_hand_wave", math.pi)
    assert (w[0, :, Joint.RIGHT_ELBOW, 2] < w[0, :, Joint.RIGHT_SHOULDER, 2]).all()
    hidden = w.copy()
    hidden[:, :, [Joint.RIGHT_ELBOW, Joint.RIGHT_WRIST], 3] = 0.2
    assert arms_readable(hidden)[0]
    f = window_features(hidden)[0]
    assert np.isfinite(f).all()
    assert (f[:, _col("seen_right_elbow")] == 0.0).all() and (f[:, _col("seen_left_elbow")] == 1.0).all()
    cut = hidden.copy()
    cut[:, :, Joint.RIGHT_ELBOW, :3] = np.nan
    assert not arms_readable(cut)[0]
    both = hidden.copy()
    both[:, :, Joint.LEFT_ELBOW, 2] = 1.0  # the left elbow hanging too, and hidden
    both[:, :, Joint.LEFT_ELBOW, 3] = 0.2
    assert not arms_readable(both)[0]
    forearm = hidden.copy()
    forearm[:, :, Joint.RIGHT_WRIST, 3] = 0.9  # its wrist seen: a forearm raised in front, not a hanging arm
    assert not arms_readable(forearm)[0]
    raised = hidden.copy()
    raised[:, :, Joint.RIGHT_ELBOW, 2] = 1.6  # hidden, but raised: maybe half of a both-hands wave
    assert not arms_readable(raised)[0]
    assert not arms_readable(hidden, hidden_low=False)[0]


def test_a_wrist_out_of_the_image_is_readable_and_flagged() -> None:
    w = _window("left_fist", math.pi)
    w[:, :, 10, :3] = np.nan  # right wrist below the image
    w[:, :, 10, 3] = 0.0
    assert arms_readable(w)[0]
    f = window_features(w)[0]
    assert np.isfinite(f).all()
    assert (f[:, _col("seen_right_wrist")] == 0.0).all() and (f[:, _col("seen_left_wrist")] == 1.0).all()


def test_fill_gaps_interpolates_linearly_between_seen_samples() -> None:
    w = _window("standing", math.pi)
    truth = w[0, :, 10, :3].copy()
    w[0, 3:6, 10] = [np.nan, np.nan, np.nan, 0.0]
    xyz, seen = fill_gaps(w)
    assert not seen[0, 4, 10] and seen[0, 2, 10]
    expected = truth[2] + (truth[6] - truth[2]) * (4 - 2) / 4
    np.testing.assert_allclose(xyz[0, 4, 10], expected, atol=1e-9)


def test_fill_gaps_table_matches_the_vectorised_scan_for_every_kind_of_gap() -> None:
    # The runtime path (one interpolation matrix per visibility pattern) against the scan that
    # large batches take: interior gaps, leading and trailing ones, joints never seen.
    rng = np.random.default_rng(3)
    w = rng.normal(0.0, 1.0, (200, WINDOW_SAMPLES, 17, 4))
    w[..., 3] = rng.uniform(0.0, 1.0, w.shape[:3])  # about half the samples below the confidence floor
    w[:20, :, 9, 3] = 0.0  # a wrist never seen
    w[20:40, :4, 0, :3] = np.nan  # a leading gap of non-finite coordinates
    for batch in (w[:1], w[1:5], w[5:15]):
        xyz, seen = fill_gaps(batch)
        np.testing.assert_allclose(xyz, fill_gaps_scan(batch, seen), atol=1e-12)
        assert (np.isnan(xyz) == (~seen.any(axis=1))[:, None, :, None]).all()  # NaN only where never seen
    xyz, seen = fill_gaps(w)  # a training batch: the scan itself
    one_by_one = np.concatenate([fill_gaps(w[i:i + 1])[0] for i in range(len(w))])
    np.testing.assert_allclose(xyz, one_by_one, atol=1e-12)


def test_features_match_the_golden_values_the_shipped_weights_were_trained_on() -> None:
    # 24 synthetic windows (default noise, occlusion, wrists out of the image, a joint never seen,
    # every joint missing) and their features from the implementation that trained
    # models/weights/gesture.pt. A change here changes what the network reads: retrain it.
    golden = np.load(Path(__file__).parent / "data" / "gesture_features_golden.npz")
    got = window_features(golden["windows"].astype(np.float64))
    np.testing.assert_allclose(got, golden["features"], rtol=1e-5, atol=1e-5)
    one = np.concatenate([window_features(golden["windows"][i:i + 1].astype(np.float64))
                          for i in range(len(golden["windows"]))])  # fmt: skip
    np.testing.assert_allclose(one, got, atol=1e-9)


def test_resample_window_picks_frames_on_the_10_hz_grid_and_blends_between() -> None:
    times = np.arange(0.0, 2.0, 1.0 / 30.0)
    frames = np.zeros((len(times), 17, 4))
    frames[..., 0] = times[:, None]  # x grows with time: resampled x equals sample time
    frames[..., 3] = 1.0
    out = resample_window(times, frames, t_end=1.5)
    np.testing.assert_allclose(out[:, 0, 0], 1.5 - 0.1 * np.arange(WINDOW_SAMPLES)[::-1], atol=1e-9)


def test_resample_window_marks_long_gaps_missing() -> None:
    times = np.array([0.0, 0.1, 0.2, 1.0, 1.1])
    frames = np.ones((5, 17, 4))
    out = resample_window(times, frames, t_end=1.1)
    assert np.isnan(out[5, 0, 0]) and out[5, 0, 3] == 0.0  # t = 0.6: 0.4 s from any frame
    assert out[-1, 0, 3] == 1.0
